"""`mmm experiment` end to end on a reduced budget: files, statistics, seams, resuming."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mmm_toolkit.cli.main import main

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
VARIANTS = ["--variant", "simplified", "--variant", "bias_bored"]
ARMS = ("mbc", "rule", "true_mbc", "best_fixed")


def _experiment(output: Path) -> int:
    return main(
        ["experiment", str(MODEL), *VARIANTS, "--participants", "2", "--seed", "3",
         "--starts", "3", "--quiet", "-o", str(output)]
    )  # fmt: skip


@pytest.fixture(scope="module")
def experiment(tmp_path_factory: pytest.TempPathFactory) -> Path:
    output = tmp_path_factory.mktemp("experiment")
    assert _experiment(output) == 0
    return output


def _json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def test_summary_has_the_issues_fields(experiment: Path) -> None:
    summary = _json(experiment / "summary.json")
    assert summary["seed"] == 3
    expected = {"goal.quit_game", "goal.skip_puzzle", "emotion.frustrated", "emotion.bored", "J"}
    assert set(summary["variables"]) == expected
    for row in summary["variables"].values():
        assert {"mbc_mean", "rule_mean", "difference_pct", "p_value"} <= set(row)
    assert [p["participant"] for p in summary["participants"]] == ["sim001", "sim002"]
    assert set(summary["arms"]) == set(ARMS)


def test_statistics_follow_from_the_arms_session_files(experiment: Path) -> None:
    """Each mean is recomputed from true_states.csv of the arm; p from scipy's paired test."""
    summary = _json(experiment / "summary.json")
    per_arm: dict[str, list[float]] = {"mbc": [], "rule": []}
    for entry in summary["participants"]:
        for arm in per_arm:
            states = pd.read_csv(experiment / "participants" / entry["participant"] /
                                 "session3" / arm / "true_states.csv")  # fmt: skip
            bored = float(np.clip(states["emotion.bored"], -1, 1).mean())
            assert entry["variables"]["emotion.bored"][f"{arm}_mean"] == pytest.approx(bored)
            per_arm[arm].append(bored)
    row = summary["variables"]["emotion.bored"]
    mbc, rule = np.mean(per_arm["mbc"]), np.mean(per_arm["rule"])
    assert row["difference_pct"] == pytest.approx((rule - mbc) / 2 * 100)
    p = stats.ttest_rel(per_arm["mbc"], per_arm["rule"]).pvalue
    assert row["p_value"] == pytest.approx(p)


def test_training_sessions_are_those_of_simulate_cohort(experiment: Path, tmp_path: Path) -> None:
    """Participant n of the experiment is participant n of `mmm simulate-cohort`, same seed."""
    cohort = tmp_path / "cohort"
    arguments = ["simulate-cohort", str(MODEL), *VARIANTS, "--participants", "2"]
    assert main([*arguments, "--seed", "3", "-o", str(cohort)]) == 0
    for pid in ("sim001", "sim002"):
        ours = pd.read_csv(experiment / "participants" / pid / "sessions.csv")
        theirs = pd.read_csv(cohort / pid / "sessions.csv")
        pd.testing.assert_frame_equal(ours, theirs)


def test_the_oracles_bound_the_fitted_controller(experiment: Path) -> None:
    """The best fixed policy is the lowest J of the fixed candidates it lists."""
    for pid in ("sim001", "sim002"):
        record = _json(experiment / "participants" / pid / "result.json")
        best = record["arms"]["best_fixed"]
        assert best["J"] == pytest.approx(min(best["J_per_candidate"]))
        assert record["stability"]["verdict"] in ("stable", "unstable")


def test_report_and_figures_are_written(experiment: Path) -> None:
    report = (experiment / "report.md").read_text(encoding="utf-8")
    for heading in ("Table 4", "Tables 2 and 3", "Trajectories", "Per participant"):
        assert heading in report
    for name in ("table4.png", "costs.png", "sim001.png"):
        assert (experiment / "figures" / name).read_bytes()[:4] == b"\x89PNG"


def test_a_rerun_reuses_the_finished_participants(experiment: Path, capsys: Any) -> None:
    results = [experiment / "participants" / p / "result.json" for p in ("sim001", "sim002")]
    before = [path.stat().st_mtime_ns for path in results]
    summary = _json(experiment / "summary.json")
    arguments = ["experiment", str(MODEL), *VARIANTS, "--participants", "2", "--seed", "3",
                 "--starts", "3", "-o", str(experiment)]  # fmt: skip
    assert main(arguments) == 0
    assert "2 of 2 participants finished before: reused" in capsys.readouterr().err
    assert [path.stat().st_mtime_ns for path in results] == before
    again = _json(experiment / "summary.json")
    assert again["variables"] == summary["variables"]
