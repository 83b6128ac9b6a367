"""`mmm simulate-cohort` end to end: the files, their consistency, seeds, options and errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml

from mmm_toolkit import __version__
from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.data.sessions import data_points, load_sessions
from mmm_toolkit.files import read_parameter_file
from mmm_toolkit.simulate import simulate, state_vector

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
FILES = ("sessions.csv", "true_states.csv", "truth.yaml")


def _run(output: Path, *options: str, participants: int = 3, seed: int = 5) -> int:
    return main(
        [
            "simulate-cohort", str(MODEL), "--participants", str(participants),
            "--seed", str(seed), "-o", str(output), *options,
        ]
    )  # fmt: skip


@pytest.fixture(scope="module")
def cohort(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Ten participants of the shipped model, as the issue asks for."""
    output = tmp_path_factory.mktemp("cohort")
    assert _run(output, participants=10, seed=42) == 0
    return output


def _yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def test_every_file_is_written(cohort: Path) -> None:
    document = _yaml(cohort / "cohort.yaml")
    ids = [p["id"] for p in document["participants"]]
    assert ids == [f"sim{n:03d}" for n in range(1, 11)]
    for pid in ids:
        assert all((cohort / pid / name).is_file() for name in FILES)
    assert document["seed"] == 42
    assert document["model"] == str(MODEL)
    assert document["variants"] == []
    assert document["tool"] == f"mmm-toolkit {__version__}"
    assert document["draw_rule"]["gain_exponent"] == 0.7
    # The shipped model declares priors, so they are the default draw.
    assert document["parameter_draw"] == document["draw_rule"]["draw"] == "prior"
    assert "rule" in document["draw_rule"]
    assert len({p["seed"] for p in document["participants"]}) == 10


def test_the_cohort_records_its_wall_time(cohort: Path) -> None:
    # Speed is measured by benchmarks, not asserted here: only that it is recorded.
    seconds = _yaml(cohort / "cohort.yaml")["seconds"]
    assert isinstance(seconds, float) and seconds > 0


def test_the_seed_is_in_every_output(cohort: Path) -> None:
    folder = cohort / "sim003"
    truth = _yaml(folder / "truth.yaml")
    assert truth["cohort_seed"] == 42 and truth["participant_number"] == 3
    assert isinstance(truth["seed"], int)
    for name in ("sessions.csv", "true_states.csv"):
        labels = pd.read_csv(folder / name)["label"]
        assert set(labels) == {"sim:42:3"}


def test_the_sessions_are_valid_tidy_data(cohort: Path) -> None:
    for folder in sorted(p for p in cohort.iterdir() if p.is_dir()):
        df = load_sessions(folder / "sessions.csv")
        assert set(df["participant"]) == {folder.name}
        assert set(df["session"]) <= {1, 2}
        assert set(df["kind"]) <= {"mid", "end", "timer", "help", "quit"}


def test_the_truth_reproduces_the_true_states(cohort: Path) -> None:
    """Written inputs and truth, simulated again without resets, give true_states.csv."""
    model = load_model(MODEL).compile()
    for folder in sorted(p for p in cohort.iterdir() if p.is_dir()):
        truth = _yaml(folder / "truth.yaml")
        theta = model.parameter_vector(read_parameter_file(folder / "truth.yaml"))
        points = data_points(load_sessions(folder / "sessions.csv"))
        states = pd.read_csv(folder / "true_states.csv")
        assert list(states["index"]) == list(points["index"])
        for session in map(int, points["session"].unique()):
            rows = points[points["session"] == session]
            initial = state_vector(model, truth["initial_states"][session])
            inputs = rows[list(model.inputs.ids)].to_numpy(float)
            result = simulate(
                model, theta, inputs, initial=initial, normalization=truth["normalization"]
            )
            expected = states[states["session"] == session]
            values = expected[list(model.slots)].to_numpy(float)
            assert np.abs(result.values[0, 0] - values).max() <= 1e-9, (folder.name, session)
            actions = expected[list(model.decision.action_ids)].to_numpy(float)
            assert np.array_equal(result.actions[0, 0].astype(float), actions)


def test_the_normalization_is_the_study_rule_where_it_matches(cohort: Path) -> None:
    from mmm_toolkit.contexts.chess.study_import import study_normalization

    for folder in sorted(p for p in cohort.iterdir() if p.is_dir()):
        truth = _yaml(folder / "truth.yaml")
        if truth["normalization_matches_data"]:
            df = load_sessions(folder / "sessions.csv")
            assert study_normalization(df) == truth["normalization"]


def test_same_seed_same_files_other_seed_other(tmp_path: Path) -> None:
    first, again, other = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert _run(first, participants=2) == 0
    assert _run(again, participants=2) == 0
    assert _run(other, participants=2, seed=6) == 0
    for name in FILES:
        assert (first / "sim001" / name).read_bytes() == (again / "sim001" / name).read_bytes()
    assert (first / "sim001" / "sessions.csv").read_bytes() != (
        other / "sim001" / "sessions.csv"
    ).read_bytes()


def test_the_uniform_draw_is_recorded_and_ignores_the_priors(tmp_path: Path) -> None:
    assert _run(tmp_path / "u", "--draw", "uniform", participants=1) == 0
    assert _run(tmp_path / "p", "--draw", "prior", participants=1) == 0
    uniform, prior = (_yaml(tmp_path / d / "sim001" / "truth.yaml") for d in ("u", "p"))
    assert uniform["parameter_draw"] == "uniform" and prior["parameter_draw"] == "prior"
    key = "emotion.bored <- belief.game_difficulty [neg]"
    assert uniform["parameters"][key] != prior["parameters"][key]
    assert prior["parameters"][key] < 0  # normal(-0.1, 0.03): bored when it feels too easy


def test_variants_and_a_protocol_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    protocol = tmp_path / "short.yaml"
    text = (REPO / "mmm_toolkit/contexts/chess/data/training_protocol.yaml").read_text()
    protocol.write_text(text.replace("max_episodes: 30", "max_episodes: 6"), encoding="utf-8")
    output = tmp_path / "out"
    code = _run(output, "--variant", "simplified", "--protocol", str(protocol), participants=2)
    assert code == 0
    df = load_sessions(output / "sim001" / "sessions.csv")
    assert df["episode"].max() <= 5
    assert "goal.get_help" not in df.columns  # removed by the variant
    printed = capsys.readouterr().out
    assert "note: the protocol names 'action.ask_for_help'" in printed
    assert _yaml(output / "cohort.yaml")["variants"] == ["simplified"]


def test_a_bad_protocol_file_is_located(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    protocol = tmp_path / "bad.yaml"
    protocol.write_text("protocol: 1\nname: x\ngroup_size: 0\nmax_episodes: 3\nsessions: []\n")
    assert _run(tmp_path / "out", "--protocol", str(protocol)) == 1
    error = capsys.readouterr().err
    # One line: the first problem, and how many more (sessions: at least one, on line 5).
    assert error.count("\n") == 1
    assert f"{protocol}:3:1: error [protocol.schema] group_size" in error
    assert error.endswith(" (and 1 more)\n")


def test_context_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(tmp_path / "out", "--context", "nothing_here") == 1
    assert "context 'nothing_here' has no simulated participants" in capsys.readouterr().err
    assert _run(tmp_path / "out", "--context", "../x") == 1
    model = tmp_path / "m.yaml"
    model.write_text(MODEL.read_text().replace("  context: chess\n", ""), encoding="utf-8")
    argv = ["simulate-cohort", str(model), "--participants", "1", "--seed", "1", "-o", "o"]
    assert main(argv) == 1
    assert "has neither an environment section nor a model.context" in capsys.readouterr().err


def test_bad_counts_are_usage_errors(tmp_path: Path) -> None:
    for option, value in (("--participants", "0"), ("--seed", "-1")):
        argv = ["simulate-cohort", str(MODEL), "--participants", "1", "--seed", "1"]
        argv[argv.index(option) + 1] = value
        with pytest.raises(SystemExit) as exit_info:
            main([*argv, "-o", str(tmp_path)])
        assert exit_info.value.code == 2
