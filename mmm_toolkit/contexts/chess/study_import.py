"""Import of the Nao chess study's ``Reply_<pid>_<n>.xlsx`` workbooks into the tidy session format.

The workbook format is described in ``data/README.md`` §1; this module follows its §1.4:

- data points are the questionnaire sheets named ``Step p.j`` or ``Step p.j.puzzle_end``, in
  workbook order, paired k-th with the k-th ``Performance`` row with ``Quit == False``;
- ``Step p.j.help.h`` and ``Step p.j.quit`` sheets become rows of kind ``help`` / ``quit`` (not
  data points); the quit row takes its inputs from the ``Performance`` row with ``Quit == True``.

Kinds. ``.puzzle_end`` sheets are ``end``. A plain ``Step p.j`` sheet is the puzzle's regular
mid-puzzle point (``mid``) or an extra one written after 200 s without a questionnaire
(``timer``); the sheet name does not say which, so the importer decides from the number of
human moves completed (the length of the ``n_wrong_attempts`` list). The regular point is
written right after human move m, the move at half-move index floor(N/2) - 1 rounded down to
even, so m = 1 for N = 3 or 5, 2 for N = 7 or 9, 3 for N = 11. N is known when the puzzle was
solved (its end row lists all ceil(N/2) human moves, N = 2 * moves - 1); for a skipped or
unfinished puzzle the difficulty level's half-move band (3, 3, 5, 5-7, 7-9, 9-11) gives the
candidates. The regular point is the puzzle's first plain sheet at m completed moves; every
other plain sheet is ``timer`` (a puzzle skipped before move m has no ``mid``). This reproduces
the kinds of ``truth_demo01.json``. One case stays ambiguous: in a skipped or unfinished puzzle
of level 3 (m = 1 or 2) or 5 (m = 2 or 3), a timer point at the smaller m that precedes the
regular point is read as the regular one.

Time. The study has no wall clock, only ``time_2_solve`` (per puzzle, questionnaire time
excluded). ``time`` is the cumulative puzzle time: ``time_2_solve`` plus the final
``time_2_solve`` of every earlier puzzle of the session. A help row takes the time of the latest
earlier row of its puzzle (0 into the puzzle if none), a lower bound: the help request itself
is not timed.
"""

from __future__ import annotations

import math
import re
import zipfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import openpyxl
import pandas as pd

from mmm_toolkit.data.sessions import (
    DEFAULT_SCALE,
    RAW_SUFFIX,
    REQUIRED_COLUMNS,
    Scale,
    SessionDataError,
    input_maxima,
    tidy_dtypes,
    validate_sessions,
)
from mmm_toolkit.errors import InputUnreadableError, Location, Problem, Severity, describe
from mmm_toolkit.files import finite_number

PUZZLE_LIST = "Puzzle list"
PERFORMANCE = "Performance"
_STEP_RE = re.compile(
    r"Step (?P<puzzle>\d+)\.(?P<j>\d+)(?P<suffix>\.puzzle_end|\.quit|\.help\.\d+)?"
)

# (Type, Var Name) of the questionnaire rows -> canonical id. ActionChessGame rows are actions.
VARIABLE_IDS: dict[tuple[str, str], str] = {
    ("Belief", "game difficulty"): "belief.game_difficulty",
    ("Goal", "change game difficulty"): "goal.change_game_difficulty",
    ("Goal", "quit game"): "goal.quit_game",
    ("Goal", "get help"): "goal.get_help",
    ("Goal", "skip puzzle"): "goal.skip_puzzle",
    ("Emotion", "confident/frustrated"): "emotion.frustrated",
    ("Emotion", "interested/bored"): "emotion.bored",
    ("ActionChessGame", "ask for easier game"): "action.ask_easier_game",
    ("ActionChessGame", "ask for more difficult game"): "action.ask_harder_game",
}
ACTION_TYPE = "ActionChessGame"

# Inputs divided by the participant's maxima in the study's perception model (§1.4).
NORMALIZED_INPUTS = (
    "input.n_hints",
    "input.n_wrong_attempts",
    "input.puzzle_difficulty",
    "input.proportion_of_moves_revealed",
    "input.time_to_solve",
)

# Half-moves after the set-up move, per difficulty level, of the study's puzzle pools.
HALF_MOVES_BY_LEVEL: dict[int, tuple[int, ...]] = {
    0: (3,),
    1: (3,),
    2: (5,),
    3: (5, 7),
    4: (7, 9),
    5: (9, 11),
}


class _CellError(ValueError):
    """A cell whose content does not fit its column; the message says what was expected."""


def _number(value: object) -> float:
    # bool is an int subclass; True in a numeric column is a damaged cell, not 1.
    number = finite_number(value)
    if number is None:
        raise _CellError(f"expected a number, got {describe(value)}")
    return number


def _integer(value: object) -> float:
    number = _number(value)
    if not number.is_integer():
        raise _CellError(f"expected a whole number, got {describe(value)}")
    return number


def _boolean(value: object) -> float:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "false"):
        return float(value.strip().lower() == "true")
    if isinstance(value, int | float) and value in (0, 1):
        return float(value)
    raise _CellError(f"expected True or False, got {describe(value)}")


def parse_wrong_attempts(value: object) -> list[int]:
    """The per-move list, e.g. ``"[0, 2]"`` -> [0, 2]; an empty item reads as 0 (§1.2)."""
    if not isinstance(value, str) or not value.strip().startswith("["):
        raise _CellError(f"expected a list as text like '[0, 2]', got {describe(value)}")
    body = value.strip().removeprefix("[").removesuffix("]")
    if not body.strip():
        return []
    try:
        return [int(item) if item.strip() else 0 for item in body.split(",")]
    except ValueError:
        raise _CellError(f"expected whole numbers in the list, got {describe(value)}") from None


def _wrong_attempts_sum(value: object) -> float:
    return float(sum(parse_wrong_attempts(value)))


Parser = Callable[[object], float]
# Performance column -> (input id, parser).
PERFORMANCE_INPUTS: dict[str, tuple[str, Parser]] = {
    "n_hints": ("input.n_hints", _integer),
    "n_wrong_attempts": ("input.n_wrong_attempts", _wrong_attempts_sum),
    "puzzle_difficulty": ("input.puzzle_difficulty", _integer),
    "proportion_of_moves_revealed": ("input.proportion_of_moves_revealed", _number),
    "time_2_solve": ("input.time_to_solve", _number),
    "nao_helping": ("input.nao_helping", _boolean),
    "nao_offering_rewards": ("input.nao_offering_rewards", _boolean),
    "reward_given": ("input.reward_given", _boolean),
    "skipped_puzzle": ("input.skipped_puzzle", _boolean),
}
INPUT_IDS = tuple(input_id for input_id, _ in PERFORMANCE_INPUTS.values())


def _answer_columns() -> list[str]:
    columns = []
    for (kind, _), variable in VARIABLE_IDS.items():
        columns += [variable] if kind == ACTION_TYPE else [variable, variable + RAW_SUFFIX]
    return columns


COLUMNS = [*REQUIRED_COLUMNS, "label", *INPUT_IDS, *_answer_columns()]


# --- sheets -----------------------------------------------------------------------------------


@dataclass
class _Sheet:
    """One worksheet's cells; data row i is Excel row i + 2 (row 1 is the header)."""

    file: str
    name: str
    header: tuple[object, ...]
    rows: list[tuple[object, ...]]
    problems: list[Problem] = field(default_factory=list)

    def problem(self, row: int | None, column: str, message: str, fix: str) -> None:
        """Record an error at a data row (None: the sheet or its header) and column."""
        where = f"sheet '{self.name}'"
        where += "" if row is None else f", row {row + 2}"
        where += f", column '{column}'" if column else ""
        line = 1 if row is None else row + 2
        problem = Problem(
            Severity.ERROR, "study.workbook", Location(self.file, line), f"{where}: {message}", fix
        )
        # A cell read twice (n_wrong_attempts gives the sum and the move count) reports once.
        if problem not in self.problems:
            self.problems.append(problem)

    def columns(self, names: Iterable[str]) -> dict[str, int] | None:
        """Positions of the named columns; None (and a problem per column) if any is missing."""
        found = {str(h): i for i, h in enumerate(self.header) if h is not None}
        missing = [name for name in names if name not in found]
        for name in missing:
            self.problem(None, name, "column is missing", f"restore the header '{name}'")
        return None if missing else {name: found[name] for name in names}

    def value(self, row: int, position: int) -> object:
        """The raw cell value; None for a cell beyond the row's end."""
        cells = self.rows[row]
        return cells[position] if position < len(cells) else None

    def cell(self, row: int, column: str, position: int, parse: Parser) -> float:
        """The parsed cell, or NaN after recording a problem."""
        try:
            return parse(self.value(row, position))
        except _CellError as error:
            self.problem(row, column, str(error), "correct the cell")
            return math.nan


def _read_sheets(path: Path) -> dict[str, _Sheet]:
    """Every worksheet's cell values (read-only mode: several times faster than pandas)."""
    try:
        workbook = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except (OSError, zipfile.BadZipFile, KeyError, ValueError) as error:
        raise InputUnreadableError(
            f"{path}: not readable ({error}); expected an Excel workbook (.xlsx) of the study "
            "with a Performance sheet"
        ) from None
    try:
        sheets = {}
        for worksheet in workbook.worksheets:
            # Read-only sheets may report trailing empty rows; they carry nothing.
            rows = [
                r for r in worksheet.iter_rows(values_only=True) if any(c is not None for c in r)
            ]
            header = rows[0] if rows else ()
            sheets[worksheet.title] = _Sheet(str(path), worksheet.title, header, rows[1:])
        return sheets
    finally:
        workbook.close()


# --- Performance and questionnaires -----------------------------------------------------------


@dataclass(frozen=True)
class _Performance:
    row: int  # data row in the sheet (Excel row - 2)
    step: float
    quit: bool
    moves: int  # human moves completed (entries of the n_wrong_attempts list)
    inputs: dict[str, float]


def _performance_rows(sheet: _Sheet) -> list[_Performance]:
    names = ["Step", *PERFORMANCE_INPUTS, "Quit"]
    positions = sheet.columns(names)
    if positions is None:
        return []
    rows = []
    for i in range(len(sheet.rows)):
        inputs = {
            input_id: sheet.cell(i, column, positions[column], parse)
            for column, (input_id, parse) in PERFORMANCE_INPUTS.items()
        }
        moves = sheet.cell(
            i,
            "n_wrong_attempts",
            positions["n_wrong_attempts"],
            lambda v: float(len(parse_wrong_attempts(v))),
        )
        step = sheet.cell(i, "Step", positions["Step"], _number)
        quit_ = sheet.cell(i, "Quit", positions["Quit"], _boolean)
        rows.append(
            _Performance(i, step, quit_ == 1.0, 0 if math.isnan(moves) else int(moves), inputs)
        )
    return rows


@dataclass(frozen=True)
class _Questionnaire:
    sheet: str
    puzzle: int
    j: int
    role: str  # "plain" (mid or timer), "end", "help" or "quit"
    answers: dict[str, float]  # canonical id -> Value as given

    @property
    def is_point(self) -> bool:
        return self.role in ("plain", "end")


def _sheet_role(suffix: str | None) -> str:
    if suffix is None:
        return "plain"
    if suffix == ".puzzle_end":
        return "end"
    return "quit" if suffix == ".quit" else "help"


def _answer(sheet: _Sheet, row: int, kind: str, position: int, scale: Scale) -> float:
    value = sheet.cell(row, "Value", position, _integer)
    if math.isnan(value):
        return value
    allowed = (0.0, 1.0) if kind == ACTION_TYPE else (scale.lo, scale.hi)
    if not allowed[0] <= value <= allowed[1]:
        sheet.problem(
            row,
            "Value",
            f"{value:g} is outside {allowed[0]:g}..{allowed[1]:g}",
            "correct the answer",
        )
    return value


def _questionnaire(sheet: _Sheet, scale: Scale) -> _Questionnaire | None:
    match = _STEP_RE.fullmatch(sheet.name)
    if match is None:
        sheet.problem(
            None,
            "",
            "not a questionnaire sheet name 'Step p.j[.puzzle_end|.quit|.help.h]'",
            "restore the sheet's name",
        )
        return None
    role = _sheet_role(match["suffix"])
    puzzle, j = int(match["puzzle"]), int(match["j"])
    positions = sheet.columns(["Type", "Var Name", "Value"])
    if positions is None:
        return _Questionnaire(sheet.name, puzzle, j, role, {})
    answers: dict[str, float] = {}
    for i in range(len(sheet.rows)):
        key = (str(sheet.value(i, positions["Type"])), str(sheet.value(i, positions["Var Name"])))
        variable = VARIABLE_IDS.get(key)
        if variable is None or variable in answers:
            problem = "unknown question" if variable is None else "question asked twice"
            sheet.problem(
                i,
                "Var Name",
                f"{problem} {key[0]} / {key[1]!r}",
                "restore the study's Type and Var Name",
            )
            continue
        answers[variable] = _answer(sheet, i, key[0], positions["Value"], scale)
    return _Questionnaire(sheet.name, puzzle, j, role, answers)


def _check_puzzle_list(sheet: _Sheet | None, path: Path, puzzles: Iterable[int]) -> list[Problem]:
    if sheet is None:
        return [_missing_sheet(path, PUZZLE_LIST)]
    positions = sheet.columns(["Puzzle number", "difficulty", "fen"])
    if positions is not None:
        for i in range(len(sheet.rows)):
            sheet.cell(i, "Puzzle number", positions["Puzzle number"], _integer)
            sheet.cell(i, "difficulty", positions["difficulty"], _integer)
        beyond = [p for p in puzzles if p >= len(sheet.rows)]
        if beyond:
            sheet.problem(
                None,
                "",
                f"{len(sheet.rows)} puzzles listed, but questionnaires "
                f"exist for puzzle {max(beyond)}",
                "restore the missing puzzle rows",
            )
    return sheet.problems


def _missing_sheet(path: Path, name: str) -> Problem:
    return Problem(
        Severity.ERROR,
        "study.workbook",
        Location(str(path)),
        f"sheet '{name}' is missing",
        f"restore the sheet '{name}'",
    )


# --- pairing and kinds ------------------------------------------------------------------------


def _check_pairs(
    sheet: _Sheet,
    questionnaires: Sequence[_Questionnaire],
    rows: Sequence[_Performance],
    quit_: bool,
) -> None:
    """The k-th sheet pairs with the k-th row; Step = p + 0.1 j confirms each pair."""
    if len(questionnaires) != len(rows):
        what = "quit" if quit_ else "data-point"
        sheet.problem(
            None,
            "Quit",
            f"{len(rows)} rows with Quit == {quit_} but {len(questionnaires)} {what} sheets "
            "to pair them with",
            "restore the missing questionnaire sheets or Performance rows",
        )
    for questionnaire, row in zip(questionnaires, rows, strict=False):
        expected = questionnaire.puzzle + 0.1 * questionnaire.j
        if not math.isnan(row.step) and not math.isclose(row.step, expected, abs_tol=1e-6):
            sheet.problem(
                row.row,
                "Step",
                f"Step {row.step:g} pairs with sheet "
                f"'{questionnaire.sheet}', which expects Step {expected:g}",
                "restore the missing questionnaire sheet or Performance row",
            )
            break  # every later pair is shifted too


Pairs = dict[int, tuple[_Performance, str]]


def _pair(sheet: _Sheet, questionnaires: Sequence[_Questionnaire]) -> Pairs:
    """Questionnaire position -> (its Performance row, its kind); help sheets are unpaired."""
    rows = _performance_rows(sheet)
    point_at = [k for k, q in enumerate(questionnaires) if q.is_point]
    quit_at = [k for k, q in enumerate(questionnaires) if q.role == "quit"]
    point_rows = [r for r in rows if not r.quit]
    quit_rows = [r for r in rows if r.quit]
    points = [questionnaires[k] for k in point_at]
    _check_pairs(sheet, points, point_rows, quit_=False)
    _check_pairs(sheet, [questionnaires[k] for k in quit_at], quit_rows, quit_=True)
    if sheet.problems:
        return {}
    kinds = data_point_kinds(points, point_rows)
    pairs = {k: (row, kind) for k, row, kind in zip(point_at, point_rows, kinds, strict=True)}
    return pairs | {k: (row, "quit") for k, row in zip(quit_at, quit_rows, strict=True)}


def regular_mid_moves(n_half_moves: int) -> int:
    """Human moves completed at the regular mid point of a puzzle with N half-moves (§1.4)."""
    index = n_half_moves // 2 - 1
    index -= index % 2  # rounded down to an even index: a human move
    return index // 2 + 1


def _regular_counts(end: _Performance | None, difficulty: float) -> set[int]:
    """Candidate move counts of the regular mid point; N is exact for a solved puzzle."""
    if end is not None and end.inputs["input.skipped_puzzle"] != 1.0:
        candidates: Iterable[int] = (2 * end.moves - 1,)
    else:
        level = -1 if math.isnan(difficulty) else int(difficulty)
        candidates = HALF_MOVES_BY_LEVEL.get(level, (3, 5, 7, 9, 11))
    return {m for m in map(regular_mid_moves, candidates) if m >= 1}


def data_point_kinds(points: Sequence[_Questionnaire], rows: Sequence[_Performance]) -> list[str]:
    """mid / timer / end for each paired data point (the rule is in the module docstring)."""
    kinds = ["end" if q.role == "end" else "timer" for q in points]
    by_puzzle: dict[int, list[int]] = {}
    for k, questionnaire in enumerate(points):
        by_puzzle.setdefault(questionnaire.puzzle, []).append(k)
    for members in by_puzzle.values():
        ends = [k for k in members if kinds[k] == "end"]
        end = rows[ends[-1]] if ends else None
        counts = _regular_counts(end, rows[members[0]].inputs["input.puzzle_difficulty"])
        regular = next((k for k in members if kinds[k] != "end" and rows[k].moves in counts), None)
        if regular is not None:
            kinds[regular] = "mid"
    return kinds


# --- assembly ---------------------------------------------------------------------------------


def _puzzle_offsets(pairs: Sequence[tuple[_Questionnaire, _Performance]]) -> dict[int, float]:
    """Session time at the start of each puzzle: the sum of earlier puzzles' final times.

    `pairs` are in time order, so the last row seen for a puzzle holds its final time.
    """
    final: dict[int, float] = {}
    for questionnaire, row in pairs:
        final[questionnaire.puzzle] = row.inputs["input.time_to_solve"]
    last = max([q.puzzle for q, _ in pairs], default=-1)
    offsets, total = {}, 0.0
    for puzzle in range(last + 2):
        offsets[puzzle] = total
        total += final.get(puzzle, 0.0)
    return offsets


def _record(
    participant: str,
    session: int,
    questionnaire: _Questionnaire,
    kind: str,
    time: float,
    inputs: dict[str, float],
    scale: Scale,
) -> dict[str, object]:
    record: dict[str, object] = {
        "participant": participant,
        "session": session,
        "episode": questionnaire.puzzle,
        "kind": kind,
        "time": time,
        "label": questionnaire.sheet,
        **inputs,
    }
    for variable, value in questionnaire.answers.items():
        if variable.startswith("action."):
            record[variable] = value
        else:
            record[variable] = scale.to_unit(value)
            record[variable + RAW_SUFFIX] = value
    return record


def _records(
    participant: str,
    session: int,
    questionnaires: Sequence[_Questionnaire],
    pairs: Pairs,
    scale: Scale,
) -> list[dict[str, object]]:
    """One record per questionnaire, in workbook order; `pairs` maps its position to row, kind."""
    in_order = sorted(pairs.items())  # workbook order, so a puzzle's last row comes last
    offsets = _puzzle_offsets([(questionnaires[k], row) for k, (row, _) in in_order])
    latest: dict[int, float] = {}  # latest time_2_solve seen in each puzzle
    records = []
    for k, questionnaire in enumerate(questionnaires):
        offset = offsets.get(questionnaire.puzzle, math.nan)
        if k in pairs:
            row, kind = pairs[k]
            latest[questionnaire.puzzle] = row.inputs["input.time_to_solve"]
            time, inputs = offset + latest[questionnaire.puzzle], row.inputs
        else:
            kind, inputs = "help", dict.fromkeys(INPUT_IDS, math.nan)
            time = offset + latest.get(questionnaire.puzzle, 0.0)
        records.append(_record(participant, session, questionnaire, kind, time, inputs, scale))
    return records


def _questionnaires(
    sheets: dict[str, _Sheet], scale: Scale
) -> tuple[list[_Questionnaire], list[Problem]]:
    """The questionnaire sheets (names containing 'Step '), in workbook order = time order."""
    named = [sheet for name, sheet in sheets.items() if "Step " in name]
    parsed = [_questionnaire(sheet, scale) for sheet in named]
    problems = [problem for sheet in named for problem in sheet.problems]
    return [q for q in parsed if q is not None], problems


def read_study_workbook(
    path: str | Path, participant: str, session: int, scale: Scale = DEFAULT_SCALE
) -> pd.DataFrame:
    """One ``Reply`` workbook as tidy rows; SessionDataError naming file, sheet and column."""
    path = Path(path)
    sheets = _read_sheets(path)
    questionnaires, problems = _questionnaires(sheets, scale)
    puzzles = {q.puzzle for q in questionnaires}
    problems += _check_puzzle_list(sheets.get(PUZZLE_LIST), path, puzzles)
    performance = sheets.get(PERFORMANCE)
    if performance is None:
        raise SessionDataError(str(path), [*problems, _missing_sheet(path, PERFORMANCE)])
    pairs = _pair(performance, questionnaires)
    problems += performance.problems
    if problems:
        raise SessionDataError(str(path), problems)
    records = _records(participant, session, questionnaires, pairs, scale)
    frame = pd.DataFrame(records, columns=COLUMNS)
    frame["index"] = range(len(frame))
    return frame


def study_workbooks(directory: str | Path, participant: str) -> list[Path]:
    """``Reply_<pid>_1.xlsx``, ``Reply_<pid>_2.xlsx``, ... up to the first missing number."""
    paths: list[Path] = []
    while (path := Path(directory) / f"Reply_{participant}_{len(paths) + 1}.xlsx").is_file():
        paths.append(path)
    return paths


def import_study(
    directory: str | Path, participant: str, scale: Scale = DEFAULT_SCALE
) -> pd.DataFrame:
    """Every session of one participant as a validated tidy frame (sessions in file order)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputUnreadableError(f"{directory}: no such directory")
    paths = study_workbooks(directory, participant)
    if not paths:
        raise InputUnreadableError(f"{directory}: no Reply_{participant}_1.xlsx")
    frames = [read_study_workbook(p, participant, n, scale) for n, p in enumerate(paths, 1)]
    frame = tidy_dtypes(pd.concat(frames, ignore_index=True))
    problems = validate_sessions(frame, str(directory), scale)
    if any(p.severity is Severity.ERROR for p in problems):
        raise SessionDataError(str(directory), problems)
    return frame


def study_normalization(df: pd.DataFrame) -> dict[str, float]:
    """The study's divisors: per-person maxima over all Performance rows (Quit row included).

    Every Performance row is a data-point or quit row of the tidy frame (help rows carry no
    inputs), so the maxima over the frame are the study's; a maximum of 0 becomes 1.
    """
    return input_maxima(df, NORMALIZED_INPUTS)
