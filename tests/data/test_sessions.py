"""The tidy session format: validation problems, mapping, reading and writing, `mmm data check`."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmm_toolkit.cli.main import COMMAND_MODULES, main
from mmm_toolkit.data import (
    DEFAULT_SCALE,
    Scale,
    SessionDataError,
    check_against_model,
    data_points,
    input_maxima,
    load_sessions,
    read_sessions,
    tidy_dtypes,
    validate_sessions,
    write_sessions,
)
from mmm_toolkit.data.sessions import column_role
from mmm_toolkit.errors import DataError, InputUnreadableError, MMMWarning, Problem, Severity

SOURCE = "sessions.csv"


def small_frame() -> pd.DataFrame:
    """A valid table: two sessions, each mid, (help,) end."""
    return pd.DataFrame(
        {
            "participant": ["007"] * 5,
            "session": [1, 1, 1, 2, 2],
            "index": [0, 1, 2, 0, 1],
            "episode": [0, 0, 0, 0, 0],
            "kind": ["mid", "help", "end", "mid", "end"],
            "time": [10.0, 10.0, 25.5, 8.0, 30.0],
            "label": ["a", "b", "c", "d", "e"],
            "input.n_hints": [0.0, math.nan, 1.0, 0.0, 2.0],
            "input.reward_given": [0.0, math.nan, 1.0, 0.0, 0.0],
            "emotion.bored": [0.0, math.nan, 1.0, -1.0, -0.2],
            "emotion.bored:raw": [5.0, math.nan, 10.0, 0.0, 4.0],
            "goal.get_help": [math.nan, 0.6, math.nan, math.nan, math.nan],
            "goal.get_help:raw": [math.nan, 8.0, math.nan, math.nan, math.nan],
            "action.ask_easier_game": [math.nan, math.nan, 1.0, math.nan, 0.0],
        }
    )


def problems_of(df: pd.DataFrame, check: str, scale: Scale = DEFAULT_SCALE) -> list[Problem]:
    return [p for p in validate_sessions(df, SOURCE, scale) if p.check == check]


def only_problem(df: pd.DataFrame, check: str) -> Problem:
    found = problems_of(df, check)
    assert len(found) == 1, validate_sessions(df, SOURCE)
    return found[0]


# --- a valid table ----------------------------------------------------------------------------


def test_small_frame_is_valid() -> None:
    assert validate_sessions(small_frame(), SOURCE) == []


def test_data_points_drop_help_and_quit_rows() -> None:
    df = small_frame()
    df.loc[4, "kind"] = "quit"
    points = data_points(df)
    assert points["label"].tolist() == ["a", "c", "d"]
    assert points.index.tolist() == [0, 1, 2]


@pytest.mark.parametrize(
    ("name", "role"),
    [
        ("time", "required"),
        ("label", "optional"),
        ("input.n_hints", "input"),
        ("emotion.bored", "variable"),
        ("emotion.bored:raw", "raw"),
        ("action.ask_easier_game", "action"),
        ("action.ask_easier_game:raw", "unknown"),
        ("input.n_hints:raw", "unknown"),
        ("Frustrated", "unknown"),
        ("emotion.Bored", "unknown"),
    ],
)
def test_column_roles(name: str, role: str) -> None:
    assert column_role(name) == role


# --- each validation problem ------------------------------------------------------------------


def test_missing_required_column() -> None:
    problem = only_problem(small_frame().drop(columns=["time"]), "data.missing-column")
    assert problem.severity is Severity.ERROR
    assert (problem.location.file, problem.location.line) == (SOURCE, 1)
    assert "'time'" in problem.message
    assert problem.fix


def test_unknown_column_is_a_warning() -> None:
    df = small_frame().assign(Frustration=1.0)
    problem = only_problem(df, "data.unknown-column")
    assert problem.severity is Severity.WARNING
    assert "'Frustration'" in problem.message


def test_mapped_answer_off_the_scale() -> None:
    df = small_frame()
    df.loc[2, "emotion.bored"] = 1.5
    problem = only_problem(df, "data.answer-range")
    assert problem.location.line == 4  # row 2: header is line 1
    assert "'emotion.bored'" in problem.message


def test_raw_answer_off_the_declared_scale() -> None:
    df = small_frame()
    df.loc[0, ["emotion.bored:raw", "emotion.bored"]] = [11.0, 1.2]
    problem = only_problem(df, "data.raw-range")
    assert problem.location.line == 2
    assert "'emotion.bored:raw'" in problem.message


def test_raw_and_mapped_answers_must_agree() -> None:
    df = small_frame()
    df.loc[3, "emotion.bored"] = 0.5
    problem = only_problem(df, "data.answer-mismatch")
    assert problem.location.line == 5
    assert "'emotion.bored'" in problem.message


def likert_frame() -> pd.DataFrame:
    """small_frame with emotion.bored answered on a 1..7 scale."""
    df = small_frame().drop(columns=["goal.get_help", "goal.get_help:raw"])
    df["emotion.bored:raw"] = [4.0, math.nan, 7.0, 1.0, 3.4]  # 1..7 maps 4 -> 0, 7 -> 1
    return df


def test_scale_is_a_parameter() -> None:
    df = likert_frame()
    assert problems_of(df, "data.answer-mismatch", Scale(1, 7)) == []
    assert problems_of(df, "data.raw-range", Scale(1, 7)) == []
    assert problems_of(df, "data.answer-mismatch")  # not with the default 0..10


def test_action_must_be_0_or_1() -> None:
    df = small_frame()
    df.loc[2, "action.ask_easier_game"] = 2.0
    problem = only_problem(df, "data.action-value")
    assert "'action.ask_easier_game'" in problem.message


def test_time_must_not_decrease_within_a_session() -> None:
    df = small_frame()
    df.loc[2, "time"] = 5.0
    problem = only_problem(df, "data.time-order")
    assert problem.location.line == 4
    assert "'time'" in problem.message


def test_time_may_restart_in_the_next_session() -> None:
    # session 2 starts at 8.0 after session 1 ended at 25.5
    assert problems_of(small_frame(), "data.time-order") == []


def test_index_must_increase_within_a_session() -> None:
    df = small_frame()
    df.loc[2, "index"] = 1
    problem = only_problem(df, "data.index-order")
    assert "'index'" in problem.message


def test_nan_in_required_column() -> None:
    df = small_frame()
    df.loc[3, "session"] = math.nan
    problem = only_problem(df, "data.missing-value")
    assert problem.location.line == 5
    assert "'session'" in problem.message


def test_nan_input_at_a_data_point_but_not_at_a_help_row() -> None:
    df = small_frame()
    df.loc[0, "input.n_hints"] = math.nan
    problem = only_problem(df, "data.missing-value")
    assert problem.location.line == 2
    assert "'input.n_hints'" in problem.message


def test_text_in_a_numeric_column() -> None:
    df = small_frame().astype({"time": object})
    df.loc[1, "time"] = "abc"
    problem = only_problem(df, "data.not-a-number")
    assert problem.location.line == 3
    assert "'time'" in problem.message and "abc" in problem.message


def test_counter_must_be_a_whole_number() -> None:
    df = small_frame().astype({"episode": float})
    df.loc[0, "episode"] = 0.5
    assert "'episode'" in only_problem(df, "data.not-an-integer").message


def test_unknown_kind() -> None:
    df = small_frame()
    df.loc[0, "kind"] = "middle"
    assert "'middle'" in only_problem(df, "data.kind").message


def test_session_with_too_few_data_points() -> None:
    df = small_frame()
    df.loc[4, "kind"] = "help"  # session 2 keeps one data point
    problem = only_problem(df, "data.too-few-points")
    assert problem.severity is Severity.WARNING
    assert problem.location.line == 5  # the session's first row
    assert "session 2" in problem.message


def test_empty_table() -> None:
    assert only_problem(small_frame().iloc[0:0], "data.empty").severity is Severity.ERROR


def test_every_problem_is_reported_at_once() -> None:
    df = small_frame().assign(Frustration=1.0)
    df.loc[0, "kind"] = "middle"
    df.loc[2, "time"] = 5.0
    df.loc[3, "emotion.bored"] = 3.0
    checks = {p.check for p in validate_sessions(df, SOURCE)}
    assert {"data.unknown-column", "data.kind", "data.time-order", "data.answer-range"} <= checks
    assert all(p.location.file == SOURCE for p in validate_sessions(df, SOURCE))


def test_csv_line_numbers_point_at_the_row(tmp_path: Path) -> None:
    df = small_frame()
    df.loc[3, "kind"] = "middle"
    path = tmp_path / "bad.csv"
    write_sessions(df, path)
    problem = only_problem(read_sessions(path), "data.kind")
    line = path.read_text().splitlines()[problem.location.line - 1]
    assert ",middle," in line


# --- checking against a model -----------------------------------------------------------------


def test_check_against_model_accepts_a_fitting_table() -> None:
    df = small_frame()
    assert (
        check_against_model(df, SOURCE, ["input.n_hints", "reward_given"], ["emotion.bored"]) == []
    )


def test_check_against_model_reports_missing_columns() -> None:
    found = check_against_model(small_frame(), SOURCE, ["n_wrong_attempts"], ["emotion.frustrated"])
    assert [p.check for p in found] == ["data.model-input-missing", "data.model-variable-missing"]
    assert "'input.n_wrong_attempts'" in found[0].message
    assert "'emotion.frustrated'" in found[1].message


def test_check_against_model_reports_unmeasured_variables() -> None:
    df = small_frame()
    # goal.get_help is answered only at the help row: no data point has it
    (never,) = check_against_model(df, SOURCE, [], ["goal.get_help"])
    assert never.severity is Severity.ERROR
    df.loc[0, ["emotion.bored", "emotion.bored:raw"]] = math.nan
    (some,) = check_against_model(df, SOURCE, [], ["emotion.bored"])
    assert some.severity is Severity.WARNING
    assert some.location.line == 2


# --- scale, normalization ---------------------------------------------------------------------


def test_default_mapping_is_the_study_s() -> None:
    assert [DEFAULT_SCALE.to_unit(v) for v in (0, 5, 10)] == [-1.0, 0.0, 1.0]
    assert DEFAULT_SCALE.to_unit(7) == pytest.approx(7 / 10 * 2 - 1)


def test_scale_needs_hi_above_lo() -> None:
    with pytest.raises(ValueError, match="hi > lo"):
        Scale(5, 5)


@given(
    lo=st.floats(-100, 100),
    width=st.floats(0.5, 100),
    fraction=st.floats(0, 1),
)
def test_scale_maps_its_range_onto_unit_interval(lo: float, width: float, fraction: float) -> None:
    scale = Scale(lo, lo + width)
    value = lo + fraction * width
    x = scale.to_unit(value)
    assert -1 - 1e-9 <= x <= 1 + 1e-9
    assert scale.from_unit(x) == pytest.approx(value, abs=1e-9 * max(1.0, abs(value)))


def test_input_maxima_replace_zero_by_one() -> None:
    df = small_frame().assign(**{"input.zero": 0.0})
    assert input_maxima(df, ["input.n_hints", "input.zero"]) == {
        "input.n_hints": 2.0,
        "input.zero": 1.0,
    }


def test_input_maxima_are_per_participant() -> None:
    df = small_frame()
    df.loc[0, "participant"] = "008"
    with pytest.raises(DataError, match="per participant"):
        input_maxima(df, ["input.n_hints"])


# --- reading and writing ----------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    df = tidy_dtypes(small_frame())
    path = tmp_path / f"sessions{suffix}"
    write_sessions(df, path)
    loaded = load_sessions(path)
    pd.testing.assert_frame_equal(loaded, df)
    assert loaded["participant"].iloc[0] == "007"  # ids stay text


def test_load_lists_every_problem(tmp_path: Path) -> None:
    df = small_frame()
    df.loc[0, "kind"] = "middle"
    df.loc[2, "time"] = 5.0
    path = tmp_path / "bad.csv"
    write_sessions(df, path)
    with pytest.raises(SessionDataError) as caught:
        load_sessions(path)
    assert isinstance(caught.value, DataError)
    errors = [p for p in caught.value.problems if p.severity is Severity.ERROR]
    assert {p.check for p in errors} == {"data.kind", "data.time-order"}
    assert f"{path}:2:" in str(caught.value) and f"{path}:4:" in str(caught.value)


def test_load_ignores_warnings(tmp_path: Path) -> None:
    path = tmp_path / "extra.csv"
    write_sessions(small_frame().assign(note=1.0), path)
    assert "note" in load_sessions(path).columns


@pytest.mark.parametrize("name", ["missing.csv", "sessions.xlsx"])
def test_unreadable_files(tmp_path: Path, name: str) -> None:
    with pytest.raises(InputUnreadableError):
        load_sessions(tmp_path / name)


def test_corrupt_parquet_is_unreadable(tmp_path: Path) -> None:
    path = tmp_path / "sessions.parquet"
    path.write_text("not parquet")
    with pytest.raises(InputUnreadableError):
        load_sessions(path)


def test_write_rejects_unknown_extension(tmp_path: Path) -> None:
    with pytest.raises(DataError):
        write_sessions(small_frame(), tmp_path / "sessions.txt")


# --- mmm data check ---------------------------------------------------------------------------


def test_data_commands_are_registered() -> None:
    assert "mmm_toolkit.cli.data_commands" in COMMAND_MODULES


def test_check_valid_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "ok.parquet"
    write_sessions(small_frame(), path)
    assert main(["data", "check", str(path)]) == 0
    assert "0 error(s)" in capsys.readouterr().out


def test_check_invalid_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = small_frame()
    df.loc[2, "time"] = 5.0
    path = tmp_path / "bad.csv"
    write_sessions(df, path)
    assert main(["data", "check", str(path)]) == 1
    out = capsys.readouterr().out
    assert f"{path}:4: error [data.time-order] column 'time'" in out
    assert "(fix: " in out


def test_check_only_warnings_exits_0(tmp_path: Path) -> None:
    path = tmp_path / "warn.csv"
    write_sessions(small_frame().assign(note=1.0), path)
    assert main(["data", "check", str(path)]) == 0


def test_check_custom_scale(tmp_path: Path) -> None:
    path = tmp_path / "likert.csv"
    write_sessions(likert_frame(), path)
    assert main(["data", "check", str(path)]) == 1
    assert main(["data", "check", "--scale", "1", "7", str(path)]) == 0


def test_check_unreadable_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["data", "check", str(tmp_path / "missing.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_interleaved_sessions_are_checked_each_on_its_own() -> None:
    # Session 2's rows come between session 1's: each session's order is its own.
    df = small_frame().iloc[[0, 3, 1, 4, 2]].reset_index(drop=True)
    assert validate_sessions(df, SOURCE) == []
    df.loc[4, "time"] = 9.0  # session 1's end, now before its mid at 10.0 (line 2)
    df.loc[3, "index"] = 0  # session 2's end repeats the index of its mid
    problems = [(p.check, p.location.line) for p in validate_sessions(df, SOURCE)]
    assert problems == [("data.index-order", 5), ("data.time-order", 6)]


def test_an_out_of_place_row_is_one_problem_against_the_largest_earlier_time() -> None:
    df = small_frame()
    df.loc[0, "time"] = 40.0  # every later row of session 1 is before it
    [first, second] = problems_of(df, "data.time-order")
    assert (first.location.line, second.location.line) == (3, 4)
    assert "10 is before 40" in first.message and "25.5 is before 40" in second.message


# --- the former name of the episode column ---------------------------------------------------


def test_a_puzzle_column_is_read_as_episode_with_a_note(tmp_path: Path) -> None:
    path = tmp_path / "old.csv"
    small_frame().rename(columns={"episode": "puzzle"}).to_csv(path, index=False)
    with pytest.warns(MMMWarning) as notes:
        df = load_sessions(path)
    [note] = notes
    assert str(note.message).startswith(f"{path}:1: warning [data.former-column] column 'puzzle'")
    assert "puzzle" not in df.columns
    assert df["episode"].tolist() == [0, 0, 0, 0, 0]


def test_a_file_with_the_current_name_is_read_without_a_note(tmp_path: Path) -> None:
    path = tmp_path / "new.csv"
    write_sessions(small_frame(), path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MMMWarning)
        assert list(read_sessions(path).columns) == list(small_frame().columns)


def test_a_puzzle_column_beside_episode_is_an_unknown_column(tmp_path: Path) -> None:
    path = tmp_path / "both.csv"
    df = small_frame()
    df["puzzle"] = 7
    write_sessions(df, path)
    read = read_sessions(path)
    assert read["episode"].tolist() == [0, 0, 0, 0, 0] and read["puzzle"].tolist() == [7] * 5
    assert [p.check for p in validate_sessions(read, SOURCE)] == ["data.unknown-column"]


def test_data_check_prints_the_note_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "old.csv"
    small_frame().rename(columns={"episode": "puzzle"}).to_csv(path, index=False)
    assert main(["data", "check", str(path)]) == 0
    err = capsys.readouterr().err
    expected = f"mmm data: {path}:1: warning [data.former-column] column 'puzzle' read as 'episode'"
    assert err.startswith(expected) and "(fix: rename the column to 'episode')" in err
    assert err.count("\n") == 1
