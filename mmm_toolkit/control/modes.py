"""Modes of a compiled model and the affine map of every stage and step within a mode.

A scheduled weight takes the piece of its source's (and target's) value. The variables that
choose pieces are the *selectors*; the breakpoints of all schedules reading a selector cut its
values into cells, and a *mode* is one cell per selector: within a mode every scheduled weight
is one number, so every stage of cognition is linear in the slot vector x.

One model step is: rational reasoning writes the rpk slots from the inputs (the only
non-linear part, and it depends on the inputs alone), then the stages of every iteration --
perceived knowledge (first iteration only, or each one with update_order pk_each_iteration),
beliefs/goals/emotions, biases -- each a synchronous update (all targets from the current x).
So within a mode, x_{k+1} = F x_k' with x_k' = x_k with the rpk slots replaced, and over the
*carried* slots z (everything but rpk and constants: pk, biases, beliefs, goals, emotions)
z_{k+1} = A z_k + b(u_k, constants). The bias lag is in A: the biases written at the end of a
step enter the next step's perceived knowledge. Perceived knowledge is carried too but read
by nothing before it is recomputed, so its columns of A are zero (eigenvalues 0).

The matrices are built from the compiled tables (which the compiler lowered from the resolved
form) and a full parameter vector, with the kernel's piece rule.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import product

import numpy as np

from mmm_toolkit.compile.model import (
    STAGE_BIAS,
    STAGE_PK,
    STAGE_STATES,
    CompiledModel,
    FloatArray,
    IntArray,
)

Mode = tuple[int, ...]


@dataclass(frozen=True)
class Selector:
    """A variable whose value chooses pieces, with the union of the breakpoints read on it."""

    slot: int
    variable_id: str
    breakpoints: tuple[float, ...]

    @property
    def cells(self) -> int:
        return len(self.breakpoints) + 1

    def cell_of(self, value: float) -> int:
        """The kernel's rule: a value equal to a breakpoint takes the cell above it."""
        return sum(1 for b in self.breakpoints if value >= b)

    def edges(self, cell: int) -> tuple[float, float]:
        """[low, high) of a cell."""
        low = self.breakpoints[cell - 1] if cell > 0 else -math.inf
        high = self.breakpoints[cell] if cell < len(self.breakpoints) else math.inf
        return low, high

    def describe(self, cell: int) -> str:
        low, high = self.edges(cell)
        if math.isinf(low):
            return f"{self.variable_id} < {high:g}"
        if math.isinf(high):
            return f"{self.variable_id} >= {low:g}"
        return f"{low:g} <= {self.variable_id} < {high:g}"


def stage_sequence(model: CompiledModel) -> list[int]:
    """The stages of one step in the kernel's order."""
    stages = []
    for iteration in range(model.iterations):
        if iteration == 0 or model.pk_each_iteration:
            stages.append(STAGE_PK)
        stages.extend((STAGE_STATES, STAGE_BIAS))
    return stages


def _breakpoints(values: FloatArray, start: IntArray, link: int) -> FloatArray:
    return values[start[link] : start[link + 1]]


def selectors(model: CompiledModel) -> tuple[Selector, ...]:
    """Every selector of the model, in slot order."""
    links = model.linkages
    cuts: dict[int, set[float]] = {}
    for link in range(len(links.keys)):
        for slot, values, start in (
            (links.source[link], links.source_bp, links.source_bp_start),
            (links.target[link], links.target_bp, links.target_bp_start),
        ):
            points = _breakpoints(values, start, link)
            if points.size:
                cuts.setdefault(int(slot), set()).update(points.tolist())
    return tuple(
        Selector(slot, model.slots[slot], tuple(sorted(cuts[slot]))) for slot in sorted(cuts)
    )


def all_modes(chosen: Sequence[Selector]) -> Iterator[Mode]:
    return product(*(range(s.cells) for s in chosen))


def describe(chosen: Sequence[Selector], mode: Mode) -> str:
    """A mode in words, e.g. `belief.x < 0, emotion.e >= 0` (`single mode` without selectors)."""
    return ", ".join(s.describe(c) for s, c in zip(chosen, mode, strict=True)) or "single mode"


def constant_slots(model: CompiledModel) -> IntArray:
    return np.array(
        [i for i, v in enumerate(model.slots) if v.startswith("constant.")], dtype=np.int64
    )


def carried_slots(model: CompiledModel) -> IntArray:
    """Slots with a value carried from one step to the next: all but rpk and constants."""
    fixed = set(model.perception.rpk_slots.tolist()) | set(constant_slots(model).tolist())
    return np.array([i for i in range(len(model.slots)) if i not in fixed], dtype=np.int64)


class StepMaps:
    """The linear part of every stage and step of one model under one parameter vector."""

    def __init__(self, model: CompiledModel, theta: FloatArray) -> None:
        self.model = model
        self.theta = np.asarray(theta, dtype=np.float64)
        self.selectors = selectors(model)
        self.cell_slot = {s.slot: k for k, s in enumerate(self.selectors)}
        self.stages = stage_sequence(model)
        self.carried = carried_slots(model)
        self.modes: list[Mode] = list(all_modes(self.selectors))
        #: weight of every linkage (rows) in every mode of self.modes (columns)
        self.weights = np.array(
            [[self.weight(link, m) for m in self.modes] for link in range(len(model.linkages.keys))]
        ).reshape(len(model.linkages.keys), len(self.modes))

    # -- pieces ---------------------------------------------------------------------------

    def _cell(self, slot: int, points: FloatArray, mode: Mode) -> int:
        """The cell of a linkage's own breakpoints that the selector's cell lies in."""
        if not points.size:
            return 0
        selector = self.selectors[self.cell_slot[slot]]
        low, _ = selector.edges(mode[self.cell_slot[slot]])
        return int(np.count_nonzero(points <= low))

    def weight(self, link: int, mode: Mode) -> float:
        """The weight of a linkage in a mode (the piece the kernel would take)."""
        return float(self.theta[self.weight_index(link, mode)])

    def weight_index(self, link: int, mode: Mode) -> int:
        """The theta index of the linkage's piece in a mode."""
        links = self.model.linkages
        sbp = _breakpoints(links.source_bp, links.source_bp_start, link)
        tbp = _breakpoints(links.target_bp, links.target_bp_start, link)
        piece = self._cell(int(links.source[link]), sbp, mode) * (tbp.size + 1)
        piece += self._cell(int(links.target[link]), tbp, mode)
        return int(links.piece_param[links.piece_start[link] + piece])

    def stage_selectors(self, stage: int) -> tuple[int, ...]:
        """Indices of the selectors that the stage's scheduled weights read."""
        cog, links = self.model.cognition, self.model.linkages
        first = cog.link_start[cog.stage_bounds[stage]]
        last = cog.link_start[cog.stage_bounds[stage + 1]]
        used = set()
        for link in range(first, last):
            if links.source_bp_start[link + 1] > links.source_bp_start[link]:
                used.add(self.cell_slot[int(links.source[link])])
            if links.target_bp_start[link + 1] > links.target_bp_start[link]:
                used.add(self.cell_slot[int(links.target[link])])
        return tuple(sorted(used))

    def mode_of(self, x: FloatArray) -> Mode:
        return tuple(s.cell_of(float(x[s.slot])) for s in self.selectors)

    # -- matrices over all slots ------------------------------------------------------------

    def stage_matrix(self, stage: int, mode: Mode) -> FloatArray:
        """x after the stage = M @ x before it (every slot; untouched rows are identity)."""
        cog, links = self.model.cognition, self.model.linkages
        matrix = np.eye(len(self.model.slots))
        for g in range(cog.stage_bounds[stage], cog.stage_bounds[stage + 1]):
            target = int(cog.targets[g])
            matrix[target, :] = 0.0
            if cog.self_param[g] >= 0:
                matrix[target, target] = self.theta[cog.self_param[g]]
            for link in range(cog.link_start[g], cog.link_start[g + 1]):
                matrix[target, links.source[link]] += self.weight(link, mode)
        return matrix

    def step_matrix(self, mode: Mode) -> FloatArray:
        """x_{k+1} = F @ x_k', x_k' the slots after rational reasoning, all in one mode."""
        result = np.eye(len(self.model.slots))
        for stage in self.stages:
            result = self.stage_matrix(stage, mode) @ result
        return result

    def restrict(self, matrix: FloatArray) -> FloatArray:
        """The block of a slot matrix acting on the carried slots."""
        return matrix[np.ix_(self.carried, self.carried)]

    def step(self, mode: Mode) -> FloatArray:
        """A: the linear part of one step over the carried slots, in one mode."""
        return self.restrict(self.step_matrix(mode))

    def stage_modes(self, x: FloatArray) -> tuple[list[Mode], FloatArray]:
        """The mode at the start of every stage of one step from x', and x after the step."""
        modes, value = [], np.array(x, dtype=np.float64)
        for stage in self.stages:
            mode = self.mode_of(value)
            modes.append(mode)
            value = self.stage_matrix(stage, mode) @ value
        return modes, value

    # -- the paper's W ---------------------------------------------------------------------

    def paper_w(self, mode: Mode) -> FloatArray:
        """W over beliefs, goals and emotions: self weights on the diagonal, cross weights
        w_ji at (i, j) between states (the paper's check; pk, biases and iterations left out)."""
        cog, links = self.model.cognition, self.model.linkages
        states = [int(s) for s in self.model.state_slots]
        index = {slot: k for k, slot in enumerate(states)}
        w = np.zeros((len(states), len(states)))
        first, last = cog.stage_bounds[STAGE_STATES], cog.stage_bounds[STAGE_STATES + 1]
        for g in range(first, last):
            row = index[int(cog.targets[g])]
            if cog.self_param[g] >= 0:
                w[row, row] = self.theta[cog.self_param[g]]
            for link in range(cog.link_start[g], cog.link_start[g + 1]):
                source = int(links.source[link])
                if source in index:
                    w[row, index[source]] += self.weight(link, mode)
        return w


def spectral_radius(matrix: FloatArray) -> float:
    if matrix.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))
