"""A controlled session with a simulated participant: the robot's policy against a ground truth.

The participant's initial state for the session comes from its own random stream (see
:func:`~mmm_toolkit.participants.with_session`), and the session's random streams are keyed by
the participant's seed and the session: every policy meets the same person in the same state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pandas as pd

from mmm_toolkit.control.policies import Policy
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.session import decision_table, true_cost
from mmm_toolkit.data.sessions import Scale
from mmm_toolkit.participants import (
    ClosedLoopEnvironment,
    GroundTruth,
    PlayedSession,
    play_with_policy,
    with_session,
)
from mmm_toolkit.protocol import Protocol
from mmm_toolkit.spec.model import ModelSpec


@dataclass(frozen=True)
class ControlledSession:
    """A played session, the policy's decisions and the true cost J of the truth's objective."""

    played: PlayedSession
    decisions: pd.DataFrame
    mean_true_cost: float
    initial_state: dict[str, float]

    def summary(self) -> dict[str, Any]:
        decisions = self.decisions
        return {
            **self.played.summary.as_dict(),
            "mean_true_cost": self.mean_true_cost,
            "decisions": int(decisions["decision"].nunique()) if len(decisions) else 0,
        }


def play_controlled(
    truth_spec: ModelSpec,
    truth: GroundTruth,
    policy: Policy,
    problem: ControlProblem,
    protocol: Protocol,
    environment: ClosedLoopEnvironment,
    scales: dict[str, Scale],
    *,
    session: int,
    participant: str,
    seed: int,
    label: str,
) -> ControlledSession:
    """Session `session` of the participant `truth` (seed `seed`) with a robot on `policy`.

    problem: the policy's control problem (its candidates name the decisions' columns); J is
    the objective of the truth's own model file on the true states.
    """
    truth = with_session(truth, session, seed)
    played = play_with_policy(
        truth,
        protocol,
        environment,
        scales,
        policy,
        session=session,
        participant=participant,
        seed=seed,
        label=label,
    )
    decisions = decision_table(problem, getattr(policy, "decisions", []))
    objective = ControlProblem.from_spec(truth_spec, truth.model)
    initial = dict(zip(truth.model.slots, truth.initial[session].tolist(), strict=True))
    return ControlledSession(played, decisions, true_cost(objective, played.true_states), initial)
