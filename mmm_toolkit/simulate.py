"""Simulation of a compiled model over a session timeline: free runs, resets, teacher forcing.

Batch axes: B parameter sets x R runs (trajectories, or one-step windows of a data set) x S
steps; one kernel call evaluates them all.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from mmm_toolkit.compile import kernels
from mmm_toolkit.compile.model import BoolArray, CompiledModel, FloatArray
from mmm_toolkit.errors import DataError, ParameterError
from mmm_toolkit.files import cell_numbers

InputRows = Sequence[Mapping[str, float | bool | int]]


# --- inputs, perceptual access and normalization -------------------------------------------


def input_matrix(model: CompiledModel, rows: InputRows | pd.DataFrame) -> FloatArray:
    """Inputs (S, n_inputs) in the model's column order, from dict rows or a DataFrame.

    Columns may be named `input.<name>` or `<name>`; booleans (and their words, see
    `files.BOOLEAN_WORDS`) become 1/0, a missing value NaN.
    An input the model does not read (`recorded_only`) may be absent; it is then 0.
    """
    frame = rows if isinstance(rows, pd.DataFrame) else pd.DataFrame(list(rows))
    columns: list[FloatArray] = []
    missing = []
    for input_id, read in zip(model.inputs.ids, model.inputs.read, strict=True):
        short = input_id.partition(".")[2]
        name = input_id if input_id in frame.columns else short
        if name not in frame.columns:
            if read:
                missing.append(input_id)
            columns.append(np.zeros(len(frame)))
            continue
        columns.append(cell_numbers(frame[name]).to_numpy(dtype=np.float64, na_value=np.nan))
    if missing:
        raise DataError(
            f"the inputs lack the column(s) {', '.join(missing)} of model '{model.name}'"
        )
    if not columns:
        return np.zeros((len(frame), 0))
    return np.column_stack(columns)


def participant_maxima(model: CompiledModel, inputs: FloatArray) -> dict[str, float]:
    """The study's normalization: each normalized input's maximum over the data, 0 -> 1."""
    if not model.inputs.normalize.any():  # also a model without inputs: nothing to reshape
        return {}
    flat = np.asarray(inputs, dtype=np.float64).reshape(-1, len(model.inputs.ids))
    result = {}
    for column, input_id in enumerate(model.inputs.ids):
        if model.inputs.normalize[column]:
            peak = float(np.nanmax(flat[:, column])) if flat.size else 0.0
            result[input_id] = peak if peak != 0.0 and np.isfinite(peak) else 1.0
    return result


def input_ids(model: CompiledModel, values: Mapping[str, float] | None) -> dict[str, float]:
    """Keys `<name>` completed to `input.<name>`, so data files may use either form."""
    known = set(model.inputs.ids)
    return {
        key if key in known or f"input.{key}" not in known else f"input.{key}": float(value)
        for key, value in (values or {}).items()
    }


def resolve_normalization(
    model: CompiledModel, inputs: FloatArray, normalization: Mapping[str, float] | None
) -> dict[str, float]:
    """The given divisors by input id, or by default the participant maxima of `inputs`.

    Pass the participant's normalization explicitly when `inputs` is only part of their
    data (a controller's look-ahead, one session of several): maxima of a part differ.
    """
    if normalization is None:
        return participant_maxima(model, inputs)
    return input_ids(model, normalization)


def divisor_vector(model: CompiledModel, normalization: Mapping[str, float] | None) -> FloatArray:
    """The divisor of every input: declared fixed ones, the given ones of `participant_max`."""
    divisors = model.inputs.fixed_divisor.copy()
    normalization = input_ids(model, normalization)
    unknown = sorted(set(normalization) - set(model.inputs.ids))
    if unknown:
        raise DataError(f"normalization names unknown input(s): {', '.join(unknown)}")
    for column, input_id in enumerate(model.inputs.ids):
        if model.inputs.normalize[column] and input_id in normalization:
            value = float(normalization[input_id])
            if not np.isfinite(value) or value <= 0:
                raise DataError(f"the normalization divisor of '{input_id}' must be positive")
            divisors[column] = value
    return divisors


def perceive(
    model: CompiledModel, inputs: FloatArray, normalization: Mapping[str, float] | None = None
) -> FloatArray:
    """Perceived data from real-life data: perceptual access, then normalization.

    keep_last inputs hold the last captured value where a value is missing (NaN) or the
    capture flag is false (paper eq. 1); before the first capture they are 0.
    """
    raw = np.asarray(inputs, dtype=np.float64)
    perceived = raw.copy()
    for column in np.flatnonzero(model.inputs.keep_last):
        perceived[..., column] = _hold_last(raw[..., column], _captured(model, raw, column))
    if np.isnan(perceived).any():
        row, column = np.argwhere(np.isnan(perceived.reshape(-1, perceived.shape[-1])))[0]
        name = model.inputs.ids[column]
        raise DataError(
            f"input '{name}' is missing or not a number at row {row + 1} of the "
            "inputs; only keep_last inputs may have gaps (fix: fill it in, as a number; a "
            "boolean as 0/1, true/false or yes/no)"
        )
    return perceived / divisor_vector(model, normalization)


def perceive_after(
    model: CompiledModel,
    held: FloatArray,
    inputs: FloatArray,
    normalization: Mapping[str, float] | None,
) -> FloatArray:
    """Perceived data of raw inputs (..., S, n_inputs) that follow the held values (..., n_inputs)
    of the keep_last inputs (see :class:`ModelState`)."""
    if not model.inputs.keep_last.any():
        return perceive(model, inputs, normalization)
    # A first row that captures the held values makes perceive hold them from step 1;
    # other columns 0 (a value perceive accepts), and the row is dropped again.
    head = np.broadcast_to(held[..., None, :], (*inputs.shape[:-2], 1, inputs.shape[-1])).copy()
    flags = model.inputs.captured_by[model.inputs.keep_last]
    head[..., flags[flags >= 0]] = 1.0
    both = np.concatenate([head, inputs], axis=-2)
    return perceive(model, both, normalization)[..., 1:, :]


def held_after(model: CompiledModel, held: FloatArray, inputs: FloatArray) -> FloatArray:
    """The held values (..., n_inputs) after raw inputs (..., S, n_inputs) that follow `held`."""
    raw = np.asarray(inputs, dtype=np.float64)
    result = np.array(np.broadcast_to(held, (*raw.shape[:-2], raw.shape[-1])))
    if not model.inputs.keep_last.any():
        return result
    for column in np.flatnonzero(model.inputs.keep_last):
        values = np.concatenate([result[..., column, None], raw[..., column]], axis=-1)
        captured = _captured(model, raw, column)
        before = np.ones((*captured.shape[:-1], 1), dtype=bool)  # the held value itself
        result[..., column] = _hold_last(values, np.concatenate([before, captured], -1))[..., -1]
    return result


def _captured(model: CompiledModel, raw: FloatArray, column: int | np.integer) -> BoolArray:
    """Where a keep_last input is captured: a value, and its capture flag true if it has one."""
    captured = ~np.isnan(raw[..., column])
    flag = model.inputs.captured_by[column]
    if flag >= 0:
        captured &= np.nan_to_num(raw[..., flag]) != 0
    return captured


def _hold_last(values: FloatArray, captured: BoolArray) -> FloatArray:
    """Along the last axis: each value replaced by the last captured one (0 before any)."""
    steps = np.arange(values.shape[-1])
    last = np.maximum.accumulate(np.where(captured, steps, -1), axis=-1)
    held = np.take_along_axis(np.where(captured, values, 0.0), np.maximum(last, 0), axis=-1)
    return np.where(last >= 0, held, 0.0)


# --- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class SimulationResult:
    """Every variable after every step, with intentions and actions, for B sets x R runs."""

    model: CompiledModel
    values: FloatArray  # (B, R, S, n_slots)
    intention_values: FloatArray  # (B, R, S, n_intentions)
    intentions: BoolArray
    actions: BoolArray
    normalization: dict[str, float] = field(default_factory=dict)

    def frame(self, parameter_set: int = 0, run: int = 0) -> pd.DataFrame:
        """One run as a table: one row per step, one column per variable id."""
        decision = self.model.decision
        data: dict[str, object] = {"step": np.arange(1, self.values.shape[2] + 1)}
        for slot, variable_id in enumerate(self.model.slots):
            data[variable_id] = self.values[parameter_set, run, :, slot]
        for i, intention_id in enumerate(decision.intention_ids):
            data[intention_id] = self.intentions[parameter_set, run, :, i]
        for a, action_id in enumerate(decision.action_ids):
            data[action_id] = self.actions[parameter_set, run, :, a]
        return pd.DataFrame(data)


def decide(
    model: CompiledModel, theta: FloatArray, values: FloatArray
) -> tuple[FloatArray, BoolArray, BoolArray]:
    """Rational intention selection and action selection on simulated values (B, R, S, n)."""
    table = model.decision
    intention_values = _term_sums(model, theta, values)
    has_offset = table.offset_param >= 0
    offsets = np.where(has_offset, theta[:, np.maximum(table.offset_param, 0)], 0.0)
    intention_values = intention_values + offsets[:, None, None, :]
    thresholds = theta[:, table.threshold_param][:, None, None, :]
    margin = table.sign * (intention_values - thresholds)
    intentions = margin > 0
    actions = _select(table.selection, margin[..., table.action_intention])
    return intention_values, intentions, actions


def _term_sums(model: CompiledModel, theta: FloatArray, values: FloatArray) -> FloatArray:
    """Per intention, the sum of its weighted terms (B, R, S, n_intentions).

    Linear in the number of terms: each term's product is added to its intention through a
    sparse (intentions x terms) incidence matrix, built once per model.
    """
    table = model.decision
    n_terms, n_intentions = len(table.term_slot), len(table.intention_ids)
    products = values[..., table.term_slot] * theta[:, None, None, table.term_param]
    # Explicit row counts: -1 cannot be inferred when a model has no terms.
    rows = int(np.prod(values.shape[:3]))
    sums = table.incidence @ products.reshape(rows, n_terms).T
    return np.asarray(sums.T).reshape(*values.shape[:3], n_intentions)


def _select(selection: str, margin: FloatArray) -> BoolArray:
    active = margin > 0
    if selection == "one_to_one" or margin.shape[-1] == 0:
        return active
    best = np.argmax(margin, axis=-1)
    chosen = np.zeros_like(active)
    np.put_along_axis(chosen, best[..., None], True, axis=-1)
    return chosen & active if selection == "at_most_one" else chosen


# --- simulation ----------------------------------------------------------------------------


def _theta_batch(model: CompiledModel, theta: FloatArray) -> FloatArray:
    batch = np.atleast_2d(np.asarray(theta, dtype=np.float64))
    if batch.ndim != 2 or batch.shape[1] != len(model.parameters):
        raise ParameterError(
            f"theta must have {len(model.parameters)} entries per set (all parameters, "
            f"in the order of model.parameter_ids), got shape {np.shape(theta)}"
        )
    return batch


def state_vector(model: CompiledModel, state: Mapping[str, float] | None) -> FloatArray:
    """The initial value of every slot, with the given states (by id) replacing the model's."""
    x = model.initial_x.copy()
    for variable_id, value in (state or {}).items():
        slot = model.slot(variable_id)
        if slot not in model.state_slots:
            raise ParameterError(f"'{variable_id}' is not a state; only states have a value to set")
        x[slot] = float(value)
    return x


def reset_array(
    model: CompiledModel, resets: Mapping[int, Mapping[str, float]], n_steps: int
) -> tuple[FloatArray, BoolArray]:
    """Reset values (S, n_slots) with NaN where nothing is imposed, and the step mask."""
    values = np.full((n_steps, len(model.slots)), np.nan)
    mask = np.zeros(n_steps, dtype=bool)
    for step, state in resets.items():
        if not 0 <= step < n_steps:
            raise DataError(f"a reset is given for step {step + 1}, outside 1..{n_steps}")
        mask[step] = True
        for variable_id, value in state.items():
            values[step, model.slot(variable_id)] = value
    return values, mask


@dataclass(frozen=True)
class ModelState:
    """Where a simulation stands between two steps, so that it can be continued.

    x: every slot's value after the last step (or the initial values); held: per input, the
    last captured real-life value of a keep_last input (0 before any capture, as perceive
    holds it; other inputs 0); normalization: the divisors the run perceives with;
    bias_current: the biases in x are those the last step computed (not after a start or a
    reset, which the next step recomputes them from). Continuing from the state after steps
    1..k gives exactly the steps k+1.. of one run.
    """

    x: FloatArray
    held: FloatArray
    normalization: Mapping[str, float]
    bias_current: bool = False

    @classmethod
    def start(
        cls,
        model: CompiledModel,
        normalization: Mapping[str, float],
        initial: FloatArray | None = None,
    ) -> ModelState:
        """Before the first step: `initial` slot values (default the model's)."""
        x = model.initial_x if initial is None else np.asarray(initial, dtype=np.float64)
        return cls(x.copy(), np.zeros(len(model.inputs.ids)), input_ids(model, normalization))

    def perceive(self, model: CompiledModel, inputs: FloatArray) -> FloatArray:
        """Perceived data of raw inputs (..., S, n_inputs) that follow this state."""
        return perceive_after(model, self.held, inputs, self.normalization)

    def after(self, model: CompiledModel, inputs: FloatArray, x: FloatArray) -> ModelState:
        """The state after the steps with raw `inputs` (S, n_inputs) that ended at slots `x`."""
        held = held_after(model, self.held, inputs)
        return ModelState(np.array(x, dtype=np.float64), held, self.normalization, True)

    def with_values(self, model: CompiledModel, values: Mapping[str, float]) -> ModelState:
        """The state with some states set (a reset from answers); NaN values keep the state's."""
        x = self.x.copy()
        for variable_id, value in values.items():
            if not np.isnan(value):
                x[model.slot(variable_id)] = float(value)
        return replace(self, x=x, bias_current=False)


def simulate(
    model: CompiledModel,
    theta: FloatArray,
    inputs: FloatArray,
    *,
    initial: FloatArray | None = None,
    reset_values: FloatArray | None = None,
    reset_mask: BoolArray | None = None,
    normalization: Mapping[str, float] | None = None,
    from_state: ModelState | None = None,
) -> SimulationResult:
    """Free run(s) with optional resets.

    theta: (P,) or (B, P) over all parameters. inputs: raw real-life data (S, n_inputs) or
    (R, S, n_inputs). initial: slot values (n_slots,) or (R, n_slots). reset_values/mask:
    (S, n_slots)/(S,) or per run; NaN in reset_values keeps the model's value.
    normalization: divisor per normalized input; None = the maxima of `inputs` (the study's
    per-person rule), recorded in the result.
    from_state: continue from where an earlier simulation stands (its slot values, held
    inputs, normalization and whether its biases are current) instead of `initial` and
    `normalization`: the steps are then those of one run over the earlier inputs and these.
    """
    batch = _theta_batch(model, theta)
    raw = np.asarray(inputs, dtype=np.float64)
    runs = raw[None] if raw.ndim == 2 else raw
    bias_current = False
    if from_state is not None:
        if initial is not None or normalization is not None:
            raise ParameterError("give either from_state or initial and normalization, not both")
        initial, normalization = from_state.x, from_state.normalization
        bias_current = from_state.bias_current
    n_runs, n_steps = runs.shape[:2]
    start = np.broadcast_to(
        model.initial_x if initial is None else initial, (n_runs, len(model.slots))
    )
    norm = resolve_normalization(model, runs, normalization)
    if from_state is None:
        perceived = perceive(model, runs, norm)
    else:
        perceived = from_state.perceive(model, runs)
    if reset_values is None:
        values = kernels.free_run(model, batch, perceived, start, bias_current=bias_current)
    else:
        if reset_mask is None:
            reset_mask = ~np.all(np.isnan(reset_values), axis=-1)
        resets = np.broadcast_to(reset_values, (n_runs, n_steps, len(model.slots)))
        mask = np.broadcast_to(reset_mask, (n_runs, n_steps))
        values = kernels.run(
            model, batch, perceived, start, resets, mask, bias_current=bias_current
        )
    intention_values, intentions, actions = decide(model, batch, values)
    return SimulationResult(model, values, intention_values, intentions, actions, norm)


def teacher_forced(
    model: CompiledModel,
    theta: FloatArray,
    inputs: FloatArray,
    measured: FloatArray,
    *,
    horizon: int = 1,
    normalization: Mapping[str, float] | None = None,
) -> FloatArray:
    """n-step predictions from every measured point, as the authors' identification does.

    inputs (K, n_inputs) and measured (K, n_slots, NaN where not measured) are the K data
    points in time order. Window k = 1..K-horizon starts from the measured values of point
    k-1 (every state reset, biases recomputed) and steps through the inputs of points
    k..k+horizon-1. Returns (B, K-horizon, horizon, n_slots).
    """
    raw = np.asarray(inputs, dtype=np.float64)
    n_points = raw.shape[0]
    if n_points <= horizon:
        raise DataError(
            f"teacher forcing with horizon {horizon} needs more than {horizon} data points"
        )
    windows = np.arange(1, n_points - horizon + 1)
    steps = windows[:, None] + np.arange(horizon)[None, :]
    perceived = perceive(model, raw, resolve_normalization(model, raw, normalization))[steps]
    reset_values = np.full((len(windows), horizon, len(model.slots)), np.nan)
    reset_values[:, 0, :] = measured[windows - 1]
    mask = np.zeros((len(windows), horizon), dtype=bool)
    mask[:, 0] = True
    batch = _theta_batch(model, theta)
    start = np.broadcast_to(model.initial_x, (len(windows), len(model.slots)))
    return kernels.run(model, batch, perceived, start, reset_values, mask)


def gathered_residuals(
    values: FloatArray,
    window: np.ndarray,
    step: np.ndarray,
    slot: np.ndarray,
    target: FloatArray,
    sqrt_weight: FloatArray,
) -> FloatArray:
    """sqrt(weight) * (predicted - target) per entry, (B, m), from values (B, R, S, n_slots)."""
    return (values[:, window, step, slot] - target) * sqrt_weight


def prediction_errors(
    model: CompiledModel,
    predictions: FloatArray,
    measured: FloatArray,
    weights: Sequence[float] | None = None,
) -> FloatArray:
    """Weighted sum of squared errors over the measured variables, per parameter set (B,).

    The reduction of the residuals (one per window, step and answered measured variable).
    """
    horizon = predictions.shape[2]
    windows = np.arange(1, predictions.shape[1] + 1)
    target = measured[windows[:, None] + np.arange(horizon)[None, :]][..., model.measured_slots]
    weight = np.ones(horizon) if weights is None else np.asarray(weights, dtype=np.float64)
    if weight.shape != (horizon,):
        raise DataError(f"{len(weight)} horizon weights for a horizon of {horizon}")
    window, step, column = np.nonzero(np.isfinite(target))
    residuals = gathered_residuals(
        predictions,
        window,
        step,
        model.measured_slots[column],
        target[window, step, column],
        np.sqrt(weight[step]),
    )
    return sum_of_squares(residuals)


def sum_of_squares(residuals: FloatArray) -> FloatArray:
    """Per parameter set, the sum of squared residuals (B,) of (B, m)."""
    result: FloatArray = np.einsum("bm,bm->b", residuals, residuals)
    return result
