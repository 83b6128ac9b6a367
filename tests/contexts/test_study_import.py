"""Import of the Nao chess study's Reply workbooks, checked against truth_demo01.json."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import openpyxl
import pandas as pd
import pytest
import yaml

from mmm_toolkit.cli.main import main
from mmm_toolkit.contexts.chess.study_import import (
    _Performance,
    _Questionnaire,
    data_point_kinds,
    import_study,
    parse_wrong_attempts,
    read_study_workbook,
    regular_mid_moves,
    study_normalization,
    study_workbooks,
)
from mmm_toolkit.data import data_points, load_sessions, validate_sessions
from mmm_toolkit.errors import DataError, InputUnreadableError

# CI checks the repository out with ../shared beside it.
STUDY = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "study_format"
needs_study = pytest.mark.skipif(not STUDY.is_dir(), reason=f"{STUDY} is not available")
PID = "demo01"


@pytest.fixture(scope="module")
def truth() -> dict[str, Any]:
    if not STUDY.is_dir():
        pytest.skip(f"{STUDY} is not available")
    data: dict[str, Any] = json.loads((STUDY / f"truth_{PID}.json").read_text())
    return data


@pytest.fixture(scope="module")
def tidy() -> pd.DataFrame:
    if not STUDY.is_dir():
        pytest.skip(f"{STUDY} is not available")
    return import_study(STUDY, PID)


def session_rows(df: pd.DataFrame, session: int) -> pd.DataFrame:
    return df[df["session"] == session].reset_index(drop=True)


# --- pure helpers -----------------------------------------------------------------------------


@pytest.mark.parametrize(("n", "moves"), [(3, 1), (5, 1), (7, 2), (9, 2), (11, 3)])
def test_regular_mid_point_follows_the_move_rule(n: int, moves: int) -> None:
    assert regular_mid_moves(n) == moves


@pytest.mark.parametrize(
    ("text", "moves"), [("[]", []), ("[0, 2]", [0, 2]), ("[3]", [3]), ("[1, , 2]", [1, 0, 2])]
)
def test_wrong_attempts_list(text: str, moves: list[int]) -> None:
    assert parse_wrong_attempts(text) == moves


def point(puzzle: int, j: int, role: str = "plain") -> _Questionnaire:
    return _Questionnaire(f"Step {puzzle}.{j}", puzzle, j, role, {})


def row(moves: int, level: int = 4, skipped: bool = False) -> _Performance:
    inputs = {"input.puzzle_difficulty": float(level), "input.skipped_puzzle": float(skipped)}
    return _Performance(0, 0.0, False, moves, inputs)


def test_timer_points_before_and_after_the_regular_one() -> None:
    # N = 9 (5 human moves at the end): the regular point follows move 2
    points = [point(0, 0), point(0, 1), point(0, 2), point(0, 3, "end")]
    rows = [row(0), row(2), row(3), row(5)]
    assert data_point_kinds(points, rows) == ["timer", "mid", "timer", "end"]


def test_skipped_puzzle_uses_the_level_band() -> None:
    # level 5 (N = 9 or 11): 1 move done is too early for the regular point, 2 is it
    points = [point(0, 0), point(0, 1), point(0, 2, "end")]
    rows = [row(1, level=5), row(2, level=5), row(2, level=5, skipped=True)]
    assert data_point_kinds(points, rows) == ["timer", "mid", "end"]


def test_skipped_before_the_regular_point_has_no_mid() -> None:
    points = [point(0, 0), point(0, 1, "end"), point(1, 0)]
    rows = [row(0, level=0), row(0, level=0, skipped=True), row(1, level=0)]
    assert data_point_kinds(points, rows) == ["timer", "end", "mid"]


# --- the demo01 import ------------------------------------------------------------------------


def test_every_data_point_is_accounted_for(tidy: pd.DataFrame, truth: dict[str, Any]) -> None:
    points = data_points(tidy)
    assert len(points) == len(truth["trajectory"]) == 60
    assert points.groupby("session").size().tolist() == [34, 26]
    assert [s["n_data_points"] for s in truth["sessions"]] == [34, 26]


def test_data_points_match_the_trajectory(tidy: pd.DataFrame, truth: dict[str, Any]) -> None:
    points = data_points(tidy)
    for (_, row), record in zip(points.iterrows(), truth["trajectory"], strict=True):
        context = record["sheet"], record["session"]
        assert row["label"] == record["sheet"], context
        assert row["session"] == record["session"], context
        assert row["episode"] == record["puzzle"], context
        assert row["kind"] == record["kind"], context
        for name, value in record["input"].items():
            if name != "input.n_wrong_attempts_per_move":
                assert row[name] == float(value), (context, name)
        for name, value in record["answers"].items():
            if name.startswith("action."):
                assert row[name] == value, (context, name)
            else:
                assert row[f"{name}:raw"] == value, (context, name)
                assert row[name] == pytest.approx(value / 10 * 2 - 1, abs=1e-12), (context, name)


def test_kinds_include_every_kind(tidy: pd.DataFrame, truth: dict[str, Any]) -> None:
    counts = tidy["kind"].value_counts().to_dict()
    assert counts["timer"] == truth["summary"]["n_timer_data_points"] == 3
    assert counts["mid"] + counts["timer"] + counts["end"] == 60


def test_help_rows(tidy: pd.DataFrame, truth: dict[str, Any]) -> None:
    help_rows = tidy[tidy["kind"] == "help"]
    expected = [
        (s["session"], h["sheet"], h["value"]) for s in truth["sessions"] for h in s["help_sheets"]
    ]
    got = list(
        zip(help_rows["session"], help_rows["label"], help_rows["goal.get_help:raw"], strict=True)
    )
    assert got == expected
    assert help_rows["input.n_hints"].isna().all()  # a help request has no Performance row


def test_quit_rows(tidy: pd.DataFrame, truth: dict[str, Any]) -> None:
    quits = tidy[tidy["kind"] == "quit"]
    assert quits["label"].tolist() == [s["quit"]["sheet"] for s in truth["sessions"]]
    for (_, row), session in zip(quits.iterrows(), truth["sessions"], strict=True):
        assert row["index"] == len(session_rows(tidy, session["session"])) - 1  # the last row
        for name, value in session["quit"]["answers"].items():
            assert row[f"{name}:raw"] == value
    # inputs come from the Performance row with Quit == True
    assert quits["input.time_to_solve"].tolist() == pytest.approx([11.941964, 32.852929])


def test_time_accumulates_puzzle_times(tidy: pd.DataFrame) -> None:
    first = session_rows(tidy, 1)
    # puzzle 1's first point: puzzle 0's final time_2_solve + its own
    assert first.loc[2, "time"] == pytest.approx(55.14557260004665 + 37.39190370522917)
    for session in (1, 2):
        rows = session_rows(tidy, session)
        assert rows["time"].is_monotonic_increasing
        assert rows["index"].tolist() == list(range(len(rows)))


def test_import_is_valid_tidy_data(tidy: pd.DataFrame) -> None:
    assert validate_sessions(tidy, "demo01") == []
    assert not any(c.endswith("_per_move") for c in tidy.columns)  # numeric file only


def test_normalization_is_the_truth_s(tidy: pd.DataFrame, truth: dict[str, Any]) -> None:
    assert study_normalization(tidy) == truth["normalization"]


# --- finding the workbooks --------------------------------------------------------------------


@needs_study
def test_workbooks_stop_at_the_first_gap(tmp_path: Path) -> None:
    shutil.copy(STUDY / f"Reply_{PID}_1.xlsx", tmp_path / f"Reply_{PID}_1.xlsx")
    shutil.copy(STUDY / f"Reply_{PID}_2.xlsx", tmp_path / f"Reply_{PID}_3.xlsx")
    assert study_workbooks(tmp_path, PID) == [tmp_path / f"Reply_{PID}_1.xlsx"]
    assert set(import_study(tmp_path, PID)["session"]) == {1}


def test_no_workbooks_is_unreadable(tmp_path: Path) -> None:
    with pytest.raises(InputUnreadableError, match=f"Reply_{PID}_1.xlsx"):
        import_study(tmp_path, PID)
    with pytest.raises(InputUnreadableError):
        import_study(tmp_path / "missing", PID)


def test_corrupt_workbook_is_unreadable(tmp_path: Path) -> None:
    (tmp_path / f"Reply_{PID}_1.xlsx").write_text("not a workbook")
    with pytest.raises(InputUnreadableError):
        import_study(tmp_path, PID)


# --- damaged workbooks ------------------------------------------------------------------------

Edit = Callable[[Any], None]


def damaged(tmp_path: Path, edit: Edit, session: int = 1) -> Path:
    """A copy of the demo workbook of `session` after `edit(workbook)`."""
    path = tmp_path / f"Reply_{PID}_{session}.xlsx"
    workbook = openpyxl.load_workbook(STUDY / path.name)
    edit(workbook)
    workbook.save(path)
    return path


def set_cell(sheet: str, column: str, row: int, value: object) -> Edit:
    """Put `value` in `column` (by header) at data row `row` (0-based) of `sheet`."""

    def edit(workbook: Any) -> None:
        worksheet = workbook[sheet]
        header = [cell.value for cell in worksheet[1]]
        worksheet.cell(row=row + 2, column=header.index(column) + 1, value=value)

    return edit


def rename_column(sheet: str, column: str, new: str) -> Edit:
    def edit(workbook: Any) -> None:
        for cell in workbook[sheet][1]:
            if cell.value == column:
                cell.value = new

    return edit


def delete_sheet(sheet: str) -> Edit:
    def edit(workbook: Any) -> None:
        del workbook[sheet]

    return edit


def import_error(path: Path) -> DataError:
    with pytest.raises(DataError) as caught:
        read_study_workbook(path, PID, 1)
    return caught.value


@needs_study
@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (delete_sheet("Performance"), ["sheet 'Performance' is missing"]),
        (delete_sheet("Puzzle list"), ["sheet 'Puzzle list' is missing"]),
        (
            delete_sheet("Step 3.1.puzzle_end"),
            ["sheet 'Performance'", "column 'Step'", "'Step 4.0'", "column 'Quit'"],
        ),
        (
            rename_column("Performance", "time_2_solve", "time_to_solve"),
            ["sheet 'Performance', column 'time_2_solve': column is missing"],
        ),
        (
            rename_column("Step 2.0", "Value", "Answer"),
            ["sheet 'Step 2.0', column 'Value': column is missing"],
        ),
        (
            rename_column("Puzzle list", "difficulty", "level"),
            ["sheet 'Puzzle list', column 'difficulty'"],
        ),
        (
            set_cell("Performance", "time_2_solve", 4, "abc"),
            ["sheet 'Performance', row 6, column 'time_2_solve': expected a number, got 'abc'"],
        ),
        (
            set_cell("Performance", "n_hints", 0, 1.5),
            ["sheet 'Performance', row 2, column 'n_hints': expected a whole number"],
        ),
        (
            set_cell("Performance", "n_wrong_attempts", 2, "[1, x]"),
            ["sheet 'Performance', row 4, column 'n_wrong_attempts'"],
        ),
        (
            set_cell("Performance", "reward_given", 1, "maybe"),
            ["sheet 'Performance', row 3, column 'reward_given': expected True or False"],
        ),
        (
            set_cell("Step 0.0", "Value", 3, "five"),
            ["sheet 'Step 0.0', row 5, column 'Value': expected a number"],
        ),
        (set_cell("Step 0.0", "Value", 3, 11), ["sheet 'Step 0.0', row 5, column 'Value'"]),
        (
            set_cell("Step 0.1.puzzle_end", "Value", 7, 2),
            ["sheet 'Step 0.1.puzzle_end', row 9, column 'Value': 2 is outside 0..1"],
        ),
        (
            set_cell("Step 0.0", "Var Name", 0, "difficulty"),
            ["sheet 'Step 0.0', row 2, column 'Var Name': unknown question"],
        ),
    ],
)
def test_damaged_workbook_names_sheet_and_column(
    tmp_path: Path, edit: Edit, expected: list[str]
) -> None:
    path = damaged(tmp_path, edit)
    error = import_error(path)
    message = str(error)
    assert path.name in message
    for part in expected:
        assert part in message


@needs_study
def test_damage_is_located_in_the_right_file(tmp_path: Path) -> None:
    shutil.copy(STUDY / f"Reply_{PID}_1.xlsx", tmp_path)
    damaged(tmp_path, set_cell("Performance", "Step", 3, 7.0), session=2)
    with pytest.raises(DataError) as caught:
        import_study(tmp_path, PID)
    problems = getattr(caught.value, "problems", [])
    assert problems, "the error carries its problems"
    assert all(Path(p.location.file).name == f"Reply_{PID}_2.xlsx" for p in problems)
    assert problems[0].location.line == 5  # Excel row of data row 3


@needs_study
def test_every_problem_of_a_workbook_is_reported(tmp_path: Path) -> None:
    def edit(workbook: Any) -> None:
        set_cell("Performance", "time_2_solve", 0, "abc")(workbook)
        set_cell("Step 1.0", "Value", 0, "x")(workbook)

    message = str(import_error(damaged(tmp_path, edit)))
    assert "'time_2_solve'" in message and "'Step 1.0'" in message


# --- mmm chess import-study --------------------------------------------------------------------


@needs_study
@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_cli_import_study(
    tmp_path: Path, suffix: str, capsys: pytest.CaptureFixture[str], truth: dict[str, Any]
) -> None:
    output = tmp_path / f"tidy{suffix}"
    argv = ["chess", "import-study", str(STUDY), "--participant", PID, "-o", str(output)]
    assert main(argv) == 0
    summary = capsys.readouterr().out
    assert "2 sessions, 60 data points, 3 help rows, 2 quit rows" in summary
    assert len(summary.strip().splitlines()) == 1
    norm = tmp_path / "tidy.normalization.yaml"
    assert norm.read_text().startswith("#")
    assert yaml.safe_load(norm.read_text()) == truth["normalization"]
    pd.testing.assert_frame_equal(load_sessions(output), import_study(STUDY, PID))
    assert main(["data", "check", str(output)]) == 0


@needs_study
def test_cli_import_study_errors(tmp_path: Path) -> None:
    bad = ["chess", "import-study", str(STUDY), "--participant", PID, "-o"]
    assert main([*bad, str(tmp_path / "tidy.xlsx")]) == 1  # unknown output type
    assert main([*bad[:2], str(tmp_path / "missing"), *bad[3:], str(tmp_path / "t.csv")]) == 2
    damaged(tmp_path, delete_sheet("Performance"))
    assert main([*bad[:2], str(tmp_path), *bad[3:], str(tmp_path / "t.csv")]) == 1
