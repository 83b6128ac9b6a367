"""The policy interface: what a robot decides in a session, and the protocol as a policy.

A policy chooses, episode by episode, the control inputs of the session: the next episode
(its difficulty) and whether the finished one is rewarded. An open-loop policy follows a plan
made before the session (:class:`PlanPolicy`, the protocol's); a closed-loop one (the
controllers) decides from what the session has shown so far (:class:`SessionView`).
"""

from __future__ import annotations

import math
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.protocol import Episode, SessionPlan

#: At an episode's end, before its end point: (the end point's inputs without the reward,
#: whether a reward may be given) -> give one. Never True when it may not.
RewardDecision = Callable[[Mapping[str, float], bool], bool]


@dataclass(frozen=True)
class SessionView:
    """What a policy sees of a session so far.

    rows: every tidy row written so far, in order (data points with their inputs and answers,
    help and quit rows); episodes: every episode begun; clock: the session time (s) of the
    latest data point. The view follows the session as it goes on.
    """

    session: int
    rows: Sequence[Mapping[str, Any]]
    episodes: Sequence[Episode]
    clock: Callable[[], float]

    @property
    def time(self) -> float:
        return self.clock()


class Policy(typing.Protocol):
    """A robot's decisions in a session."""

    def next_episode(self, view: SessionView) -> Episode | None:
        """The next episode (index ``len(view.episodes)``), or None: the session ends."""
        ...

    def reward_decision(self, view: SessionView) -> RewardDecision | None:
        """How the episode being played is rewarded; None: as its ``Episode.rewarded`` says."""
        ...


class PlanPolicy:
    """The open-loop policy of a session plan: its episodes in order, their planned rewards."""

    def __init__(self, plan: SessionPlan) -> None:
        self.plan = plan

    def next_episode(self, view: SessionView) -> Episode | None:
        played = len(view.episodes)
        return self.plan.episodes[played] if played < len(self.plan.episodes) else None

    def reward_decision(self, view: SessionView) -> RewardDecision | None:
        return None


# --- closed-loop policies ------------------------------------------------------------------------


@dataclass(frozen=True)
class SessionLimits:
    """When a closed-loop session ends: no new episode after these (None: no limit)."""

    max_seconds: float | None = None
    max_episodes: int | None = None

    def reached(self, view: SessionView) -> bool:
        late = self.max_seconds is not None and view.time >= self.max_seconds
        return late or (self.max_episodes is not None and len(view.episodes) >= self.max_episodes)


@dataclass(frozen=True)
class DecisionRecord:
    """One decision: the candidates weighed (index, predicted cost, status), the choice, why.

    ``episode`` is the finished episode (-1 before the first); cost NaN and status "" where
    the policy does not predict (baselines) or the search pruned the candidate.
    """

    number: int
    time: float
    episode: int
    candidates: tuple[int, ...]
    cost: tuple[float, ...]
    status: tuple[str, ...]
    choice: int
    reason: str


class ClosedLoopPolicy:
    """A policy that decides at the end of every episode: its reward and the next episode.

    The decision is one candidate of the control problem (see
    :class:`~mmm_toolkit.control.problem.ControlProblem`): its reward input rewards the
    finished episode, its difficulty input is the next episode's difficulty. The first
    episode of a session, and one after an episode without an end point, is decided when it
    begins, without a reward. Subclasses implement :meth:`decide`.
    """

    def __init__(self, problem: ControlProblem, limits: SessionLimits) -> None:
        if problem.difficulty < 0:
            raise ParameterError(
                "a closed-loop policy needs control.episode.difficulty: the candidate input "
                "that sets the next episode's difficulty"
            )
        self.problem = problem
        self.limits = limits
        self.decisions: list[DecisionRecord] = []
        self._pending: int | None = None
        self._view: SessionView | None = None

    def decide(
        self, view: SessionView, finished: Mapping[str, float] | None, reward_allowed: bool
    ) -> DecisionRecord:
        """Choose a candidate; finished: the end inputs of the episode just finished."""
        raise NotImplementedError

    def difficulty(self, view: SessionView, candidate: int) -> int:
        """The next episode's difficulty once the decision `candidate` is taken."""
        return int(self.problem.candidates[candidate, self.problem.difficulty])

    def next_episode(self, view: SessionView) -> Episode | None:
        if self.limits.reached(view):
            return None
        if self._pending is None:
            self._pending = self._record(self.decide(view, None, False))
        index = len(view.episodes)
        episode = Episode(index, index, self.difficulty(view, self._pending), False)
        self._pending = None
        return episode

    def reward_decision(self, view: SessionView) -> RewardDecision | None:
        self._view = view
        return self._reward

    def _reward(self, inputs: Mapping[str, float], allowed: bool) -> bool:
        assert self._view is not None
        self._pending = self._record(self.decide(self._view, inputs, allowed))
        problem = self.problem
        return (
            allowed
            and problem.reward >= 0
            and bool(problem.candidates[self._pending, problem.reward])
        )

    def _record(self, record: DecisionRecord) -> int:
        self.decisions.append(record)
        return record.choice

    def make_record(
        self,
        view: SessionView,
        candidates: Sequence[int],
        choice: int,
        reason: str,
        cost: Sequence[float] | None = None,
        status: Sequence[str] | None = None,
    ) -> DecisionRecord:
        """A record of a decision taken now (cost NaN and status "" when not predicted)."""
        return DecisionRecord(
            len(self.decisions),
            view.time,
            len(view.episodes) - 1,
            tuple(int(c) for c in candidates),
            tuple(float(c) for c in cost) if cost is not None else (math.nan,) * len(candidates),
            tuple(status) if status is not None else ("",) * len(candidates),
            int(choice),
            reason,
        )
