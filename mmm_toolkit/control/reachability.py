"""Which modes the inputs can reach: interval bounds of every selector over reachable states.

Method (conservative: a cell that cannot be excluded is reachable):

1. Perceived inputs: each read input lies in its range ([low, high] from --input-ranges, else
   its declared range; booleans {0, 1}), divided by its normalization divisor. A normalized
   input with an open upper end is taken up to its divisor (the participant maximum), so to 1;
   without a normalization a closed range is divided by its upper end (values of a person
   never exceed their own maximum, so the perceived upper end is 1 either way).
2. Rational reasoning: each term's interval over its input's interval (each family is
   monotone in its input), summed per rpk slot.
3. States: a box that starts at the initial values and the ranges of the measured states (they
   are reset to answers) and grows by interval propagation through every stage of a step,
   the hull of every value a stage writes (the start values, read only by the first stages,
   are left out: a cell that only they occupy holds no trajectory),
   each scheduled weight taking the hull of the pieces whose cells its selector's interval
   meets, until the box stops growing. A box still growing after MAX_SWEEPS steps is widened
   to infinity where it grows (so every cell of such a selector is reachable).
4. A cell of a selector is reachable when the selector's interval meets it; a mode is
   reachable when each of its cells is (the product: joint exclusions are not tracked).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mmm_toolkit.compile.model import FAMILY_AFFINE, FAMILY_EXPONENTIAL, CompiledModel, FloatArray
from mmm_toolkit.control.modes import Mode, Selector, StepMaps
from mmm_toolkit.errors import DataError
from mmm_toolkit.spec.model import ModelSpec, VariableType

Range = tuple[float, float]

#: Steps of interval propagation before a growing box is widened to infinity.
MAX_SWEEPS = 100
#: A bound beyond this is taken as growing without limit.
_HUGE = 1e12
_TOLERANCE = 1e-9
_MAX_EXPONENT = 700.0  # exp() of more overflows; the bound stays finite but huge


@dataclass(frozen=True)
class Box:
    """Interval bounds [low, high] per slot (or per input column)."""

    low: FloatArray
    high: FloatArray

    def hull(self, other: Box) -> Box:
        return Box(np.minimum(self.low, other.low), np.maximum(self.high, other.high))


# --- inputs and rational reasoning ----------------------------------------------------------


def declared_ranges(spec: ModelSpec, overrides: Mapping[str, Range]) -> dict[str, Range]:
    """Raw range of every input: the override, else declared ([0, 1] for booleans).

    An open end is -inf / +inf here; normalization decides what an open upper end means.
    """
    ranges = {}
    for variable_id, variable in spec.variables.items():
        if not variable_id.startswith("input."):
            continue
        if variable_id in overrides:
            ranges[variable_id] = overrides[variable_id]
        elif variable.type is VariableType.BOOLEAN:
            ranges[variable_id] = (0.0, 1.0)
        else:
            low, high = variable.range or (None, None)
            ranges[variable_id] = (
                -math.inf if low is None else low,
                math.inf if high is None else high,
            )
    unknown = sorted(set(overrides) - set(ranges))
    if unknown:
        raise DataError(f"input ranges name unknown input(s): {', '.join(unknown)}")
    for input_id, (low, high) in ranges.items():
        if not low <= high:
            raise DataError(f"the range of '{input_id}' is empty: [{low}, {high}]")
    return ranges


def perceived_box(
    model: CompiledModel, ranges: Mapping[str, Range], normalization: Mapping[str, float] | None
) -> Box:
    """Bounds of every perceived input (step 1 of the method)."""
    low, high = [], []
    for column, input_id in enumerate(model.inputs.ids):
        lo, hi = ranges.get(input_id, (0.0, 1.0))
        if model.inputs.normalize[column]:
            given = (normalization or {}).get(input_id)
            divisor = given if given is not None else (hi if math.isfinite(hi) and hi > 0 else 1)
            if math.isinf(hi):
                hi = divisor
            lo, hi = lo / divisor, hi / divisor
        low.append(lo)
        high.append(hi)
    return Box(np.array(low, dtype=np.float64), np.array(high, dtype=np.float64))


def _term_range(family: int, p: list[float | None], value: Range) -> Range:
    ends = []
    for v in value:
        if family == FAMILY_AFFINE:
            slope = p[0] or 0.0
            ends.append((0.0 if slope == 0 else slope * v) + (p[1] or 0.0))
        elif family == FAMILY_EXPONENTIAL:
            amplitude, decay = p[0] or 0.0, p[1] or 0.0
            exponent = 0.0 if decay == 0 else -decay * v
            ends.append(
                (0.0 if amplitude == 0 else amplitude * math.exp(min(exponent, _MAX_EXPONENT)))
                + (p[2] or 0.0)
            )
        else:
            return (min(p[0] or 0.0, p[1] or 0.0), max(p[0] or 0.0, p[1] or 0.0))
    return min(ends), max(ends)


def _boolean_range(table_value: Range, p: list[float | None]) -> Range:
    """A boolean term takes if_true for a nonzero value, if_false for 0."""
    values = []
    if table_value[0] <= 0.0 <= table_value[1]:
        values.append(p[1] or 0.0)
    if table_value != (0.0, 0.0):
        values.append(p[0] or 0.0)
    return min(values), max(values)


def rpk_box(model: CompiledModel, theta: FloatArray, inputs: Box) -> Box:
    """Bounds of every slot's value after rational reasoning (rpk slots; others unbounded)."""
    per = model.perception
    low = np.full(len(model.slots), -math.inf)
    high = np.full(len(model.slots), math.inf)
    low[per.rpk_slots] = 0.0
    high[per.rpk_slots] = 0.0
    for k in range(len(per.target)):
        params = [float(theta[i]) if i >= 0 else None for i in per.params[k]]
        column = int(per.input[k])
        value = (float(inputs.low[column]), float(inputs.high[column]))
        if per.family[k] in (FAMILY_AFFINE, FAMILY_EXPONENTIAL):
            term = _term_range(int(per.family[k]), params, value)
        else:
            term = _boolean_range(value, params)
        with np.errstate(invalid="ignore"):
            low[per.target[k]] += term[0]
            high[per.target[k]] += term[1]
    return Box(low, high)


# --- states ---------------------------------------------------------------------------------


def cells_met(selector: Selector, low: float, high: float) -> list[int]:
    """The cells of a selector that [low, high] meets."""
    return [
        c
        for c in range(selector.cells)
        if selector.edges(c)[0] <= high and low < selector.edges(c)[1]
    ]


def _possible_modes(maps: StepMaps, box: Box) -> list[int]:
    """Indices (into maps.modes) of the modes whose cells the box meets."""
    met = [
        set(cells_met(s, float(box.low[s.slot]), float(box.high[s.slot])))
        or {s.cell_of(float(box.low[s.slot]))}
        for s in maps.selectors
    ]
    return [
        i
        for i, mode in enumerate(maps.modes)
        if all(c in cells for c, cells in zip(mode, met, strict=True))
    ]


def _products(
    a_low: FloatArray, a_high: FloatArray, b_low: FloatArray, b_high: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Element-wise interval products; 0 * inf is 0 (a zero weight ignores an unbounded source)."""
    with np.errstate(invalid="ignore"):
        corners = np.stack([a_low * b_low, a_low * b_high, a_high * b_low, a_high * b_high])
    return np.nan_to_num(corners, nan=0.0, posinf=math.inf, neginf=-math.inf).min(
        axis=0
    ), np.nan_to_num(corners, nan=0.0, posinf=math.inf, neginf=-math.inf).max(axis=0)


def _stage_box(maps: StepMaps, stage: int, box: Box) -> Box:
    cog, links = maps.model.cognition, maps.model.linkages
    first, last = int(cog.stage_bounds[stage]), int(cog.stage_bounds[stage + 1])
    low, high = box.low.copy(), box.high.copy()
    if first == last:
        return box
    targets = cog.targets[first:last]
    own = np.where(cog.self_param[first:last] >= 0, maps.theta[cog.self_param[first:last]], 0.0)
    acc_low, acc_high = _products(own, own, box.low[targets], box.high[targets])
    rows = np.arange(int(cog.link_start[first]), int(cog.link_start[last]))
    if rows.size:
        weights = maps.weights[np.ix_(rows, np.array(_possible_modes(maps, box), dtype=np.int64))]
        sources = links.source[rows]
        term_low, term_high = _products(
            weights.min(axis=1), weights.max(axis=1), box.low[sources], box.high[sources]
        )
        owner = np.searchsorted(cog.link_start[first : last + 1], rows, side="right") - 1
        with np.errstate(invalid="ignore"):
            np.add.at(acc_low, owner, term_low)
            np.add.at(acc_high, owner, term_high)
    low[targets], high[targets] = acc_low, acc_high
    return Box(low, high)


def _sweep(maps: StepMaps, box: Box, reasoning: Box, produced: Box) -> Box:
    """`produced` widened by every value one step from `box` writes (rpk and stage targets)."""
    cog = maps.model.cognition
    current = Box(box.low.copy(), box.high.copy())
    rpk = maps.model.perception.rpk_slots
    current.low[rpk], current.high[rpk] = reasoning.low[rpk], reasoning.high[rpk]
    low, high = produced.low.copy(), produced.high.copy()
    low[rpk], high[rpk] = (
        np.minimum(low[rpk], current.low[rpk]),
        np.maximum(high[rpk], current.high[rpk]),
    )
    for stage in maps.stages:
        current = _stage_box(maps, stage, current)
        targets = cog.targets[cog.stage_bounds[stage] : cog.stage_bounds[stage + 1]]
        low[targets] = np.minimum(low[targets], current.low[targets])
        high[targets] = np.maximum(high[targets], current.high[targets])
    return Box(low, high)


def initial_box(spec: ModelSpec, model: CompiledModel) -> Box:
    """The model's initial values, widened to the range of every measured state."""
    low, high = model.initial_x.copy(), model.initial_x.copy()
    for slot in model.measured_slots:
        declared = spec.variables[model.slots[slot]].range
        if declared is not None:
            lo, hi = declared
            low[slot] = min(low[slot], -math.inf if lo is None else lo)
            high[slot] = max(high[slot], math.inf if hi is None else hi)
    return Box(low, high)


def reachable_box(maps: StepMaps, start: Box, reasoning: Box) -> tuple[Box, bool]:
    """Bounds of every value a stage writes over every reachable step (slots never written:
    their start values); and whether the bounds converged.

    The start values themselves are read only by the first stages, so a cell that only they
    occupy holds no trajectory and is not counted as reachable.
    """
    produced = Box(np.full_like(start.low, math.inf), np.full_like(start.high, -math.inf))
    written = np.zeros(len(start.low), dtype=bool)
    written[maps.model.perception.rpk_slots] = True
    written[maps.model.cognition.targets] = True
    converged = False
    for _ in range(MAX_SWEEPS):
        grown = _sweep(maps, start.hull(produced), reasoning, produced)
        with np.errstate(invalid="ignore"):
            scale = 1.0 + np.maximum(np.abs(grown.low), np.abs(grown.high))
            change = np.nan_to_num(
                np.maximum(produced.low - grown.low, grown.high - produced.high) / scale,
                nan=np.inf,
            )
        produced = grown
        if not np.any(change[written] > _TOLERANCE):
            converged = True
            break
        if np.any(np.maximum(np.abs(grown.low), np.abs(grown.high))[maps.carried] > _HUGE):
            break
    if not converged:
        widened = _sweep(maps, start.hull(produced), reasoning, produced)
        produced = Box(
            np.where(widened.low < produced.low, -math.inf, produced.low),
            np.where(widened.high > produced.high, math.inf, produced.high),
        )
        for _ in range(len(maps.stages) + 2):  # infinity spreads along the stages
            produced = _sweep(maps, start.hull(produced), reasoning, produced)
    return Box(
        np.where(written, produced.low, start.low), np.where(written, produced.high, start.high)
    ), converged


def reachable_modes(maps: StepMaps, box: Box) -> set[Mode]:
    """Every mode whose cells the selectors' intervals all meet (step 4)."""
    options = [
        cells_met(s, float(box.low[s.slot]), float(box.high[s.slot])) for s in maps.selectors
    ]
    return {m for m in maps.modes if all(c in o for c, o in zip(m, options, strict=True))}
