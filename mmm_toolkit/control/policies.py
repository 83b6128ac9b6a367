"""The policy interface: what a robot decides in a session, and the protocol as a policy.

A policy chooses, episode by episode, the control inputs of the session: the next episode
(its difficulty) and whether the finished one is rewarded. An open-loop policy follows a plan
made before the session (:class:`PlanPolicy`, the protocol's); a closed-loop one (the
controllers) decides from what the session has shown so far (:class:`SessionView`).
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from mmm_toolkit.protocol import Episode, SessionPlan

#: At an episode's end, before its end point: (the end point's inputs without the reward,
#: whether a reward may be given) -> give one. Never True when it may not.
RewardDecision = Callable[[Mapping[str, float], bool], bool]


@dataclass(frozen=True)
class SessionView:
    """What a policy sees of a session so far.

    rows: every tidy row written so far, in order (data points with their inputs and answers,
    help and quit rows); episodes: every episode begun; time: the session time (s) of the
    latest data point.
    """

    session: int
    rows: Sequence[Mapping[str, Any]]
    episodes: Sequence[Episode]
    time: float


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
