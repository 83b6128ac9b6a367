"""`mmm control` against a simulated participant: files, consistency, seeds and errors."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.control.session import oracle_fit
from mmm_toolkit.data.sessions import data_points, load_sessions
from mmm_toolkit.participants import read_truth
from mmm_toolkit.simulate import simulate, state_vector

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
VARIANTS = ["simplified", "bias_bored"]


def _yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def person(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A simulated participant and a fit that is its truth (the oracle)."""
    cohort = tmp_path_factory.mktemp("cohort")
    variants = [a for v in VARIANTS for a in ("--variant", v)]
    arguments = ["simulate-cohort", str(MODEL), *variants, "--participants", "1"]
    assert main([*arguments, "--seed", "11", "-o", str(cohort)]) == 0
    folder = cohort / "sim001"
    model = load_model(MODEL, VARIANTS).compile()
    truth = read_truth(folder, model)
    fitted = tmp_path_factory.mktemp("fit")
    document = oracle_fit(
        model, truth.theta, truth.normalization, VARIANTS, [folder / "sessions.csv"]
    )
    (fitted / "fit.json").write_text(json.dumps(document), encoding="utf-8")
    return folder / "truth.yaml", fitted


def _control(person: tuple[Path, Path], out: Path, *options: str) -> int:
    truth, fitted = person
    return main(
        [
            "control", str(MODEL), "--fitted", str(fitted), "--truth", str(truth),
            "-o", str(out), *options,
        ]
    )  # fmt: skip


@pytest.mark.parametrize("controller", ["mbc", "rule", "random", "protocol"])
def test_every_controller_plays_a_session(
    person: tuple[Path, Path], tmp_path: Path, controller: str
) -> None:
    assert _control(person, tmp_path, "--controller", controller, "--seed", "2") == 0
    for name in ("sessions.csv", "true_states.csv", "decisions.csv", "control.yaml"):
        assert (tmp_path / name).is_file()
    meta = _yaml(tmp_path / "control.yaml")
    assert meta["seed"] == 2 and meta["controller"] == controller
    sessions = load_sessions(tmp_path / "sessions.csv")
    assert set(sessions["session"]) == {3}
    summary = meta["summary"]
    if summary["ended_by"] == "plan" and controller != "protocol":
        # The last puzzle began before 35 minutes, and none after them.
        ends = sessions.groupby("episode")["time"].max()
        assert ends.iloc[-2] < 2100 <= ends.iloc[-1]


def test_decisions_are_what_the_session_played(person: tuple[Path, Path], tmp_path: Path) -> None:
    assert _control(person, tmp_path, "--controller", "mbc") == 0
    decisions = pd.read_csv(tmp_path / "decisions.csv")
    points = data_points(load_sessions(tmp_path / "sessions.csv"))
    chosen = decisions[decisions["chosen"]]
    assert chosen["reason"].str.len().min() > 0
    assert chosen["decision"].tolist() == list(range(len(chosen)))
    level = chosen["input.puzzle_difficulty"].tolist()
    reward = chosen["input.reward_given"].tolist()
    # Decision k is taken at the end of episode k - 1: its reward there, its level next.
    for row in points.to_dict("records"):
        episode = int(row["episode"])
        assert row["input.puzzle_difficulty"] == level[episode]
        if row["kind"] == "end":
            given = reward[episode + 1] if not row["input.skipped_puzzle"] else 0
            assert row["input.reward_given"] == given
    # Every candidate weighed once per decision; after a skip, without rewards.
    sizes = decisions.groupby("decision").size()
    assert set(sizes) <= {6, 12}


def test_the_truth_reproduces_the_true_states(person: tuple[Path, Path], tmp_path: Path) -> None:
    assert _control(person, tmp_path, "--controller", "rule") == 0
    truth_file, _ = person
    model = load_model(MODEL, VARIANTS).compile()
    truth = read_truth(truth_file, model)
    meta = _yaml(tmp_path / "control.yaml")
    points = data_points(load_sessions(tmp_path / "sessions.csv"))
    inputs = points[list(model.inputs.ids)].to_numpy(float)
    initial = state_vector(
        model, {k: v for k, v in meta["initial_state"].items() if k in model.state_ids}
    )
    result = simulate(
        model, truth.theta, inputs, initial=initial, normalization=truth.normalization
    )
    states = pd.read_csv(tmp_path / "true_states.csv")
    assert np.abs(result.values[0, 0] - states[list(model.slots)].to_numpy(float)).max() <= 1e-9


def test_same_seed_same_session(person: tuple[Path, Path], tmp_path: Path) -> None:
    for name in ("a", "b"):
        assert _control(person, tmp_path / name, "--controller", "random", "--seed", "5") == 0
    for name in ("sessions.csv", "decisions.csv", "true_states.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_horizon_and_robust_options(person: tuple[Path, Path], tmp_path: Path) -> None:
    assert _control(person, tmp_path, "--horizon", "2", "--robust", "worst") == 0
    meta = _yaml(tmp_path / "control.yaml")
    assert meta["horizon"] == 2 and meta["robust"] == "worst"


def test_errors_are_one_line(
    person: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    truth, _ = person
    arguments = ["control", str(MODEL), "--fitted", str(tmp_path), "--truth", str(truth)]
    code = main([*arguments, "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code != 0 and "fit.json" in err and len(err.strip().splitlines()) == 1
    (tmp_path / "fit.json").write_text("{}", encoding="utf-8")
    code = main([*arguments, "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code != 0 and "not a fit" in err


def test_a_live_session_with_a_person_in_the_terminal(
    person: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A person who skips two puzzles, answering 5 to everything, then the input ends."""
    _, fitted = person
    script = ("skip\n" + "5\n" * 7) * 2
    monkeypatch.setattr("sys.stdin", io.StringIO(script))
    for controller in ("mbc", "rule"):
        out = tmp_path / controller
        arguments = ["control", str(MODEL), "--fitted", str(fitted), "--live"]
        assert main([*arguments, "--controller", controller, "-o", str(out)]) == 0
        monkeypatch.setattr("sys.stdin", io.StringIO(script))
        rows = load_sessions(out / "sessions.csv")
        assert list(rows["kind"]) == ["end", "end", "quit"]
        assert list(rows["input.skipped_puzzle"][:2]) == [1, 1]
        assert not rows["input.reward_given"][:2].any()  # never after a skip
        decisions = pd.read_csv(out / "decisions.csv")
        chosen = decisions[decisions["chosen"]]
        levels = chosen["input.puzzle_difficulty"].tolist()
        assert list(rows["input.puzzle_difficulty"][:2]) == levels[:2]
        if controller == "rule":
            assert levels[:2] == [5, 5]  # the first 350 s
        assert "end_of_input" in _yaml(out / "control.yaml")["outcome"]
    assert "Puzzle 2 (level" in capsys.readouterr().out


def test_the_console_robot_announces_and_rewards(
    person: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        _control(person, tmp_path, "--controller", "random", "--seed", "1", "--robot", "console")
        == 0
    )
    said = capsys.readouterr().out
    rows = load_sessions(tmp_path / "sessions.csv")
    rewards = int(rows.loc[rows["kind"] == "end", "input.reward_given"].sum())
    assert rewards > 0 and said.count("robot: reward") == rewards
    episodes = _yaml(tmp_path / "control.yaml")["summary"]["episodes"]
    assert said.count("robot: Next: number") == episodes
