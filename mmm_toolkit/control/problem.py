"""The control problem of a model file, compiled: candidates, objective, constraints, resets.

Read once from the validated spec's ``control`` section and the compiled model; everything
downstream works on the arrays here. Candidates are every combination of the candidate
values, the first input varying slowest, so the order of the file breaks ties.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from mmm_toolkit.compile.model import BoolArray, CompiledModel, FloatArray, IntArray
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.spec.model import ModelSpec, StateResets

#: Constraint status of a candidate, in the order the constraints are relaxed.
MEETS_ALL, MEETS_HARD, VIOLATES_HARD = "meets all", "meets hard only", "violates hard"
STATUSES = (MEETS_ALL, MEETS_HARD, VIOLATES_HARD)


@dataclass(frozen=True)
class ControlProblem:
    """What the robot may choose and how a prediction is scored."""

    model: CompiledModel
    candidate_ids: tuple[str, ...]  # control input ids
    candidate_columns: IntArray  # their columns in the model's inputs
    candidates: FloatArray  # (C, n_control), every combination
    difficulty: int  # index into candidate_ids of the episode difficulty, -1 for none
    reward: int  # index into candidate_ids of the episode reward, -1 for none
    term_slots: IntArray
    term_weights: FloatArray
    term_abs: BoolArray
    clip: tuple[float, float] | None
    step_weights: tuple[float, ...] | None
    constraint_actions: IntArray  # columns of the model's actions
    constraint_active: BoolArray  # the value each must have
    constraint_hard: BoolArray
    resets: StateResets

    @classmethod
    def from_spec(cls, spec: ModelSpec, model: CompiledModel) -> ControlProblem:
        control = spec.control
        if not control.candidates:
            raise ParameterError(f"model '{model.name}' declares no control candidates")
        ids = tuple(control.candidates)
        values = [[float(v) for v in control.candidates[i]] for i in ids]
        grid = np.array(list(itertools.product(*values)), dtype=np.float64)
        terms = control.objective.terms
        actions = model.decision.action_ids
        return cls(
            model=model,
            candidate_ids=ids,
            candidate_columns=np.array([model.inputs.ids.index(i) for i in ids]),
            candidates=grid,
            difficulty=ids.index(control.episode.difficulty) if control.episode.difficulty else -1,
            reward=ids.index(control.episode.reward) if control.episode.reward else -1,
            term_slots=np.array([model.slot(v) for v in terms], dtype=np.int64),
            term_weights=np.array([t.weight for t in terms.values()]),
            term_abs=np.array([t.transform == "abs" for t in terms.values()]),
            clip=control.objective.clip,
            step_weights=(
                tuple(control.objective.step_weights)
                if control.objective.step_weights is not None
                else None
            ),
            constraint_actions=np.array(
                [actions.index(c.action) for c in control.constraints], dtype=np.int64
            ),
            constraint_active=np.array([c.must_be == "active" for c in control.constraints]),
            constraint_hard=np.array(
                [c.strength == "hard" for c in control.constraints], dtype=bool
            ),
            resets=control.resets,
        )

    def allowed(self, reward_allowed: bool) -> IntArray:
        """Indices of the candidates the robot may choose now (no reward where none may be)."""
        if reward_allowed or self.reward < 0:
            return np.arange(len(self.candidates))
        return np.flatnonzero(self.candidates[:, self.reward] == 0.0)

    def weights(self, horizon: int) -> FloatArray:
        """The per-decision weights of a look-ahead over `horizon` decisions."""
        if self.step_weights is None:
            return np.ones(horizon)
        if len(self.step_weights) < horizon:
            raise ParameterError(
                f"control.objective.step_weights has {len(self.step_weights)} weights, "
                f"the horizon is {horizon}: give one per decision"
            )
        return np.array(self.step_weights[:horizon])

    def cost(self, values: FloatArray, weights: FloatArray) -> FloatArray:
        """J of predictions (..., h, n_slots) at the scored steps, weighted: shape (...)."""
        x = values[..., self.term_slots]
        if self.clip is not None:
            x = np.clip(x, *self.clip)
        x = np.where(self.term_abs, np.abs(x), x)
        return (x @ self.term_weights) @ weights

    def status(self, actions: BoolArray) -> IntArray:
        """Index into STATUSES of predicted actions (..., h, n_actions) at the scored steps."""
        broken = actions[..., self.constraint_actions] != self.constraint_active
        broken = broken.any(axis=-2)  # at any scored step
        hard = (broken & self.constraint_hard).any(axis=-1)
        soft = (broken & ~self.constraint_hard).any(axis=-1)
        return np.where(hard, 2, np.where(soft, 1, 0))


def choose(cost: FloatArray, status: IntArray) -> tuple[int, str]:
    """The lowest cost in the best status tier; ties: the first. Returns (index, reason)."""
    tier = int(status.min())
    eligible = np.flatnonzero(status == tier)
    best = int(eligible[np.argmin(cost[eligible])])
    reasons = (
        "lowest predicted cost meeting every constraint",
        "no candidate meets the soft constraints: lowest cost meeting the hard ones",
        "no candidate meets the hard constraints: lowest predicted cost",
    )
    return best, reasons[tier]
