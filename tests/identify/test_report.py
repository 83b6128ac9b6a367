"""The fit report: every figure written as a PNG, report.md naming what a researcher needs."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY_MODEL

from mmm_toolkit.identify import figures
from mmm_toolkit.identify.fit import FitOptions, FitOutcome, fit_participant
from mmm_toolkit.identify.report import FIGURES, estimates, reached_best, write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _tidy(path: Path) -> Path:
    """TINY_MODEL's variables in two sessions of 18 answers, goal.g without its constant."""
    rng = np.random.default_rng(3)
    rows = []
    for session in (1, 2):
        emotion = goal = 0.0
        for index in range(18):
            x = float(rng.uniform(-1.0, 1.0))
            belief = 0.8 * x + float(rng.normal(0.0, 0.03))
            emotion = float(np.clip(0.9 * emotion + 0.3 * belief + rng.normal(0, 0.03), -1, 1))
            goal = float(np.clip(0.9 * goal + 0.3 * emotion + rng.normal(0, 0.03), -1, 1))
            rows.append({
                "participant": "p1", "session": session, "index": index, "episode": index,
                "kind": "end", "time": 10.0 * index, "input.x": x,
                "input.flag": int(rng.integers(0, 2)), "belief.x": round(belief, 4),
                "goal.g": round(goal, 4), "emotion.e": round(emotion, 4),
                "action.g": int(goal > 0.5),
            })  # fmt: skip
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def outcome(tmp_path_factory: pytest.TempPathFactory) -> FitOutcome:
    folder = tmp_path_factory.mktemp("tiny")
    model = folder / "tiny.yaml"
    model.write_text(TINY_MODEL)
    data = _tidy(folder / "p1.csv")
    fitted = fit_participant(model, [data], (), FitOptions(starts=8, perception_starts=4, seed=5))
    redundancy: dict[str, object] = {"parameters": ["a", "b"], "combinations": ["a + b"]}
    return replace(fitted, redundancies=[redundancy])


@pytest.fixture(scope="module")
def report(outcome: FitOutcome, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_report(outcome, tmp_path_factory.mktemp("report") / "out")


def test_every_figure_is_a_png_of_some_content(report: Path) -> None:
    for name in FIGURES.values():
        data = (report.parent / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE), name
        assert len(data) > 10_000, name


def test_report_links_every_figure(report: Path) -> None:
    text = report.read_text()
    linked = set(re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text))
    assert linked == set(FIGURES.values())


def test_report_names_every_parameter_and_step(outcome: FitOutcome, report: Path) -> None:
    text = report.read_text()
    assert outcome.simplified is not None and outcome.simplified.steps
    for pid in outcome.final.uncertainty.ids:
        assert f"`{pid}`" in text
    for step in outcome.simplified.steps:
        assert f"`{step.change.target}`" in text
        assert step.change.reason in text
    # The data were made without goal.g's constant: the report says why that linkage went.
    removed = [s for s in outcome.simplified.steps if s.change.target == "goal.g <- constant.c"]
    assert removed and removed[0].accepted and removed[0].change.kind == "remove"


def test_report_header_and_tables(outcome: FitOutcome, report: Path) -> None:
    text = report.read_text()
    for fact in (outcome.data[0]["sha256"], f"seed: {outcome.seed}", outcome.version, "tiny"):
        assert fact in text
    assert "`a`, `b`" in text and "`a + b`" in text
    for variable in ("belief.x", "goal.g", "emotion.e"):
        assert f"| `{variable}` |" in text


def test_reached_best_counts_starts_within_one_percent() -> None:
    # Best 2.0: 2.0, 2.015 and 2.02 are within 1%, 2.03 is not.
    assert reached_best(np.array([2.03, 2.0, 2.015, 5.0, 2.02])) == 3


def test_estimates_sit_within_their_bounds_with_two_se_bars(outcome: FitOutcome) -> None:
    # rpk.x <- input.x : slope is declared in [0, 2], on the linear scale.
    u = outcome.final.uncertainty
    i = u.ids.index("rpk.x <- input.x : slope")
    se = u.se.copy()
    other = (i + 1) % len(u.ids)
    se[other] = np.inf
    fit = replace(outcome.final, uncertainty=replace(u, se=se))
    drawn = estimates(fit)
    value = u.value[i]
    assert drawn.position[i] == pytest.approx(value / 2.0)
    assert drawn.low[i] == pytest.approx((value - 2.0 * u.se[i]) / 2.0)
    assert drawn.high[i] == pytest.approx((value + 2.0 * u.se[i]) / 2.0)
    assert np.isnan(drawn.low[other]) and np.isnan(drawn.high[other])  # no bar for SE inf


def test_simplification_figure_takes_structural_fixes_and_no_steps(tmp_path: Path) -> None:
    steps = [
        figures.StepPoint("fix a", True, np.nan, np.nan),
        figures.StepPoint("remove b <- c", False, 0.1, 0.2),
    ]
    for name, drawn in (("some.png", steps), ("none.png", [])):
        data = figures.simplification(drawn, tmp_path / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 2_000


def test_measured_vs_predicted_takes_a_variable_without_answers(tmp_path: Path) -> None:
    none, nothing = np.zeros(0, dtype=np.int64), np.zeros(0)
    empty = figures.OneStep("goal.a", none, none, nothing, nothing, nothing > 0, nothing > 0)
    point = np.arange(4)
    some = figures.OneStep(
        "goal.b", point, np.array([1, 1, 2, 2]), np.array([0.0, 0.1, 0.2, 0.3]),
        np.array([0.0, 0.12, 0.24, 0.36]), point % 2 == 0, point % 2 == 1,
    )  # fmt: skip
    for draw in (figures.scatter, figures.time_series):
        data = draw([empty, some], tmp_path / f"{draw.__name__}.png").read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 5_000
