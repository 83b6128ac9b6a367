"""Session 3 of one simulated participant, once per arm: the controllers, the baseline, oracles.

Every arm meets the same person: the same ground truth, the same initial state and the same
random streams (keyed by the participant's seed and the session), so the arms differ only by
the robot's decisions. An arm's record: the true cost J, whether the person quit, the episodes
skipped, and the mean true value of every measured goal and emotion, clipped to [-1, 1] as the
answers are.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mmm_toolkit.api import LoadedModel
from mmm_toolkit.compile.model import CompiledModel
from mmm_toolkit.control.baselines import FixedPolicy
from mmm_toolkit.control.policies import Policy
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.session import (
    ControlSessionFile,
    Fit,
    PolicySettings,
    make_policy,
    write_outputs,
)
from mmm_toolkit.control.simulated import ControlledSession, play_controlled
from mmm_toolkit.data.sessions import Scale
from mmm_toolkit.participants import ClosedLoopEnvironment, GroundTruth
from mmm_toolkit.protocol import Protocol

#: The kinds of the measured variables an experiment reports.
REPORTED_KINDS = ("goal.", "emotion.")


def reported_variables(model: CompiledModel, kinds: tuple[str, ...] = REPORTED_KINDS) -> list[str]:
    """The measured variables of `kinds` (id prefixes; default goals and emotions), in order."""
    return [i for i in model.measured_ids if i.startswith(kinds)]


def arm_record(controlled: ControlledSession, variables: list[str]) -> dict[str, Any]:
    """J, quit, skips, episodes and the mean clipped true value of each reported variable."""
    played = controlled.played
    states = played.true_states
    means = {v: float(np.clip(states[v].to_numpy(float), -1, 1).mean()) for v in variables}
    return {
        "J": controlled.mean_true_cost,
        "quit": played.summary.ended_by == "quit",
        "skips": len(played.summary.skipped),
        "episodes": played.summary.episodes,
        "data_points": played.summary.data_points,
        "variables": means,
    }


@dataclass(frozen=True)
class SessionThree:
    """What the arms of one participant share."""

    loaded: LoadedModel
    truth: GroundTruth
    protocol: Protocol
    environment: ClosedLoopEnvironment
    scales: dict[str, Scale]
    session: ControlSessionFile
    participant: str
    seed: int

    def play(self, name: str, policy: Policy, problem: ControlProblem) -> ControlledSession:
        return play_controlled(
            self.loaded.spec,
            self.truth,
            policy,
            problem,
            self.protocol,
            self.environment,
            self.scales,
            session=self.session.session,
            participant=self.participant,
            seed=self.seed,
            label=f"experiment:{name}",
        )

    def policy(self, fit: Fit, settings: PolicySettings) -> tuple[Policy, ControlProblem]:
        return make_policy(self.loaded, fit, settings, self.session, self.protocol)

    def best_fixed(self) -> tuple[ControlledSession, dict[str, Any]]:
        """Every fixed candidate played; the one of lowest J, and every candidate's J."""
        problem = ControlProblem.from_spec(self.loaded.spec, self.truth.model)
        played = [
            self.play(f"fixed{c}", FixedPolicy(problem, self.session.limits, c), problem)
            for c in range(len(problem.candidates))
        ]
        costs = [p.mean_true_cost for p in played]
        best = int(np.nanargmin(costs))
        values = problem.candidates[best].tolist()
        return played[best], {
            "candidate": dict(zip(problem.candidate_ids, values, strict=True)),
            "J_per_candidate": costs,
        }


def write_arm(folder: Path, controlled: ControlledSession, meta: dict[str, Any]) -> None:
    """The arm's sessions.csv, true_states.csv, decisions.csv and control.yaml."""
    played = controlled.played
    meta = {**meta, "initial_state": controlled.initial_state, "summary": controlled.summary()}
    write_outputs(folder, played.sessions, played.true_states, controlled.decisions, meta)
