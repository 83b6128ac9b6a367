"""A policy with a robot: the robot says what the policy decides and gives its rewards.

The adapters (:mod:`mmm_toolkit.control.robots`) never raise: a robot that fails is logged by
its adapter and the session goes on.
"""

from __future__ import annotations

from collections.abc import Mapping

from mmm_toolkit.control.policies import Policy, RewardDecision, SessionView
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.robots import Robot
from mmm_toolkit.protocol import Episode


class RobotPolicy:
    """`policy`, with the robot announcing each episode and animating each reward."""

    def __init__(self, policy: Policy, problem: ControlProblem, robot: Robot) -> None:
        self.policy = policy
        self.problem = problem
        self.robot = robot

    @property
    def decisions(self) -> object:
        return getattr(self.policy, "decisions", [])

    def next_episode(self, view: SessionView) -> Episode | None:
        episode = self.policy.next_episode(view)
        if episode is None:
            self.robot.say("That was the last one. Thank you!")
        else:
            self.robot.say(f"Next: number {episode.index + 1}, level {episode.difficulty}.")
        return episode

    def reward_decision(self, view: SessionView) -> RewardDecision | None:
        decide = self.policy.reward_decision(view)

        def rewarded(inputs: Mapping[str, float], allowed: bool) -> bool:
            given = decide(inputs, allowed) if decide is not None else False
            if given:
                self.robot.reward()
            return given

        return rewarded
