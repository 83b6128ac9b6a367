"""Decision thresholds fitted from observed actions and measured states (paper section 2.2).

An intention is active iff ``sign * (value - threshold) > 0``; its action copies it. With the
term weights and the offset fixed, the number of observed actions an intention misclassifies
is a step function of its threshold alone, constant between consecutive intention values.
Each threshold is fitted in two steps:

1. a convex surrogate solved with cvxpy: the hinge loss ``max(0, margin - y * sign * (value -
   t))`` with labels y = +1 (action observed) / -1 (not), t within the bounds;
2. the exact minimum of the misclassification count: one candidate per piece of the step
   function within the bounds (its midpoint), ties broken towards the piece of the surrogate's
   solution. The two end pieces, beyond every value, take the authors' rule: halfway from the
   extreme value to the end of the states' range [-1, 1] (when that lies in the piece), so an
   action never observed active gets ``(max value + 1) / 2`` ('<': ``(min value - 1) / 2``) and,
   symmetrically, an action never observed inactive ``(min value - 1) / 2`` ('<': ``(max
   value + 1) / 2``).

Work happens in the sign-folded axis ``s = sign * value`` with ``tau = sign * t``: there every
intention is active iff ``s > tau``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from mmm_toolkit.compile.model import BoolArray, CompiledModel, FloatArray, IntArray
from mmm_toolkit.errors import DataError, ParameterError
from mmm_toolkit.simulate import decide

#: Hinge margin of the surrogate, in units of the intention value (states lie in [-1, 1]).
DEFAULT_MARGIN = 0.01

#: The range of a state the authors' rule for actions never observed assumes.
RANGE_END = 1.0

CASE_MIXED, CASE_NEVER_ACTIVE, CASE_NEVER_INACTIVE = "mixed", "never_active", "never_inactive"


@dataclass(frozen=True)
class ThresholdFit:
    """Per intention (I,): the fitted threshold, the surrogate's, and their exact counts."""

    threshold: FloatArray
    errors: IntArray  # misclassified observations at `threshold`
    surrogate: FloatArray  # the hinge surrogate's solution
    surrogate_errors: IntArray
    points: IntArray  # observations used
    active: IntArray  # of which the action was observed active
    cases: tuple[str, ...]  # mixed, never_active or never_inactive


def misclassified(
    values: FloatArray, observed: FloatArray, sign: FloatArray, threshold: FloatArray
) -> IntArray:
    """Exact misclassification count per intention (I,) of thresholds (I,); NaN = unobserved."""
    predicted = np.asarray(sign) * (values - np.asarray(threshold)) > 0
    seen = ~np.isnan(observed)
    wrong = seen & (predicted != (observed == 1))
    counts: IntArray = wrong.sum(axis=0).astype(np.int64)
    return counts


def fit_thresholds(
    values: FloatArray,
    observed: FloatArray,
    sign: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    margin: float = DEFAULT_MARGIN,
) -> ThresholdFit:
    """Thresholds (I,) of intention values (n, I) from observed actions (n, I: 0, 1 or NaN).

    sign (I,) is +1 for '>' and -1 for '<'; lower/upper (I,) bound each threshold.
    """
    values, observed = np.asarray(values, np.float64), np.asarray(observed, np.float64)
    sign, lo, hi = _check_arrays(values, observed, sign, lower, upper)
    if margin < 0 or not np.isfinite(margin):
        raise ParameterError(f"the hinge margin must be finite and >= 0, got {margin}")
    folded = sign * values
    lo_s, hi_s = np.where(sign > 0, lo, -hi), np.where(sign > 0, hi, -lo)
    surrogate_s = _hinge_surrogate(folded, observed, lo_s, hi_s, margin)
    exact_s = np.array(
        [
            _exact_minimum(folded[:, i], observed[:, i], lo_s[i], hi_s[i], surrogate_s[i])
            for i in range(values.shape[1])
        ]
    )
    seen = ~np.isnan(observed)
    active = (seen & (observed == 1)).sum(axis=0)
    points = seen.sum(axis=0)
    cases = tuple(
        CASE_NEVER_ACTIVE if a == 0 else CASE_NEVER_INACTIVE if a == n else CASE_MIXED
        for a, n in zip(active.tolist(), points.tolist(), strict=True)
    )
    threshold, surrogate = sign * exact_s, sign * surrogate_s
    return ThresholdFit(
        threshold=threshold,
        errors=misclassified(values, observed, sign, threshold),
        surrogate=surrogate,
        surrogate_errors=misclassified(values, observed, sign, surrogate),
        points=points.astype(np.int64),
        active=active.astype(np.int64),
        cases=cases,
    )


def _check_arrays(
    values: FloatArray, observed: FloatArray, sign: FloatArray, lower: FloatArray, upper: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    if values.ndim != 2 or values.shape != observed.shape:
        raise DataError(
            f"values and observed actions must be (points, intentions) arrays of one shape, "
            f"got {values.shape} and {observed.shape}"
        )
    n_intentions = values.shape[1]
    arrays = [np.asarray(a, np.float64).reshape(-1) for a in (sign, lower, upper)]
    if any(a.shape != (n_intentions,) for a in arrays):
        raise ParameterError(f"sign, lower and upper need one entry per intention ({n_intentions})")
    sign, lo, hi = arrays
    if not np.all(np.abs(sign) == 1):
        raise ParameterError("sign must be +1 ('>') or -1 ('<') per intention")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
        raise ParameterError("threshold bounds must be finite with lower <= upper")
    seen = ~np.isnan(observed)
    if not np.all((observed[seen] == 0) | (observed[seen] == 1)):
        raise DataError("observed actions must be 0, 1 or NaN (not observed)")
    if not np.all(np.isfinite(values[seen])):
        raise DataError("intention values must be finite wherever the action is observed")
    empty = np.flatnonzero(~seen.any(axis=0))
    if empty.size:
        raise DataError(f"intention column(s) {empty.tolist()} have no observed action")
    return sign, lo, hi


def _hinge_surrogate(
    folded: FloatArray, observed: FloatArray, lo: FloatArray, hi: FloatArray, margin: float
) -> FloatArray:
    """One linear program for every intention: the hinge loss's minimizer in the bounds."""
    if folded.shape[1] == 0:
        return np.zeros(0)
    rows, cols = np.nonzero(~np.isnan(observed))
    labels = 2.0 * observed[rows, cols] - 1.0
    tau = cp.Variable(folded.shape[1])
    loss = cp.sum(cp.pos(margin - cp.multiply(labels, folded[rows, cols] - tau[cols])))
    problem = cp.Problem(cp.Minimize(loss), [tau >= lo, tau <= hi])
    problem.solve()
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or tau.value is None:
        raise DataError(f"the thresholds' convex surrogate did not solve ({problem.status})")
    # The solver may end a hair outside a bound.
    return np.clip(np.asarray(tau.value, dtype=np.float64), lo, hi)


def _exact_minimum(
    folded: FloatArray, observed: FloatArray, lo: float, hi: float, reference: float
) -> float:
    """The representative of the best piece of the step function, nearest to `reference`."""
    seen = ~np.isnan(observed)
    s, labels = folded[seen], observed[seen]
    start, end, candidate = _pieces(np.unique(s), lo, hi)
    shape = (s.size, candidate.size)
    counts = misclassified(
        np.broadcast_to(s[:, None], shape),
        np.broadcast_to(labels[:, None], shape),
        np.ones(candidate.size),
        candidate,
    )
    # Distance of the reference to each clipped piece, then to its representative.
    gap = np.maximum.reduce([start - reference, np.zeros_like(start), reference - end])
    best = np.lexsort((np.abs(candidate - reference), gap, counts))[0]
    return float(candidate[best])


Pieces = tuple[FloatArray, FloatArray, FloatArray]


def _pieces(distinct: FloatArray, lo: float, hi: float) -> Pieces:
    """The pieces [v_k, v_k+1) of the step function clipped to [lo, hi], and a point of each.

    Returns the clipped starts, ends and representatives of the non-empty pieces.
    """
    start = np.concatenate([[-np.inf], distinct])
    end = np.concatenate([distinct, [np.inf]])
    a, b = np.maximum(start, lo), np.minimum(end, hi)
    point = np.where(a < b, (a + b) / 2, a)
    below, above = (distinct[0] - RANGE_END) / 2, (distinct[-1] + RANGE_END) / 2
    if a[0] <= below <= b[0] and below < end[0]:
        point[0] = below
    if a[-1] <= above <= b[-1]:
        point[-1] = above
    keep = (a < b) | ((a == b) & (start <= a) & (a < end))
    return a[keep], b[keep], point[keep]


# --- the compiled model ------------------------------------------------------------------------


@dataclass(frozen=True)
class DecisionFit:
    """The fitted thresholds of a model's intentions whose threshold is estimated."""

    intention_ids: tuple[str, ...]
    parameter_ids: tuple[str, ...]  # `<intention> : threshold`, one per intention
    fit: ThresholdFit

    def thresholds(self) -> dict[str, float]:
        return dict(zip(self.parameter_ids, self.fit.threshold.tolist(), strict=True))

    def as_dict(self) -> dict[str, dict[str, Any]]:
        fit = self.fit
        return {
            pid: {
                "threshold": float(fit.threshold[i]),
                "errors": int(fit.errors[i]),
                "surrogate": float(fit.surrogate[i]),
                "surrogate_errors": int(fit.surrogate_errors[i]),
                "points": int(fit.points[i]),
                "active": int(fit.active[i]),
                "case": fit.cases[i],
            }
            for i, pid in enumerate(self.parameter_ids)
        }


def fit_decision_thresholds(
    model: CompiledModel,
    states: FloatArray,
    actions: FloatArray,
    *,
    margin: float = DEFAULT_MARGIN,
) -> DecisionFit:
    """Every estimated threshold of `model` from data points.

    states (n, n_slots): measured values in slot order, NaN where not measured; actions
    (n, n_actions): observed actions in model.decision.action_ids order, 0/1, NaN where not
    observed. A point enters an intention's fit only where every state of its terms is
    measured and its action observed. The term weights and offsets are the model's (fixed).
    Each intention is fitted on its own, also under at_most_one / exactly_one selection.
    """
    table = model.decision
    states, actions = np.asarray(states, np.float64), np.asarray(actions, np.float64)
    if states.ndim != 2 or states.shape[1] != len(model.slots):
        raise DataError(f"states must be (points, {len(model.slots)} slots), got {states.shape}")
    if actions.shape != (states.shape[0], len(table.action_ids)):
        raise DataError(
            f"actions must be ({states.shape[0]} points, {len(table.action_ids)} actions), "
            f"got {actions.shape}"
        )
    fitted = _fitted_intentions(model)
    intention_values = decide(model, model.nominal[None], np.nan_to_num(states)[None, None])[0]
    values, observed = _observations(model, states, actions, intention_values[0, 0], fitted)
    _check_observed(model, observed, fitted)
    threshold_params = table.threshold_param[fitted]
    fit = fit_thresholds(
        values,
        observed,
        table.sign[fitted],
        np.array([model.parameters[p].lower for p in threshold_params]),
        np.array([model.parameters[p].upper for p in threshold_params]),
        margin=margin,
    )
    return DecisionFit(
        tuple(table.intention_ids[i] for i in fitted),
        tuple(model.parameters[p].id for p in threshold_params),
        fit,
    )


def _fitted_intentions(model: CompiledModel) -> IntArray:
    """Intentions whose threshold is estimated; their other parameters must be fixed."""
    table = model.decision
    estimated = np.zeros(len(model.parameters), dtype=bool)
    estimated[model.estimated] = True
    fitted = np.flatnonzero(estimated[table.threshold_param])
    terms = table.term_param[np.isin(table.term_intention, fitted)]
    offsets = table.offset_param[fitted]
    blocking = [p for p in (*terms.tolist(), *offsets.tolist()) if p >= 0 and estimated[p]]
    if blocking:
        names = ", ".join(model.parameters[p].id for p in blocking)
        raise ParameterError(
            f"the thresholds are fitted with fixed intention weights and offsets, but {names} "
            "are estimated: with them the misclassification count is no longer a step function "
            "of one threshold, and the actions fix the weights only up to a positive factor "
            "(fix: give these parameters a value in the model file)"
        )
    without_action = sorted(set(fitted.tolist()) - set(table.action_intention.tolist()))
    if without_action:
        names = ", ".join(table.intention_ids[i] for i in without_action)
        raise ParameterError(
            f"no action carries out {names}, so its threshold cannot be fitted "
            "(fix: give it an action, or a fixed threshold)"
        )
    return fitted


def _observations(
    model: CompiledModel,
    states: FloatArray,
    actions: FloatArray,
    intention_values: FloatArray,
    fitted: IntArray,
) -> tuple[FloatArray, FloatArray]:
    """Values and observed actions (n * r, I) per fitted intention, r = most actions of one."""
    table = model.decision
    n_points = states.shape[0]
    carriers = [np.flatnonzero(table.action_intention == i) for i in fitted]
    blocks = max(len(c) for c in carriers) if carriers else 1
    values = np.zeros((blocks * n_points, len(fitted)))
    observed = np.full((blocks * n_points, len(fitted)), np.nan)
    for column, (intention, acts) in enumerate(zip(fitted, carriers, strict=True)):
        slots = table.term_slot[table.term_intention == intention]
        measured: BoolArray = np.all(np.isfinite(states[:, slots]), axis=1)
        for block, action in enumerate(acts):
            rows = slice(block * n_points, (block + 1) * n_points)
            values[rows, column] = intention_values[:, intention]
            observed[rows, column] = np.where(measured, actions[:, action], np.nan)
    return values, observed


def _check_observed(model: CompiledModel, observed: FloatArray, fitted: IntArray) -> None:
    table = model.decision
    empty = [i for column, i in enumerate(fitted) if np.all(np.isnan(observed[:, column]))]
    if empty:
        names = "; ".join(
            f"{table.intention_ids[i]} (action(s) {', '.join(_actions_of(model, i))})"
            for i in empty
        )
        raise DataError(
            f"no data point observes the action of {names} where the intention's states are "
            "measured, so its threshold cannot be fitted (fix: record the action, or fix the "
            "threshold in the model file)"
        )


def _actions_of(model: CompiledModel, intention: int) -> list[str]:
    table = model.decision
    return [table.action_ids[a] for a in np.flatnonzero(table.action_intention == intention)]
