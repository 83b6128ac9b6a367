"""One participant's data in the compiled model's layout, built once for identification.

A :class:`Dataset` holds every data point (tidy rows of kind mid, end or timer) of every
session, in time order: the raw and perceived (normalized) inputs, the measured values in
slot layout (NaN where not measured or not answered), the state each point resets the model
to (measured answers, hidden states from their declared ``teacher_forcing`` rule), the
observed actions, and where each point came from (file, line, session, index), so that every
later error can name its row.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mmm_toolkit.compile.model import BoolArray, CompiledModel, FloatArray, IntArray
from mmm_toolkit.data.inputs import warn_input_values
from mmm_toolkit.data.sessions import DATA_POINT_KINDS, load_sessions
from mmm_toolkit.errors import DataError
from mmm_toolkit.simulate import input_ids, input_matrix, participant_maxima, perceive
from mmm_toolkit.spec.model import ActionObservation, ModelSpec, TeacherForcing

#: A CSV line number: the header is line 1, the first row line 2.
_FIRST_ROW_LINE = 2


@dataclass(frozen=True)
class PointOrigin:
    """Where the data points came from: one entry per point."""

    source: tuple[str, ...]  # file of each point
    line: IntArray  # its line in that file (CSV numbering; Parquet: row + 2)
    session: IntArray  # the tidy `session`
    index: IntArray  # the tidy `index`

    def where(self, point: int) -> str:
        return (
            f"{self.source[point]}:{int(self.line[point])} "
            f"(session {int(self.session[point])}, index {int(self.index[point])})"
        )


@dataclass(frozen=True)
class Dataset:
    """The data points of one participant for one compiled model (see the module docstring)."""

    model: CompiledModel
    participant: str
    raw_inputs: FloatArray  # (K, n_inputs)
    perceived: FloatArray  # (K, n_inputs), after perceptual access and normalization
    measured: FloatArray  # (K, n_slots), NaN where not measured
    reset: FloatArray  # (K, n_slots), NaN = keep the model's initial value
    actions: FloatArray  # (K, n_actions), 1/0 observed, NaN not observed
    session_start: IntArray  # offsets of each session's first point, and K at the end
    normalization: dict[str, float]
    origin: PointOrigin

    @property
    def n_points(self) -> int:
        return int(self.raw_inputs.shape[0])

    @property
    def sessions(self) -> IntArray:
        """The tidy session number of each session, in order."""
        return self.origin.session[self.session_start[:-1]]

    def position(self) -> IntArray:
        """Each point's position within its session (0 for the first)."""
        starts = np.repeat(self.session_start[:-1], np.diff(self.session_start))
        return np.arange(self.n_points) - starts

    def targets(self) -> BoolArray:
        """Points that may be prediction targets: not the first of a session, something measured."""
        measured = np.isfinite(self.measured[:, self.model.measured_slots]).any(axis=1)
        return (self.position() > 0) & measured


# --- building ----------------------------------------------------------------------------------


def read_tidy(paths: Sequence[str | Path]) -> pd.DataFrame:
    """Tidy files read, validated and stacked, each row knowing its file and line."""
    if not paths:
        raise DataError("no data file given")
    frames = []
    for path in paths:
        frame = load_sessions(path)
        frame["_source"] = str(path)
        frame["_line"] = np.arange(len(frame)) + _FIRST_ROW_LINE
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def load_dataset(
    model: CompiledModel,
    spec: ModelSpec,
    paths: Sequence[str | Path],
    normalization: Mapping[str, float] | None = None,
) -> Dataset:
    """Read and validate tidy files of one participant (see :func:`build_dataset`)."""
    return build_dataset(model, spec, read_tidy(paths), normalization)


def build_dataset(
    model: CompiledModel,
    spec: ModelSpec,
    table: pd.DataFrame,
    normalization: Mapping[str, float] | None = None,
) -> Dataset:
    """A Dataset from a validated tidy table (optional `_source`/`_line` columns locate rows).

    normalization: divisors per normalized input; by default the participant's maxima over
    every row with inputs (0 -> 1), the study's rule.
    """
    table = _located(table)
    participant = _one_participant(table)
    points = _ordered_points(table)
    raw = input_matrix(model, points)
    _check_inputs(model, raw, points)
    for source, rows in points.groupby("_source", sort=False):
        warn_input_values(rows, spec, str(source), rows["_line"].tolist())
    if normalization is None:
        complete = table[_has_inputs(model, table)]
        normalization = participant_maxima(model, input_matrix(model, complete))
    norm = input_ids(model, normalization)
    measured = _measured(model, points)
    sessions = points["session"].to_numpy(np.int64)
    boundaries = np.flatnonzero(np.diff(sessions)) + 1
    return Dataset(
        model=model,
        participant=participant,
        raw_inputs=raw,
        perceived=perceive(model, raw, norm),
        measured=measured,
        reset=_resets(model, spec, measured, raw),
        actions=_actions(model, spec, table, points),
        session_start=np.concatenate([[0], boundaries, [len(points)]]).astype(np.int64),
        normalization=norm,
        origin=PointOrigin(
            source=tuple(points["_source"].astype(str)),
            line=points["_line"].to_numpy(np.int64),
            session=sessions,
            index=points["index"].to_numpy(np.int64),
        ),
    )


def _located(table: pd.DataFrame) -> pd.DataFrame:
    table = table.copy()
    if "_source" not in table.columns:
        table["_source"] = "<data>"
    if "_line" not in table.columns:
        table["_line"] = np.arange(len(table)) + _FIRST_ROW_LINE
    return table


def _one_participant(table: pd.DataFrame) -> str:
    participants = sorted(set(table["participant"].astype(str)))
    if len(participants) != 1:
        files = ", ".join(sorted(set(table["_source"].astype(str))))
        raise DataError(
            f"{files}: a fit is for one participant, the data hold {len(participants)} "
            f"({', '.join(participants[:5])}); give the files of one participant"
        )
    return participants[0]


def _ordered_points(table: pd.DataFrame) -> pd.DataFrame:
    points = table[table["kind"].isin(DATA_POINT_KINDS)]
    duplicated = points.duplicated(["session", "index"], keep=False)
    if duplicated.any():
        first = points[duplicated].iloc[0]
        raise DataError(
            f"{first['_source']}:{first['_line']}: session {first['session']} index "
            f"{first['index']} appears more than once across the data files; give each "
            "session once"
        )
    points = points.sort_values(["session", "index"], kind="stable").reset_index(drop=True)
    if points.empty:
        files = ", ".join(sorted(set(table["_source"].astype(str))))
        raise DataError(f"{files}: no data points (rows of kind mid, end or timer)")
    return points


def _has_inputs(model: CompiledModel, table: pd.DataFrame) -> pd.Series:
    columns = [c for c in _input_columns(model, table) if c is not None]
    return table[columns].notna().all(axis=1) if columns else pd.Series(True, index=table.index)


def _input_columns(model: CompiledModel, table: pd.DataFrame) -> list[str | None]:
    names = []
    for input_id in model.inputs.ids:
        short = input_id.partition(".")[2]
        names.append(input_id if input_id in table else short if short in table else None)
    return names


def _check_inputs(model: CompiledModel, raw: FloatArray, points: pd.DataFrame) -> None:
    """A read input must be a finite number at every data point (keep_last ones may be gaps)."""
    required = model.inputs.read & ~model.inputs.keep_last
    bad = ~np.isfinite(raw[:, required])
    if bad.any():
        row, column = np.argwhere(bad)[0]
        input_id = np.asarray(model.inputs.ids)[required][column]
        point = points.iloc[int(row)]
        raise DataError(
            f"{point['_source']}:{point['_line']}: input '{input_id}' is missing or not a "
            "number at this data point; every data point needs the inputs the model reads"
        )


def _measured(model: CompiledModel, points: pd.DataFrame) -> FloatArray:
    values = np.full((len(points), len(model.slots)), np.nan)
    for slot in model.measured_slots:
        variable_id = model.slots[slot]
        if variable_id not in points.columns:
            files = ", ".join(sorted(set(points["_source"].astype(str))))
            raise DataError(
                f"{files}: the model measures '{variable_id}' but the data has no such column; "
                "add the answers or mark the variable hidden (measured: false)"
            )
        values[:, slot] = pd.to_numeric(points[variable_id], errors="coerce").to_numpy(float)
        _check_informative(values[:, slot], variable_id, points)
    return values


def _check_informative(column: FloatArray, variable_id: str, points: pd.DataFrame) -> None:
    """A measured variable must be answered, and not with one value throughout."""
    answered = column[np.isfinite(column)]
    files = ", ".join(sorted(set(points["_source"].astype(str))))
    if answered.size == 0:
        raise DataError(
            f"{files}: column '{variable_id}' has no answer at any data point; fill it in or "
            "mark the variable hidden (measured: false)"
        )
    if np.ptp(answered) == 0.0:
        raise DataError(
            f"{files}: column '{variable_id}' has the same answer ({answered[0]:g}) at every "
            "data point, so it says nothing about the model; check the import, or mark the "
            "variable hidden (measured: false)"
        )


def _actions(
    model: CompiledModel, spec: ModelSpec, table: pd.DataFrame, points: pd.DataFrame
) -> FloatArray:
    """Observed actions per point: the action's column, else its declared observation rule."""
    ids = model.decision.action_ids
    observed = np.full((len(points), len(ids)), np.nan)
    ordered = table.sort_values(["session", "index"], kind="stable").reset_index(drop=True)
    for a, action_id in enumerate(ids):
        column = (
            pd.to_numeric(points[action_id], errors="coerce").to_numpy(float)
            if action_id in points.columns
            else np.full(len(points), np.nan)
        )
        rule = spec.variables[action_id].observed
        if rule is not None and np.isnan(column).all():
            column = _observed_by_rule(rule, ordered, points)
        observed[:, a] = column
    return observed


def _observed_by_rule(
    rule: ActionObservation, ordered: pd.DataFrame, points: pd.DataFrame
) -> FloatArray:
    """The rule of :class:`ActionObservation` on each data point (NaN where unobservable)."""
    result = np.full(len(points), np.nan)
    position = {
        (int(s), int(i)): n
        for n, (s, i) in enumerate(zip(points["session"], points["index"], strict=True))
    }
    for _, rows in ordered.groupby("session", sort=False):
        kinds = rows["kind"].tolist()
        is_point = [kind in DATA_POINT_KINDS for kind in kinds]
        for k, (session, index, kind) in enumerate(
            zip(rows["session"], rows["index"], kinds, strict=True)
        ):
            if not is_point[k] or kind not in rule.at:
                continue
            following = next((j for j in range(k + 1, len(kinds)) if is_point[j]), None)
            between = kinds[k + 1 : following]
            n = position[(int(session), int(index))]
            if rule.record is not None:
                result[n] = float(rule.record in between)
            elif following is not None and rule.input is not None:
                value = rows.iloc[following].get(rule.input, np.nan)
                result[n] = np.nan if pd.isna(value) else float(value != 0)
    return result


def _resets(
    model: CompiledModel, spec: ModelSpec, measured: FloatArray, raw: FloatArray
) -> FloatArray:
    """The state each point resets to: its answers, and hidden states by their rule."""
    reset = measured.copy()
    columns = {input_id: c for c, input_id in enumerate(model.inputs.ids)}
    for slot in model.state_slots:
        rule = spec.variables[model.slots[slot]].teacher_forcing
        if rule is not None:
            reset[:, slot] = hidden_reset(rule, raw, columns)
    return reset


def hidden_reset(rule: TeacherForcing, raw: FloatArray, columns: Mapping[str, int]) -> FloatArray:
    """A hidden state's reset value at each point (rows of raw inputs) by its declared rule."""
    if rule.value is not None or rule.input is None:
        return np.full(raw.shape[0], rule.value if rule.value is not None else np.nan)
    values = raw[:, columns[rule.input]]
    if rule.if_true is not None and rule.if_false is not None:
        return np.where(values != 0, rule.if_true, rule.if_false)
    return rule.scale * values + rule.offset
