"""Residuals of a compiled model on a Dataset: one kernel call per batch of parameter sets.

A cost is a set of prediction *windows*: a window starts from the state a data point resets
to (teacher forcing) and steps through the inputs of the following points of the same
session. The one-step cost (the authors') has a window of one step per target point; the
n-step cost windows of n steps weighted per step; the free-run cost one window per session
from its first point. Each (window, step, measured variable) with an answer is one *entry*
of the residual vector, sqrt(weight) * (predicted - measured), so the weighted sum of
squared errors is the sum of squared residuals.

With the prior penalty (``CostSpec.prior_penalty``), the rows of the parameters' priors
(:class:`mmm_toolkit.priors.ModelPriors`) follow the data rows of every part: the optimizers
and the Jacobian see the MAP objective; :meth:`Residuals.data` and the MSEs stay data only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from itertools import pairwise
from typing import Literal

import numpy as np

from mmm_toolkit.compile import kernels, sensitivities
from mmm_toolkit.compile.model import BoolArray, CompiledModel, FloatArray, IntArray
from mmm_toolkit.errors import DataError, ParameterError
from mmm_toolkit.identify.dataset import Dataset
from mmm_toolkit.priors import ModelPriors
from mmm_toolkit.simulate import gathered_residuals, sum_of_squares

#: How `jacobian` differentiates: finite differences over E + 1 parameter sets per point, or
#: forward sensitivities (one pass of the tangent kernel, exact up to rounding).
JacobianMethod = Literal["finite_differences", "sensitivities"]
JACOBIAN_METHODS: tuple[JacobianMethod, ...] = ("finite_differences", "sensitivities")


@dataclass(frozen=True)
class CostSpec:
    """Which predictions are scored and how they are weighted."""

    horizon: int = 1
    step_weights: tuple[float, ...] | None = None  # one per step; default all 1
    variable_weights: Mapping[str, float] = field(default_factory=dict)  # default 1
    free_run: bool = False
    #: measured slot -> the slot whose prediction is compared with it (default: itself)
    predicted: Mapping[int, int] = field(default_factory=dict)
    #: add the rows of the parameters' priors (a MAP penalty) to the residuals
    prior_penalty: bool = False

    def weights(self) -> FloatArray:
        if self.step_weights is None:
            return np.ones(self.horizon)
        weights = np.asarray(self.step_weights, dtype=np.float64)
        if weights.shape != (self.horizon,):
            raise DataError(f"{len(weights)} step weights for a horizon of {self.horizon}")
        return weights


@dataclass(frozen=True)
class Windows:
    """Kernel inputs of every prediction window, padded to the longest."""

    start_point: IntArray  # (R,) the point each window resets to
    length: IntArray  # (R,) steps of each window
    perceived: FloatArray  # (R, S, n_inputs)
    reset_values: FloatArray  # (R, S, n_slots)
    reset_mask: BoolArray  # (R, S)
    initial: FloatArray  # (R, n_slots)


@dataclass(frozen=True)
class Entries:
    """The residual vector's layout: one row per scored (window, step, slot)."""

    window: IntArray
    step: IntArray
    slot: IntArray  # predicted slot
    measured_slot: IntArray
    point: IntArray  # the data point whose answer is the target
    target: FloatArray
    sqrt_weight: FloatArray

    def __len__(self) -> int:
        return int(self.window.shape[0])

    def select(self, mask: BoolArray) -> Entries:
        return Entries(
            self.window[mask],
            self.step[mask],
            self.slot[mask],
            self.measured_slot[mask],
            self.point[mask],
            self.target[mask],
            self.sqrt_weight[mask],
        )


def build_windows(dataset: Dataset, cost: CostSpec) -> Windows:
    """Windows that never cross a session; the first point of a session is never a target."""
    starts, lengths = [], []
    bounds = dataset.session_start
    for first, end in pairwise(bounds.tolist()):
        if cost.free_run:
            if end - first > 1:
                starts.append(first)
                lengths.append(end - first - 1)
            continue
        # Window k resets to point k-1 and predicts k .. k+horizon-1, all in the session.
        for start in range(first, end - cost.horizon):
            starts.append(start)
            lengths.append(cost.horizon)
    if not starts:
        raise DataError(
            f"{dataset.origin.source[0]}: too few data points per session for this cost "
            f"(horizon {cost.horizon}); each session needs more than {cost.horizon} points"
        )
    start_point, length = np.asarray(starts, np.int64), np.asarray(lengths, np.int64)
    n_steps = int(length.max())
    steps = np.arange(n_steps)
    point = np.minimum(start_point[:, None] + 1 + steps[None, :], dataset.n_points - 1)
    perceived = dataset.perceived[point]
    perceived[steps[None, :] >= length[:, None]] = 0.0  # padding, never scored
    n_slots = len(dataset.model.slots)
    reset_values = np.full((len(starts), n_steps, n_slots), np.nan)
    reset_values[:, 0, :] = dataset.reset[start_point]
    reset_mask = np.zeros((len(starts), n_steps), dtype=bool)
    reset_mask[:, 0] = True
    initial = np.broadcast_to(dataset.model.initial_x, (len(starts), n_slots)).copy()
    return Windows(start_point, length, perceived, reset_values, reset_mask, initial)


def build_entries(dataset: Dataset, windows: Windows, cost: CostSpec) -> Entries:
    model = dataset.model
    step_weights = np.ones(int(windows.length.max())) if cost.free_run else cost.weights()
    measured_slots = model.measured_slots
    variable_weight = np.array(
        [cost.variable_weights.get(model.slots[s], 1.0) for s in measured_slots]
    )
    predicted = np.array([cost.predicted.get(int(s), int(s)) for s in measured_slots])
    w_idx, s_idx = np.nonzero(np.arange(step_weights.shape[0])[None, :] < windows.length[:, None])
    point = windows.start_point[w_idx] + 1 + s_idx
    target = dataset.measured[point][:, measured_slots]  # (n_pairs, n_measured)
    weight = step_weights[s_idx][:, None] * variable_weight[None, :]
    keep = np.isfinite(target) & (weight > 0)
    pair, var = np.nonzero(keep)
    return Entries(
        window=w_idx[pair],
        step=s_idx[pair],
        slot=predicted[var],
        measured_slot=measured_slots[var],
        point=point[pair],
        target=target[pair, var],
        sqrt_weight=np.sqrt(weight[pair, var]),
    )


def _restricted(windows: Windows, entries: Entries) -> tuple[Windows, Entries]:
    """Only the windows that some entry scores, entries renumbered to them."""
    used, renumbered = np.unique(entries.window, return_inverse=True)
    sub = Windows(
        windows.start_point[used],
        windows.length[used],
        windows.perceived[used],
        windows.reset_values[used],
        windows.reset_mask[used],
        windows.initial[used],
    )
    return sub, replace(entries, window=renumbered.astype(np.int64))


class Residuals:
    """residuals(theta) -> (B, m) for a Dataset and a cost; parts select entries by point.

    Each part (``all`` and the named point masks) runs only the windows it scores.
    `jacobian_method` is how :func:`jacobian` differentiates these residuals.
    """

    def __init__(
        self,
        dataset: Dataset,
        cost: CostSpec,
        parts: Mapping[str, BoolArray] | None = None,
        jacobian_method: JacobianMethod = "sensitivities",
    ) -> None:
        if jacobian_method not in JACOBIAN_METHODS:
            raise ParameterError(
                f"unknown Jacobian method '{jacobian_method}' (use {', '.join(JACOBIAN_METHODS)})"
            )
        self.dataset = dataset
        self.cost = cost
        self.jacobian_method = jacobian_method
        windows = build_windows(dataset, cost)
        entries = build_entries(dataset, windows, cost)
        selections = {"all": entries}
        for name, point_mask in (parts or {}).items():
            selections[name] = entries.select(point_mask[entries.point])
        self.parts = {name: _restricted(windows, e) for name, e in selections.items()}
        priors = ModelPriors.of(dataset.model) if cost.prior_penalty else None
        self.penalty = priors if priors is not None and priors.n_rows else None

    @property
    def model(self) -> CompiledModel:
        return self.dataset.model

    def entries(self, part: str = "all") -> Entries:
        return self._part(part)[1]

    def size(self, part: str = "all") -> int:
        return len(self.entries(part))

    def _part(self, part: str) -> tuple[Windows, Entries]:
        try:
            return self.parts[part]
        except KeyError:
            raise DataError(f"no data part '{part}' (have: {', '.join(self.parts)})") from None

    def _batch(self, theta: FloatArray) -> FloatArray:
        batch = np.atleast_2d(np.asarray(theta, dtype=np.float64))
        if batch.shape[-1] != len(self.model.parameters):
            raise ParameterError(
                f"theta must have {len(self.model.parameters)} entries per set, "
                f"got shape {np.shape(theta)}"
            )
        return batch

    def predictions(self, theta: FloatArray, part: str = "all") -> FloatArray:
        """Every slot after every step of the part's windows, (B, R, S, n_slots)."""
        w = self._part(part)[0]
        return kernels.run(
            self.model, self._batch(theta), w.perceived, w.initial, w.reset_values, w.reset_mask
        )

    def predictions_with_tangents(
        self, theta: FloatArray, wrt: IntArray, part: str = "all"
    ) -> tuple[FloatArray, FloatArray]:
        """The predictions and their derivatives by theta[wrt], (B, R, S, n_slots, E)."""
        w = self._part(part)[0]
        return sensitivities.run_with_tangents(
            self.model, self._batch(theta), wrt, w.perceived, w.initial, w.reset_values,
            w.reset_mask,
        )  # fmt: skip

    def data(self, theta: FloatArray, part: str = "all") -> FloatArray:
        """The data rows (B, size(part)), one per entry."""
        e = self.entries(part)
        values = self.predictions(theta, part)
        return gathered_residuals(values, e.window, e.step, e.slot, e.target, e.sqrt_weight)

    def __call__(self, theta: FloatArray, part: str = "all") -> FloatArray:
        """The objective's rows: the data rows, then the prior penalty's (if any)."""
        rows = self.data(theta, part)
        if self.penalty is None:
            return rows
        return np.concatenate([rows, self.penalty.rows(self._batch(theta))], axis=1)

    def sse(self, theta: FloatArray, part: str = "all") -> FloatArray:
        """The objective per parameter set (B,): weighted SSE, plus the penalty if any."""
        return sum_of_squares(self(theta, part))

    def data_sse(self, theta: FloatArray, part: str = "all") -> FloatArray:
        """The weighted sum of squared errors per parameter set (B,), without the penalty."""
        return sum_of_squares(self.data(theta, part))

    def per_variable_sse(self, theta: FloatArray, part: str = "all") -> dict[str, float]:
        """Of one parameter set: the sum of squared residuals per measured variable."""
        entries = self.entries(part)
        residuals = self.data(np.atleast_2d(theta)[:1], part)[0]
        return {
            self.model.slots[int(slot)]: float(
                np.sum(residuals[entries.measured_slot == slot] ** 2)
            )
            for slot in self.model.measured_slots
        }


@dataclass(frozen=True)
class FreeParameters:
    """The parameters an optimizer moves, on their search scale, within their bounds."""

    model: CompiledModel
    index: IntArray  # into theta
    base: FloatArray  # (P,) values of every parameter not moved
    log_scale: BoolArray
    lower: FloatArray  # search scale
    upper: FloatArray

    @classmethod
    def of(
        cls, model: CompiledModel, ids: Sequence[str], base: FloatArray | None = None
    ) -> FreeParameters:
        positions = {pid: i for i, pid in enumerate(model.parameter_ids)}
        unknown = [pid for pid in ids if pid not in positions]
        if unknown:
            raise ParameterError(f"unknown parameter id(s): {', '.join(unknown)}")
        index = np.asarray([positions[pid] for pid in ids], dtype=np.int64)
        info = [model.parameters[i] for i in index]
        log_scale = np.array([p.scale.value == "log10" for p in info], dtype=bool)
        lower = np.array([p.lower for p in info], dtype=np.float64)
        upper = np.array([p.upper for p in info], dtype=np.float64)
        unbounded = [p.id for p in info if not (np.isfinite(p.lower) and np.isfinite(p.upper))]
        if unbounded:
            raise ParameterError(
                "multi-start identification needs finite bounds on every estimated "
                f"parameter; give bounds to: {', '.join(unbounded)}"
            )
        lower = np.where(log_scale, np.log10(np.where(log_scale, lower, 1.0)), lower)
        upper = np.where(log_scale, np.log10(np.where(log_scale, upper, 1.0)), upper)
        nominal = model.nominal.copy() if base is None else np.asarray(base, np.float64).copy()
        return cls(model, index, nominal, log_scale, lower, upper)

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(self.model.parameters[i].id for i in self.index)

    def __len__(self) -> int:
        return int(self.index.shape[0])

    def natural(self, z: FloatArray) -> FloatArray:
        z = np.asarray(z, dtype=np.float64)
        return np.where(self.log_scale, 10.0**z, z)

    def natural_slope(self, z: FloatArray) -> FloatArray:
        """d natural / d z at z: ln(10) * value on a log10 scale, else 1."""
        slope: FloatArray = np.where(self.log_scale, np.log(10.0) * self.natural(z), 1.0)
        return slope

    def search(self, values: FloatArray) -> FloatArray:
        values = np.asarray(values, dtype=np.float64)
        return np.where(self.log_scale, np.log10(np.where(self.log_scale, values, 1.0)), values)

    def theta(self, z: FloatArray) -> FloatArray:
        """Full parameter sets (N, P) from search-scale values of the free ones (N, E)."""
        z = np.atleast_2d(z)
        theta = np.broadcast_to(self.base, (z.shape[0], self.base.shape[0])).copy()
        theta[:, self.index] = self.natural(z)
        return theta

    def with_base(self, base: FloatArray) -> FreeParameters:
        return FreeParameters(
            self.model, self.index, np.asarray(base, np.float64).copy(), self.log_scale,
            self.lower, self.upper,
        )  # fmt: skip


def finite_difference_steps(free: FreeParameters, z: FloatArray) -> FloatArray:
    """Forward steps (N, E), backward (negative) where a forward step would leave the bounds."""
    step = np.sqrt(np.finfo(np.float64).eps) * np.maximum(1.0, np.abs(z))
    steps: FloatArray = np.where(z + step > free.upper, -step, step)
    return steps


def jacobian(
    residuals: Residuals, free: FreeParameters, z: FloatArray, part: str = "all"
) -> tuple[FloatArray, FloatArray]:
    """Residuals (N, m) and their Jacobian (N, m, E) on the search scale at N points (N, E),
    in one kernel call, by the residuals' `jacobian_method`; the penalty rows (exact) last.
    """
    if residuals.jacobian_method == "sensitivities":
        rows, jac = sensitivity_jacobian(residuals, free, z, part)
    else:
        rows, jac = finite_difference_jacobian(residuals, free, z, part)
    if residuals.penalty is None:
        return rows, jac
    z = np.atleast_2d(np.asarray(z, dtype=np.float64))
    extra, extra_jac = residuals.penalty.rows_and_jacobian(
        free.theta(z), free.index, free.natural_slope(z)
    )
    return np.concatenate([rows, extra], axis=1), np.concatenate([jac, extra_jac], axis=1)


def sensitivity_jacobian(
    residuals: Residuals, free: FreeParameters, z: FloatArray, part: str = "all"
) -> tuple[FloatArray, FloatArray]:
    """As :func:`jacobian` for the data rows, from forward sensitivities: exact where no piece
    of a scheduled weight changes (a breakpoint is crossed only on a set of measure zero).
    """
    z = np.atleast_2d(np.asarray(z, dtype=np.float64))
    e = residuals.entries(part)
    values, tangents = residuals.predictions_with_tangents(free.theta(z), free.index, part)
    base = gathered_residuals(values, e.window, e.step, e.slot, e.target, e.sqrt_weight)
    scale = e.sqrt_weight[None, :, None] * free.natural_slope(z)[:, None, :]
    jac: FloatArray = tangents[:, e.window, e.step, e.slot, :] * scale
    return base, jac


def finite_difference_jacobian(
    residuals: Residuals, free: FreeParameters, z: FloatArray, part: str = "all"
) -> tuple[FloatArray, FloatArray]:
    """As :func:`jacobian` for the data rows, by forward differences over E + 1 parameter sets
    per point."""
    z = np.atleast_2d(np.asarray(z, dtype=np.float64))
    n, e = z.shape
    steps = finite_difference_steps(free, z)
    sets = np.repeat(z[:, None, :], e + 1, axis=1)
    sets[:, 1:, :] += steps[:, :, None] * np.eye(e)[None, :, :]
    values = residuals.data(free.theta(sets.reshape(n * (e + 1), e)), part)
    values = values.reshape(n, e + 1, -1)
    base = values[:, 0, :]
    jac = (values[:, 1:, :] - base[:, None, :]) / steps[:, :, None]
    return base, np.swapaxes(jac, 1, 2)
