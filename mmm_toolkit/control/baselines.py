"""Baselines with the controllers' interface: the authors' rule-based robot, uniform random,
one fixed candidate, and the training protocol (its plan as an open-loop policy).

The rule-based robot's constants are data (a policy file of the context, e.g.
``contexts/chess/data/control_session.yaml``): the difficulty order, the seconds per level
(the level of a new episode is the one of the session time at its start), the session length
and the reward probability per episode (a seeded draw at every episode's end).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from mmm_toolkit.control.policies import (
    ClosedLoopPolicy,
    DecisionRecord,
    PlanPolicy,
    SessionLimits,
    SessionView,
)
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.session_file import RuleBasedRobot
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.protocol import Protocol, expand_session


class RuleBasedPolicy(ClosedLoopPolicy):
    """The authors' rule-based robot."""

    def __init__(
        self,
        problem: ControlProblem,
        limits: SessionLimits,
        rule: RuleBasedRobot,
        rng: np.random.Generator,
    ) -> None:
        super().__init__(problem, limits)
        levels = set(problem.candidates[:, problem.difficulty].tolist())
        unknown = sorted(set(rule.difficulty_order) - levels)
        if unknown:
            raise ParameterError(
                f"the rule-based robot's levels {unknown} are not control candidates"
            )
        self.rule = rule
        self.rng = rng

    def level(self, time: float) -> int:
        order = self.rule.difficulty_order
        return order[int(time // self.rule.seconds_per_level) % len(order)]

    def difficulty(self, view: SessionView, candidate: int) -> int:
        return self.level(view.time)

    def decide(
        self, view: SessionView, finished: Mapping[str, float] | None, reward_allowed: bool
    ) -> DecisionRecord:
        problem = self.problem
        # One draw per decision, also where no reward may be given: the stream stays aligned.
        lucky = bool(self.rng.random() < self.rule.reward_probability)
        allowed = problem.allowed(reward_allowed)
        chosen = problem.candidates[allowed]
        match = chosen[:, problem.difficulty] == self.level(view.time)
        if problem.reward >= 0:
            match &= chosen[:, problem.reward] == float(lucky and reward_allowed)
        choice = int(allowed[np.flatnonzero(match)[0]])
        reason = (
            f"level of the session time {view.time:.0f} s; reward draw {'won' if lucky else 'lost'}"
        )
        return self.make_record(view, [choice], choice, reason)


class RandomPolicy(ClosedLoopPolicy):
    """Uniformly random among the candidates that may be chosen (seeded)."""

    def __init__(
        self, problem: ControlProblem, limits: SessionLimits, rng: np.random.Generator
    ) -> None:
        super().__init__(problem, limits)
        self.rng = rng

    def decide(
        self, view: SessionView, finished: Mapping[str, float] | None, reward_allowed: bool
    ) -> DecisionRecord:
        allowed = self.problem.allowed(reward_allowed)
        choice = int(allowed[self.rng.integers(len(allowed))])
        return self.make_record(view, [choice], choice, "uniformly random")


class FixedPolicy(ClosedLoopPolicy):
    """One candidate at every decision (its difficulty unrewarded where no reward may be given):
    the fixed policies among which the best in hindsight is an evaluation's oracle."""

    def __init__(self, problem: ControlProblem, limits: SessionLimits, candidate: int) -> None:
        super().__init__(problem, limits)
        if not 0 <= candidate < len(problem.candidates):
            raise ParameterError(
                f"candidate {candidate} is not one of the {len(problem.candidates)} candidates"
            )
        self.candidate = candidate

    def decide(
        self, view: SessionView, finished: Mapping[str, float] | None, reward_allowed: bool
    ) -> DecisionRecord:
        problem = self.problem
        allowed = problem.allowed(reward_allowed)
        wanted = problem.candidates[self.candidate, problem.difficulty]
        same = allowed[problem.candidates[allowed, problem.difficulty] == wanted]
        choice = self.candidate if self.candidate in allowed else int(same[0])
        return self.make_record(view, [choice], choice, f"fixed policy {self.candidate}")


def protocol_policy(protocol: Protocol, session: int, rng: np.random.Generator) -> PlanPolicy:
    """The plan of one of the protocol's sessions, as an open-loop policy."""
    return PlanPolicy(expand_session(protocol, session, rng))
