"""The model-based controller: candidates predicted from the current state, the best chosen.

Every candidate sequence of the look-ahead (see :mod:`mmm_toolkit.control.prediction`) is
simulated from the controller's estimate of the person's state, in one batched call of the
compiled model per decision of the look-ahead (see :mod:`mmm_toolkit.control.sequences`),
scored by the declared objective and checked against the declared constraints; the lowest
cost in the best constraint tier wins, ties keep the candidates' order. Horizon 1 is the
authors' controller. Longer horizons enumerate every sequence when there are at most
``max_sequences``, else a beam search keeps the ``beam`` best partial sequences after each
decision. With an ensemble of parameter sets, each set has its own
estimate; a sequence's cost is the mean or the worst over the sets and a constraint holds
only when it holds for every set.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mmm_toolkit.compile.model import FloatArray, IntArray
from mmm_toolkit.control.policies import (
    ClosedLoopPolicy,
    DecisionRecord,
    SessionLimits,
    SessionView,
)
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import STATUSES, ControlProblem, choose
from mmm_toolkit.control.sequences import PrefixTree, predict
from mmm_toolkit.data.sessions import DATA_POINT_KINDS
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.simulate import ModelState, decide, simulate

Robust = Literal["mean", "worst"]
#: The status of a candidate the beam search pruned: below every real tier.
_PRUNED = len(STATUSES)


@dataclass(frozen=True)
class Search:
    """How far and how wide the controller looks."""

    horizon: int = 1
    robust: Robust = "mean"
    max_sequences: int = 5_000
    beam: int = 64

    def __post_init__(self) -> None:
        if self.horizon < 1 or self.beam < 1 or self.max_sequences < 1:
            raise ParameterError("horizon, beam and max_sequences must be at least 1")


@dataclass(frozen=True)
class Plan:
    """A decision: per first candidate its best sequence's cost and status, and the choice."""

    first: IntArray  # the candidates that may be chosen now
    cost: FloatArray  # inf where pruned
    status: IntArray  # index into STATUSES, _PRUNED where pruned
    choice: int  # a candidate index
    sequence: tuple[int, ...]
    reason: str


class Controller:
    """Chooses candidates for a person's parameter sets (the first is the best fit)."""

    def __init__(
        self,
        problem: ControlProblem,
        lookahead: Lookahead,
        thetas: FloatArray,
        search: Search | None = None,
    ) -> None:
        self.problem = problem
        self.lookahead = lookahead
        self.thetas = np.atleast_2d(np.asarray(thetas, dtype=np.float64))
        self.search = search or Search()
        self.weights = problem.weights(self.search.horizon)

    def evaluate(
        self,
        states: Sequence[ModelState],
        sequences: IntArray,
        finished: Mapping[str, float] | None,
        tree: PrefixTree | None = None,
    ) -> tuple[FloatArray, IntArray]:
        """Cost (N,) and status (N,) of candidate sequences (N, k) over every parameter set
        (`tree`: theirs, when known)."""
        tree = tree or PrefixTree.of(sequences)
        levels = [
            self.lookahead.level(k, sequences[first], finished)
            for k, first in enumerate(tree.representative)
        ]
        weights = self.weights[: sequences.shape[1]]
        model = self.problem.model
        costs, statuses = [], []
        for theta, state in zip(self.thetas, states, strict=True):
            values = predict(model, theta, state, levels, tree)
            actions = decide(model, theta[None, :], values[None])[2][0]
            costs.append(self.problem.cost(values, weights))
            statuses.append(self.problem.status(actions))
        if len(costs) == 1:
            return costs[0], statuses[0]
        cost = np.max(costs, axis=0) if self.search.robust == "worst" else np.mean(costs, axis=0)
        return cost, np.max(statuses, axis=0)

    def plan(
        self,
        states: Sequence[ModelState],
        finished: Mapping[str, float] | None,
        reward_allowed: bool,
    ) -> Plan:
        """The decision now: the best candidate sequence's first candidate."""
        first = self.problem.allowed(reward_allowed)
        everything = np.arange(len(self.problem.candidates))
        horizon = self.search.horizon
        tree = None
        if len(first) * len(everything) ** (horizon - 1) <= self.search.max_sequences:
            sequences, tree = self._every_sequence(reward_allowed)
        else:
            sequences = self._beam(states, finished, first, everything)
        cost, status = self.evaluate(states, sequences, finished, tree)
        return self._summarize(first, sequences, cost, status)

    @functools.cache  # noqa: B019 -- one controller per session, a few keys
    def _every_sequence(self, reward_allowed: bool) -> tuple[IntArray, PrefixTree]:
        first = self.problem.allowed(reward_allowed)
        levels = [first] + [np.arange(len(self.problem.candidates))] * (self.search.horizon - 1)
        sequences = np.array(list(itertools.product(*levels)), dtype=np.int64)
        return sequences, PrefixTree.of(sequences)

    def _beam(
        self,
        states: Sequence[ModelState],
        finished: Mapping[str, float] | None,
        first: IntArray,
        everything: IntArray,
    ) -> IntArray:
        """The sequences of the last level of a beam search (the last level unpruned)."""
        sequences = first[:, None]
        for _ in range(self.search.horizon - 1):
            cost, status = self.evaluate(states, sequences, finished)
            keep = np.lexsort((np.arange(len(cost)), cost, status))[: self.search.beam]
            kept = sequences[np.sort(keep)]
            sequences = np.column_stack(
                [np.repeat(kept, len(everything), axis=0), np.tile(everything, len(kept))]
            )
        return sequences

    def _summarize(
        self, first: IntArray, sequences: IntArray, cost: FloatArray, status: IntArray
    ) -> Plan:
        if sequences.shape[1] == 1:  # one decision: the sequences are the candidates
            index, reason = choose(cost, status)
            choice = int(first[index])
            return Plan(first, cost, status, choice, (choice,), reason)
        # Per first candidate its best sequence: lowest status, then cost, then order.
        order = np.lexsort((np.arange(len(cost)), cost, status, sequences[:, 0]))
        heads, at = np.unique(sequences[order, 0], return_index=True)
        best = order[at]
        best_cost = np.full(len(first), np.inf)
        best_status = np.full(len(first), _PRUNED)
        position = np.searchsorted(first, heads)
        best_cost[position], best_status[position] = cost[best], status[best]
        index, reason = choose(best_cost, best_status)
        winner = best[np.searchsorted(heads, first[index])]
        sequence = tuple(int(c) for c in sequences[winner])
        return Plan(first, best_cost, best_status, int(first[index]), sequence, reason)


class Estimate:
    """The controller's estimate of the person's state, one per parameter set.

    Stepped with the inputs of every data point of the session; set to the person's answers
    as the model file's ``control.resets`` declares.
    """

    def __init__(
        self,
        problem: ControlProblem,
        thetas: FloatArray,
        normalization: Mapping[str, float],
        initial: FloatArray | None = None,
    ) -> None:
        self.problem = problem
        self.thetas = np.atleast_2d(thetas)
        model = problem.model
        self.states = [ModelState.start(model, normalization, initial) for _ in self.thetas]
        self.seen = 0
        self.last_reset: tuple[int, float] | None = None
        self.resets = 0

    def catch_up(self, rows: Sequence[Mapping[str, object]]) -> None:
        """Take in the rows written since the last call."""
        for row in rows[self.seen :]:
            self._observe(row)
        self.seen = len(rows)

    def _observe(self, row: Mapping[str, object]) -> None:
        if row["kind"] not in DATA_POINT_KINDS:
            return  # help and quit rows: no model step
        model = self.problem.model
        inputs = np.array([[_number(row.get(i, 0.0)) for i in model.inputs.ids]])
        for b, (theta, state) in enumerate(zip(self.thetas, self.states, strict=True)):
            x = simulate(model, theta, inputs, from_state=state).values[0, 0, -1]
            self.states[b] = state.after(model, inputs, x)
        answers = {
            i: _number(row[i]) for i in model.measured_ids if i in row and row[i] is not None
        }
        answers = {i: v for i, v in answers.items() if not np.isnan(v)}
        episode, time = int(_number(row["episode"])), _number(row["time"])
        if answers and self._due(str(row["kind"]), episode, time):
            values = {**answers, **self.problem.resets.hidden}
            self.states = [s.with_values(model, values) for s in self.states]
            self.last_reset = (episode, time)
            self.resets += 1

    def _due(self, kind: str, episode: int, time: float) -> bool:
        resets = self.problem.resets
        if kind not in resets.at:
            return False
        if self.last_reset is None:
            return True
        last_episode, last_time = self.last_reset
        by_count = resets.every_episodes is not None and (
            episode - last_episode >= resets.every_episodes
        )
        return by_count or (
            resets.every_seconds is not None and time - last_time > resets.every_seconds
        )


def _number(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return float("nan")


class ModelBasedPolicy(ClosedLoopPolicy):
    """The model-based controller as a robot's policy."""

    def __init__(self, controller: Controller, estimate: Estimate, limits: SessionLimits) -> None:
        super().__init__(controller.problem, limits)
        self.controller = controller
        self.estimate = estimate

    def decide(
        self, view: SessionView, finished: Mapping[str, float] | None, reward_allowed: bool
    ) -> DecisionRecord:
        self.estimate.catch_up(view.rows)
        plan = self.controller.plan(self.estimate.states, finished, reward_allowed)
        status = [STATUSES[s] if s < _PRUNED else "pruned" for s in plan.status]
        first, cost = plan.first.tolist(), plan.cost.tolist()
        return self.make_record(view, first, plan.choice, plan.reason, cost, status)
