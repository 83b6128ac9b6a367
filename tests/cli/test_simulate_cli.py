"""`mmm simulate` end to end: files in, trajectory and its record out, errors as exit codes."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
import yaml

from mmm_toolkit.cli.main import main

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
CASE = REPO.parent / "shared" / "golden" / "chess_nao" / "p02.json"


def _golden_files(tmp_path: Path) -> tuple[dict[str, Any], list[str]]:
    if not CASE.is_file():
        pytest.skip(f"golden case {CASE} is not there (shared/ beside the checkout)")
    case = json.loads(CASE.read_text())
    (tmp_path / "p.yaml").write_text(
        yaml.safe_dump({"parameters": case["parameters"], "thresholds": case["thresholds"]})
    )
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(case["initial_state"]))
    (tmp_path / "n.yaml").write_text(yaml.safe_dump(case["normalization"]))
    names = list(case["steps"][0]["inputs"])
    with (tmp_path / "in.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([f"input.{name}" for name in names])
        writer.writerows([step["inputs"][name] for name in names] for step in case["steps"])
    args = [
        "simulate", str(MODEL), "--params", str(tmp_path / "p.yaml"),
        "--inputs", str(tmp_path / "in.csv"), "--initial-state", str(tmp_path / "s.yaml"),
        "--normalization", str(tmp_path / "n.yaml"), "-o", str(tmp_path / "out.csv"),
    ]  # fmt: skip
    return case, args


def test_simulate_reproduces_a_golden_free_run(tmp_path: Path) -> None:
    case, args = _golden_files(tmp_path)
    assert main(args) == 0
    rows = list(csv.DictReader((tmp_path / "out.csv").open()))
    assert len(rows) == len(case["steps"])
    for row, step in zip(rows, case["steps"], strict=True):
        for variable_id, value in step["expected"].items():
            if isinstance(value, bool):
                assert row[variable_id] == str(value).lower()
            else:
                assert abs(float(row[variable_id]) - value) <= 1e-9
    meta = yaml.safe_load((tmp_path / "out.meta.yaml").read_text())
    assert meta["normalization"]["input.time_to_solve"] == case["normalization"]["time_to_solve"]
    assert meta["steps"] == len(case["steps"])


def test_resets_from_a_table(tmp_path: Path) -> None:
    case, args = _golden_files(tmp_path)
    reset = {"step": 3, "goal.quit_game": 0.25}
    with (tmp_path / "resets.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(reset))
        writer.writeheader()
        writer.writerow(reset)
    assert main([*args, "--resets", str(tmp_path / "resets.csv")]) == 0
    rows = list(csv.DictReader((tmp_path / "out.csv").open()))
    free = case["steps"][2]["expected"]["goal.quit_game"]
    assert float(rows[2]["goal.quit_game"]) != pytest.approx(free)
    assert float(rows[1]["goal.quit_game"]) == pytest.approx(
        case["steps"][1]["expected"]["goal.quit_game"]
    )


def test_default_normalization_is_the_inputs_maxima(tmp_path: Path) -> None:
    _, args = _golden_files(tmp_path)
    without = args[: args.index("--normalization")] + args[args.index("--normalization") + 2 :]
    assert main(without) == 0
    meta = yaml.safe_load((tmp_path / "out.meta.yaml").read_text())
    rows = list(csv.DictReader((tmp_path / "in.csv").open()))
    assert meta["normalization"]["input.time_to_solve"] == max(
        float(r["input.time_to_solve"]) for r in rows
    )
    assert meta["normalization_source"] == "maxima of the inputs table"


def test_bad_parameter_file_names_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, args = _golden_files(tmp_path)
    params = tmp_path / "p.yaml"
    params.write_text(params.read_text() + "  extra.id: one\n")
    assert main(args) == 1
    error = capsys.readouterr().err
    assert f"{params}:" in error and "must be a number" in error


def test_unknown_parameter_id(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, args = _golden_files(tmp_path)
    (tmp_path / "p.yaml").write_text(yaml.safe_dump({"goal.quit_game <- nothing": 1.0}))
    assert main(args) == 1
    error = capsys.readouterr().err
    assert f"{tmp_path / 'p.yaml'}:1:1: 'goal.quit_game <- nothing' is not a parameter" in error


def test_missing_inputs_file_is_unreadable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, args = _golden_files(tmp_path)
    (tmp_path / "in.csv").unlink()
    assert main(args) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_simulated_participant_round_trips(tmp_path: Path) -> None:
    """simulate-cohort's data and truth, fed back to `mmm simulate`, give its true states."""
    cohort = tmp_path / "cohort"
    assert main(["simulate-cohort", str(MODEL), "--participants", "1", "--seed", "3",
                 "-o", str(cohort)]) == 0  # fmt: skip
    (participant,) = [p for p in cohort.iterdir() if p.is_dir()]
    truth = participant / "truth.yaml"
    out = tmp_path / "s2.csv"
    assert main(["simulate", str(MODEL), "--params", str(truth),
                 "--inputs", str(participant / "sessions.csv"), "--session", "2",
                 "--initial-state", str(truth), "--normalization", str(truth),
                 "-o", str(out)]) == 0  # fmt: skip
    true_rows = [r for r in csv.DictReader((participant / "true_states.csv").open())]
    expected = [r for r in true_rows if r["session"] == "2"]
    got = list(csv.DictReader(out.open()))
    assert len(got) == len(expected) > 0
    for row, true in zip(got, expected, strict=True):
        for variable_id in ("belief.game_difficulty", "goal.quit_game", "emotion.bored"):
            assert float(row[variable_id]) == pytest.approx(float(true[variable_id]), abs=1e-9)
    assert yaml.safe_load((tmp_path / "s2.meta.yaml").read_text())["session"] == 2


def test_unknown_session(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, args = _golden_files(tmp_path)
    table = tmp_path / "in.csv"
    rows = table.read_text().splitlines()
    table.write_text("\n".join([rows[0] + ",session", *(r + ",1" for r in rows[1:])]) + "\n")
    assert main([*args, "--session", "4"]) == 1
    assert "no data points of session 4 (sessions: 1)" in capsys.readouterr().err


def test_parquet_output_holds_the_same_trajectory(tmp_path: Path) -> None:
    _, args = _golden_files(tmp_path)
    assert main(args) == 0
    parquet = [*args[:-1], str(tmp_path / "out.parquet")]
    assert main(parquet) == 0
    # CSV writes a whole float without decimals, so only the values compare, not the dtypes.
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "out.parquet"),
        pd.read_csv(tmp_path / "out.csv"),
        check_dtype=False,
        rtol=0,
        atol=0,
    )
    assert (tmp_path / "out.meta.yaml").is_file()


def test_an_unknown_output_extension_fails_before_simulating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, args = _golden_files(tmp_path)
    assert main([*args[:-1], str(tmp_path / "out.txt")]) == 1
    assert "out.txt: unknown data file type (use .csv or .parquet)" in capsys.readouterr().err
    assert list(tmp_path.glob("out*")) == []
