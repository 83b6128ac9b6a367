"""The tidy session data format: one row per questionnaire, read, written and validated here.

Format (CSV or Parquet, chosen by the file extension ``.csv`` / ``.parquet``):

=============================  ==========================================================
column                         content
=============================  ==========================================================
``participant`` (str)          participant id
``session`` (int)              session number (the study counts from 1)
``index`` (int)                row counter within the session, from 0, in time order; it
                               counts every row, so ``(participant, session, index)`` is a
                               key even where help or quit rows sit between data points
``episode`` (int)              episode index within the session, from 0 (files that name
                               it ``puzzle``, its name before, are read with a note)
``kind`` (str)                 ``mid``, ``end``, ``timer`` (data points), ``help``, ``quit``
``time`` (float, s)            time since the session start, non-decreasing within a
                               session; the elapsed session time where the source records
                               it, else the cumulative sum of per-episode times (see the
                               importer of the source for which it is)
``label`` (str, optional)      the source's name for the row (e.g. the sheet name)
``input.<name>`` (float)       one column per real-life input; booleans as 0/1; required
                               (not NaN) on data points, may be NaN on help rows
``<kind>.<name>`` (float)      a measured variable, the answer mapped to [-1, 1]
``<kind>.<name>:raw`` (float)  the same answer as given, on the answer scale (default 0..10)
``action.<name>`` (float)      an observed action, 0 or 1 (NaN where not observed)
=============================  ==========================================================

Answers that were not asked at a row are NaN. ``help`` and ``quit`` rows are kept in the
table for the record but are not data points: :func:`data_points` drops them.

The mapping of an answer v on the scale (lo, hi) is x = (v - lo) / (hi - lo) * 2 - 1, so with
the default scale 0..10: 0 -> -1, 5 -> 0, 10 -> +1.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from mmm_toolkit.errors import (
    DataError,
    InputUnreadableError,
    Location,
    Problem,
    ProblemsError,
    Severity,
    describe,
    warn,
)
from mmm_toolkit.files import NUMBER_CELL, TABLE_SUFFIXES, cell_numbers, read_frame, write_table

EPISODE_COLUMN = "episode"
#: The episode column's name before it became `episode`: still read, renamed on reading.
FORMER_EPISODE_COLUMN = "puzzle"
REQUIRED_COLUMNS = ("participant", "session", "index", EPISODE_COLUMN, "kind", "time")
OPTIONAL_COLUMNS = ("label",)
TEXT_COLUMNS = ("participant", "kind", "label")
INTEGER_COLUMNS = ("session", "index", EPISODE_COLUMN)
DATA_POINT_KINDS = ("mid", "end", "timer")
RECORD_KINDS = ("help", "quit")
KINDS = DATA_POINT_KINDS + RECORD_KINDS
INPUT_PREFIX = "input."
RAW_SUFFIX = ":raw"
ACTION_KIND = "action"
SUFFIXES = TABLE_SUFFIXES

_NAME = r"[a-z_][a-z0-9_]*"
_INPUT_RE = re.compile(rf"input\.{_NAME}")
_VARIABLE_RE = re.compile(rf"(?P<kind>{_NAME})\.{_NAME}(?P<raw>:raw)?")
# Mapped values computed from integer answers are exact up to rounding; allow for it.
_TOLERANCE = 1e-9
# Numbers of data-point lines listed in a summary problem before "...".
_MAX_LINES_SHOWN = 5


@dataclass(frozen=True)
class Scale:
    """The answer scale (lo, hi) of a questionnaire item; answers map linearly to [-1, 1]."""

    lo: float = 0.0
    hi: float = 10.0

    def __post_init__(self) -> None:
        if not self.hi > self.lo:
            raise ValueError(f"answer scale needs hi > lo, got ({self.lo}, {self.hi})")

    def to_unit(self, value: float) -> float:
        """Map an answer on this scale to [-1, 1]."""
        return (value - self.lo) / (self.hi - self.lo) * 2.0 - 1.0

    def from_unit(self, x: float) -> float:
        """Map a value in [-1, 1] back to this scale."""
        return (x + 1.0) / 2.0 * (self.hi - self.lo) + self.lo


DEFAULT_SCALE = Scale()


class SessionDataError(DataError, ProblemsError):
    """Invalid session data; carries every problem found and lists them in its message."""

    def __init__(self, source: str, problems: Sequence[Problem]) -> None:
        self.source = source
        self.problems = list(problems)
        n_errors = sum(p.severity is Severity.ERROR for p in self.problems)
        lines = "\n".join(f"  {p.as_text()}" for p in self.problems)
        super().__init__(f"{n_errors} error(s) in {source}:\n{lines}")


# --- columns ----------------------------------------------------------------------------------


Role = Literal["required", "optional", "input", "variable", "raw", "action", "unknown"]
#: Columns whose booleans may be written as words (see files.BOOLEAN_WORDS).
_BOOLEAN_ROLES: tuple[Role, ...] = ("input", "action")


def column_role(name: str) -> Role:
    """Classify a column: required, optional, input, variable, raw, action or unknown."""
    if name in REQUIRED_COLUMNS:
        return "required"
    if name in OPTIONAL_COLUMNS:
        return "optional"
    if _INPUT_RE.fullmatch(name):
        return "input"
    match = _VARIABLE_RE.fullmatch(name)
    if match is None or match["kind"] == "input":
        return "unknown"
    if match["kind"] == ACTION_KIND:
        return "action" if match["raw"] is None else "unknown"
    return "raw" if match["raw"] else "variable"


def columns_with_role(df: pd.DataFrame, role: Role) -> list[str]:
    """The columns of `df` with the given role, in table order."""
    return [str(c) for c in df.columns if column_role(str(c)) == role]


def input_columns(df: pd.DataFrame) -> list[str]:
    """The ``input.*`` columns."""
    return columns_with_role(df, "input")


def variable_columns(df: pd.DataFrame) -> list[str]:
    """The mapped measured-variable columns (``<kind>.<name>``, not inputs or actions)."""
    return columns_with_role(df, "variable")


def action_columns(df: pd.DataFrame) -> list[str]:
    """The observed-action columns (``action.<name>``)."""
    return columns_with_role(df, "action")


def data_points(df: pd.DataFrame) -> pd.DataFrame:
    """The rows that are data points for identification (kinds mid, end, timer), in order."""
    return df[df["kind"].isin(DATA_POINT_KINDS)].reset_index(drop=True)


def tidy_dtypes(df: pd.DataFrame) -> pd.DataFrame:
    """A copy with the format's dtypes: text, int64 counters, float64 for everything else.

    Call it only on validated data (it raises on text in numeric columns).
    """
    out = df.copy()
    for name in out.columns:
        column = str(name)
        if column in TEXT_COLUMNS:
            out[column] = out[column].astype(str)
        elif column in INTEGER_COLUMNS:
            out[column] = _as_float(out[column]).astype("int64")
        else:
            out[column] = _values(out, column)
    return out


# --- reading and writing --------------------------------------------------------------------


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def read_sessions(path: str | Path) -> pd.DataFrame:
    """Read a tidy data file as stored, without validation (a former column name renamed).

    Raises InputUnreadableError for a missing file, an unknown extension or unparsable content.
    """
    path = Path(path)
    if _suffix(path) not in SUFFIXES:
        raise InputUnreadableError(f"{path}: unknown data file type (use .csv or .parquet)")

    # Text columns stay text (participant "007" must not become 7); only empty cells are
    # missing, so that a participant called "NA" survives.
    def read_csv(file: Path) -> pd.DataFrame:
        text = {name: str for name in TEXT_COLUMNS}
        return pd.read_csv(file, dtype=text, keep_default_na=False, na_values=[""])

    return _with_current_names(read_frame(path, "a tidy session table", read_csv), str(path))


def _with_current_names(df: pd.DataFrame, source: str) -> pd.DataFrame:
    """`df` with a column of a former name renamed to the current one, and a note saying so."""
    if FORMER_EPISODE_COLUMN not in df.columns or EPISODE_COLUMN in df.columns:
        return df
    warn(
        _warning(
            source,
            1,
            "data.former-column",
            f"column '{FORMER_EPISODE_COLUMN}' read as '{EPISODE_COLUMN}', its name now",
            f"rename the column to '{EPISODE_COLUMN}'",
        )
    )
    return df.rename(columns={FORMER_EPISODE_COLUMN: EPISODE_COLUMN})


def write_sessions(df: pd.DataFrame, path: str | Path) -> None:
    """Write a tidy data frame to ``.csv`` or ``.parquet`` (by extension), without the index."""
    write_table(df, path)


def load_sessions(path: str | Path, scale: Scale = DEFAULT_SCALE) -> pd.DataFrame:
    """Read and validate a tidy data file; return it with the format's dtypes.

    Raises InputUnreadableError if the file cannot be read and SessionDataError (a DataError)
    listing every problem if it has errors. Warnings do not stop loading.
    """
    df = read_sessions(path)
    problems = validate_sessions(df, str(path), scale)
    if any(p.severity is Severity.ERROR for p in problems):
        raise SessionDataError(str(path), problems)
    return tidy_dtypes(df)


# --- validation helpers -----------------------------------------------------------------------


def _as_float(column: pd.Series) -> pd.Series:
    """Numbers as float; text that is not a number becomes NaN (booleans become 0/1)."""
    if column.dtype == bool:
        return column.astype("float64")
    return pd.to_numeric(column, errors="coerce").astype("float64")


def _values(df: pd.DataFrame, name: str) -> pd.Series:
    """A numeric column as float; inputs and actions may be booleans written as words."""
    if column_role(name) in _BOOLEAN_ROLES:
        return cell_numbers(df[name])
    return _as_float(df[name])


def _line(position: int) -> int:
    """CSV line of the row at `position`: the header is line 1."""
    return position + 2


def _positions(mask: pd.Series | np.ndarray) -> Iterator[int]:
    yield from (int(i) for i in np.flatnonzero(np.asarray(mask, dtype=bool)))


def _error(source: str, line: int, check: str, message: str, fix: str) -> Problem:
    return Problem(Severity.ERROR, check, Location(source, line), message, fix)


def _warning(source: str, line: int, check: str, message: str, fix: str) -> Problem:
    return Problem(Severity.WARNING, check, Location(source, line), message, fix)


def _show_lines(positions: Sequence[int]) -> str:
    shown = ", ".join(str(_line(p)) for p in positions[:_MAX_LINES_SHOWN])
    return shown + (", ..." if len(positions) > _MAX_LINES_SHOWN else "")


# --- validation checks ------------------------------------------------------------------------


def _check_columns(df: pd.DataFrame, source: str) -> list[Problem]:
    problems = [
        _error(
            source,
            1,
            "data.missing-column",
            f"required column '{name}' is missing",
            f"add a column '{name}' (see the session data format)",
        )
        for name in REQUIRED_COLUMNS
        if name not in df.columns
    ]
    problems += [
        _warning(
            source,
            1,
            "data.unknown-column",
            f"column '{name}' is not part of the format",
            "rename it to a required column, 'input.<name>', '<kind>.<name>' or "
            "'<kind>.<name>:raw' (lower-case ids), or remove it",
        )
        for name in map(str, df.columns)
        if column_role(name) == "unknown"
    ]
    problems += [
        _warning(
            source,
            1,
            "data.raw-without-value",
            f"column '{name}' has no mapped column",
            f"add '{name.removesuffix(RAW_SUFFIX)}' with the answers mapped to [-1, 1]",
        )
        for name in columns_with_role(df, "raw")
        if name.removesuffix(RAW_SUFFIX) not in df.columns
    ]
    return problems


def _check_not_a_number(df: pd.DataFrame, source: str) -> list[Problem]:
    """Text in numeric columns (a CSV cell like 'abc' or '5,0'), and infinite numbers."""
    problems = []
    for name in map(str, df.columns):
        if name in TEXT_COLUMNS or column_role(name) == "unknown":
            continue
        values = _values(df, name)
        bad = df[name].notna() & values.isna()
        cell = (
            NUMBER_CELL if column_role(name) in _BOOLEAN_ROLES else "a number (decimal point '.')"
        )
        problems += [
            _error(
                source,
                _line(i),
                "data.not-a-number",
                f"column '{name}': {describe(df[name].iloc[i])} is not a number",
                f"write {cell}, or leave the cell empty if unknown",
            )
            for i in _positions(bad)
        ]
        problems += [
            _error(
                source,
                _line(i),
                "data.not-finite",
                f"column '{name}': {describe(df[name].iloc[i])} is not a finite number",
                "write a finite number, or leave the cell empty if unknown",
            )
            for i in _positions(np.isinf(values))
        ]
    return problems


def _check_times(df: pd.DataFrame, source: str) -> list[Problem]:
    """Time counts from the session start, so it is never negative."""
    if "time" not in df.columns:
        return []
    return [
        _error(
            source,
            _line(i),
            "data.negative-time",
            f"column 'time': {describe(df['time'].iloc[i])} is before the session start",
            "write the time in seconds since the session start (0 or more)",
        )
        for i in _positions(_as_float(df["time"]) < 0)
    ]


def _check_missing(df: pd.DataFrame, source: str) -> list[Problem]:
    """NaN where the format requires a value: required columns, inputs at data points."""
    problems = []
    is_point = df["kind"].isin(DATA_POINT_KINDS) if "kind" in df.columns else None
    for name in map(str, df.columns):
        role = column_role(name)
        if role == "required":
            column = df[name]
            missing = column.isna() | (column.astype(str).str.strip() == "")
            where = "row"
        elif role == "input" and is_point is not None:
            missing = df[name].isna() & is_point
            where = "data point"
        else:
            continue
        problems += [
            _error(
                source,
                _line(i),
                "data.missing-value",
                f"column '{name}' is empty at this {where}",
                f"fill in '{name}'"
                + (" (help rows may leave inputs empty)" if role == "input" else ""),
            )
            for i in _positions(missing)
        ]
    return problems


def _check_integers(df: pd.DataFrame, source: str) -> list[Problem]:
    problems = []
    for name in INTEGER_COLUMNS:
        if name not in df.columns:
            continue
        values = _as_float(df[name])
        bad = np.isfinite(values) & ((values % 1 != 0) | (values < 0))
        problems += [
            _error(
                source,
                _line(i),
                "data.not-an-integer",
                f"column '{name}': {describe(df[name].iloc[i])} is not a whole number >= 0",
                f"write '{name}' as a counter 0, 1, 2, ...",
            )
            for i in _positions(bad)
        ]
    return problems


def _check_kinds(df: pd.DataFrame, source: str) -> list[Problem]:
    if "kind" not in df.columns:
        return []
    bad = df["kind"].notna() & ~df["kind"].isin(KINDS)
    return [
        _error(
            source,
            _line(i),
            "data.kind",
            f"column 'kind': unknown kind {describe(df['kind'].iloc[i])}",
            "use one of " + ", ".join(KINDS),
        )
        for i in _positions(bad)
    ]


def _check_answers(df: pd.DataFrame, source: str, scale: Scale) -> list[Problem]:
    """Mapped answers in [-1, 1], raw answers on the scale, and the two agreeing."""
    problems = []
    for name in variable_columns(df):
        mapped = _as_float(df[name])
        off = (mapped < -1 - _TOLERANCE) | (mapped > 1 + _TOLERANCE)
        problems += [
            _error(
                source,
                _line(i),
                "data.answer-range",
                f"column '{name}': {mapped.iloc[i]:g} is outside [-1, 1]",
                f"map the answer v as (v - {scale.lo:g}) / ({scale.hi:g} - {scale.lo:g}) * 2 - 1",
            )
            for i in _positions(off)
        ]
    for name in columns_with_role(df, "raw"):
        problems += _check_raw(df, source, name, scale)
    return problems


def _check_raw(df: pd.DataFrame, source: str, name: str, scale: Scale) -> list[Problem]:
    raw = _as_float(df[name])
    off = (raw < scale.lo) | (raw > scale.hi)
    problems = [
        _error(
            source,
            _line(i),
            "data.raw-range",
            f"column '{name}': {raw.iloc[i]:g} is outside the answer scale "
            f"{scale.lo:g}..{scale.hi:g}",
            "correct the answer, or declare the scale the questionnaire used",
        )
        for i in _positions(off)
    ]
    mapped_name = name.removesuffix(RAW_SUFFIX)
    if mapped_name in df.columns:
        mapped = _as_float(df[mapped_name])
        expected = (raw - scale.lo) / (scale.hi - scale.lo) * 2.0 - 1.0
        differs = (mapped - expected).abs() > 1e-6
        disagree = (~off & differs) | (mapped.isna() != raw.isna())
        problems += [
            _error(
                source,
                _line(i),
                "data.answer-mismatch",
                f"column '{mapped_name}': {mapped.iloc[i]:g} is not the mapped value of "
                f"'{name}' = {raw.iloc[i]:g}",
                "recompute the mapped column from the raw answers",
            )
            for i in _positions(disagree)
        ]
    return problems


def _check_actions(df: pd.DataFrame, source: str) -> list[Problem]:
    problems = []
    for name in action_columns(df):
        values = _values(df, name)
        bad = values.notna() & ~values.isin([0.0, 1.0])
        problems += [
            _error(
                source,
                _line(i),
                "data.action-value",
                f"column '{name}': {values.iloc[i]:g} is not 0 or 1",
                "write 1 if the action was observed, 0 if not, empty if unknown",
            )
            for i in _positions(bad)
        ]
    return problems


def _session_codes(df: pd.DataFrame) -> np.ndarray:
    """Each row's (participant, session) group, numbered in order of first appearance."""
    keys = [df["participant"].astype(str), df["session"].astype(str)]
    return df.groupby(keys, sort=False, dropna=False).ngroup().to_numpy()


def _check_sessions(df: pd.DataFrame, source: str) -> list[Problem]:
    """Within each session: time and index order, and at least 2 data points."""
    if not {"participant", "session"} <= set(df.columns):
        return []
    codes = _session_codes(df)
    problems = []
    orders = (("time", "data.time-order", False), ("index", "data.index-order", True))
    for name, check, strict in orders:
        if name in df.columns:
            problems += _order_problems(df, source, name, check, strict, codes)
    if "kind" in df.columns:
        problems += _size_problems(df, source, codes)
    return problems


def _order_problems(
    df: pd.DataFrame, source: str, name: str, check: str, strict: bool, codes: np.ndarray
) -> list[Problem]:
    # Compare with the largest earlier value, so one out-of-place row gives one problem.
    values = _as_float(df[name]).reset_index(drop=True)
    # Non-finite values are reported by _check_missing or _check_not_a_number.
    values = values.where(np.isfinite(values))
    by_session = values.groupby(codes)
    running = by_session.cummax().groupby(codes).ffill()
    earlier = running.groupby(codes).shift(1).fillna(-math.inf).to_numpy()
    current = values.to_numpy()
    wrong = (current < earlier) | (strict & (current == earlier))
    relation = "not after" if strict else "before"
    fix = "sort each session's rows in time order" + (
        " and number them 0, 1, 2, ..." if strict else ""
    )
    return [
        _error(
            source,
            _line(position),
            check,
            f"column '{name}': {current[position]:g} is {relation} {earlier[position]:g} on an "
            "earlier row of the same session",
            fix,
        )
        for position in _positions(wrong)
    ]


def _size_problems(df: pd.DataFrame, source: str, codes: np.ndarray) -> list[Problem]:
    is_point = df["kind"].isin(DATA_POINT_KINDS).to_numpy()
    points = np.bincount(codes, weights=is_point, minlength=codes.max(initial=-1) + 1)
    _, first = np.unique(codes, return_index=True)
    participants, sessions = df["participant"].astype(str), df["session"].astype(str)
    return [
        _warning(
            source,
            _line(int(position)),
            "data.too-few-points",
            f"session {sessions.iat[position]} of participant {participants.iat[position]} has "
            f"{int(points[group])} data point(s); at least 2 are needed for a one-step-ahead "
            "target",
            "add the session's other data points, or drop the session",
        )
        for group, position in enumerate(first)
        if points[group] < 2
    ]


Check = Callable[[pd.DataFrame, str], list[Problem]]
_CHECKS: tuple[Check, ...] = (
    _check_not_a_number,
    _check_missing,
    _check_integers,
    _check_times,
    _check_kinds,
    _check_actions,
    _check_sessions,
)


def validate_sessions(df: pd.DataFrame, source: str, scale: Scale = DEFAULT_SCALE) -> list[Problem]:
    """Every problem of a tidy data frame, located by `source` and CSV line (header = 1).

    Checks: required and unknown columns, text in numeric columns, empty required cells and
    inputs at data points, counters, kinds, answers on the scale, actions 0/1, time and index
    order within sessions, and sessions with fewer than 2 data points (a warning).
    """
    problems = _check_columns(df, source)
    if df.empty:
        return [
            *problems,
            _error(source, 1, "data.empty", "the table has no rows", "add the session rows"),
        ]
    for check in _CHECKS:
        problems += check(df, source)
    problems += _check_answers(df, source, scale)
    return sorted(problems, key=lambda p: p.location.line)


def check_against_model(
    df: pd.DataFrame, source: str, required_inputs: Sequence[str], measured: Sequence[str]
) -> list[Problem]:
    """Problems fitting `df` to a model: each input and measured variable needs a column.

    `required_inputs` are input ids with or without the ``input.`` prefix; `measured` are
    variable ids such as ``emotion.bored``. A measured variable empty at some data points is a
    warning (those points cannot be scored on it); empty at all of them is an error.
    """
    problems: list[Problem] = []
    for name in required_inputs:
        column = name if name.startswith(INPUT_PREFIX) else INPUT_PREFIX + name
        if column not in df.columns:
            problems.append(
                _error(
                    source,
                    1,
                    "data.model-input-missing",
                    f"the model reads input '{column}' but the data has no such column",
                    f"add a column '{column}' or remove the input from the model",
                )
            )
    if "kind" in df.columns:
        is_point = df["kind"].isin(DATA_POINT_KINDS)
    else:  # validate_sessions reports the missing column; treat every row as a data point
        is_point = pd.Series(True, index=df.index)
    for name in measured:
        problems += _check_measured(df, is_point, source, name)
    return problems


def _check_measured(df: pd.DataFrame, is_point: pd.Series, source: str, name: str) -> list[Problem]:
    if name not in df.columns:
        return [
            _error(
                source,
                1,
                "data.model-variable-missing",
                f"the model measures '{name}' but the data has no such column",
                f"add a column '{name}' (answers mapped to [-1, 1]) or mark it hidden",
            )
        ]
    empty = list(_positions(is_point & df[name].isna()))
    if not empty:
        return []
    if len(empty) == int(is_point.sum()):
        return [
            _error(
                source,
                1,
                "data.model-variable-unmeasured",
                f"column '{name}' is empty at every data point",
                "fill in the answers or mark the variable hidden in the model",
            )
        ]
    return [
        _warning(
            source,
            _line(empty[0]),
            "data.model-variable-unmeasured",
            f"column '{name}' is empty at {len(empty)} data point(s) (lines {_show_lines(empty)})",
            "those points do not count for this variable; fill them in if the answers exist",
        )
    ]


# --- normalization --------------------------------------------------------------------------


def input_maxima(df: pd.DataFrame, inputs: Sequence[str]) -> dict[str, float]:
    """Divisors for normalizing inputs: each input's maximum over every row; 0 (or none) -> 1.

    Pass the rows of one participant. Rows without inputs (help rows) are ignored.
    """
    if "participant" in df.columns and df["participant"].nunique() > 1:
        raise DataError("input maxima are per participant; select one participant's rows")
    divisors = {}
    for name in inputs:
        if name not in df.columns:
            raise DataError(f"cannot normalize '{name}': no such column")
        maximum = _values(df, name).max()
        divisors[name] = 1.0 if pd.isna(maximum) or maximum == 0 else float(maximum)
    return divisors
