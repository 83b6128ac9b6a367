"""A declared environment playing episodes with a simulated participant.

An episode has one stretch per data point the protocol gives it (``mid``, then ``end``). At the
start of a stretch the environment reads the participant's true states (as of their latest data
point, clipped to [-1, 1]; 0 for a state the model lacks) and evaluates every distribution's
parameters there, with the episode's difficulty and reward inputs (the reward is 0 until the
end point). The stretch lasts a ``duration`` draw; each input takes its draw, rounded for an
integer or boolean input, summed since the episode began when it ``accumulate``s over the
``episode``, clipped to its declared range. All uniforms of an episode are drawn when it starts.

A ``skip`` at the mid point ends the episode: its end point follows at once with the inputs as
they are and the ``skipped`` input 1. A reward is decided before the end point (by the robot,
or as the protocol planned it) and never given to a skipped episode. A ``quit`` ends the
episode with nothing more reported. Help requests are recorded by the participant; the
declared environment does not change the episode for them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mmm_toolkit.control.policies import RewardDecision
from mmm_toolkit.environment.distributions import draw
from mmm_toolkit.environment.spec import Accumulate, DeclaredEnvironment, EpisodeModel
from mmm_toolkit.participants import EVENT_SKIP, EpisodeOutcome, Point, Respondent
from mmm_toolkit.protocol import Episode, PointKind, SessionPlan
from mmm_toolkit.spec.model import ModelSpec, VariableType


@dataclass(frozen=True)
class InputShape:
    """How a drawn value becomes an input's value: rounded or not, clipped to its range."""

    whole: bool
    low: float
    high: float

    def rounded(self, value: float) -> float:
        return float(math.floor(value + 0.5)) if self.whole else value

    def clipped(self, value: float) -> float:
        return min(max(value, self.low), self.high)


def input_shapes(spec: ModelSpec, episode: EpisodeModel) -> dict[str, InputShape]:
    """The shape of every input the episode draws, from its declared type and range."""
    shapes = {}
    for input_id in episode.inputs:
        variable = spec.variables[input_id]
        low, high = variable.range or (None, None)
        shapes[input_id] = InputShape(
            variable.type is not VariableType.CONTINUOUS,
            -math.inf if low is None else low,
            math.inf if high is None else high,
        )
    return shapes


def point_kinds(plan: SessionPlan) -> list[PointKind]:
    """The data points of an episode of `plan`, in order."""
    kinds: list[PointKind] = []
    if plan.data_points.mid:
        kinds.append("mid")
    if plan.data_points.end:
        kinds.append("end")
    return kinds


def clipped_states(state: Mapping[str, float]) -> dict[str, float]:
    """The true states as the performance model reads them: clipped to [-1, 1]."""
    return {key: min(max(value, -1.0), 1.0) for key, value in state.items()}


class EpisodeInputs:
    """The inputs of one episode in play: drawn stretch by stretch, accumulated, reported."""

    def __init__(
        self, model: EpisodeModel, shapes: Mapping[str, InputShape], episode: Episode
    ) -> None:
        self.model = model
        self.shapes = shapes
        self.episode = episode
        self.values = dict.fromkeys(model.inputs, 0.0)
        self.elapsed = 0.0

    def controls(self, rewarded: bool = False) -> dict[str, float]:
        """The episode's control inputs by id (the reward 0 until the end point)."""
        values = {}
        if self.model.difficulty:
            values[self.model.difficulty] = float(self.episode.difficulty)
        if self.model.reward:
            values[self.model.reward] = float(rewarded)
        return values

    def stretch(self, uniforms: np.ndarray, state: Mapping[str, float]) -> None:
        """Draw one stretch: its duration, then every input, from the uniforms given."""
        x = {**clipped_states(state), **self.controls()}
        self.elapsed += max(draw(self.model.duration, float(uniforms[0]), x), 0.0)
        for u, (input_id, distribution) in zip(
            uniforms[1:], self.model.inputs.items(), strict=True
        ):
            value = self.shapes[input_id].rounded(draw(distribution, float(u), x))
            cumulative = distribution.accumulate is Accumulate.EPISODE
            self.values[input_id] = self.values[input_id] + value if cumulative else value

    def report(self, *, rewarded: bool = False, skipped: bool = False) -> dict[str, float]:
        """The inputs of a data point now, by id."""
        inputs = {i: self.shapes[i].clipped(v) for i, v in self.values.items()}
        inputs.update(self.controls(rewarded))
        if self.model.skipped:
            inputs[self.model.skipped] = float(skipped)
        if self.model.elapsed:
            inputs[self.model.elapsed] = self.elapsed
        return inputs


class DeclaredPlayer:
    """A declared environment as a (closed-loop) :class:`~mmm_toolkit.participants.Environment`."""

    def __init__(self, spec: ModelSpec, environment: DeclaredEnvironment) -> None:
        self.model = environment.episode
        self.shapes = input_shapes(spec, self.model)

    def play_episode(
        self,
        plan: SessionPlan,
        episode: Episode,
        respondent: Respondent,
        rng: np.random.Generator,
        reward: RewardDecision | None = None,
    ) -> EpisodeOutcome:
        kinds = point_kinds(plan)
        uniforms = rng.uniform(size=(len(kinds), 1 + len(self.model.inputs)))
        inputs = EpisodeInputs(self.model, self.shapes, episode)
        for kind, row in zip(kinds, uniforms, strict=True):
            inputs.stretch(row, respondent.state)
            if kind == "end":
                rewarded = _rewarded(inputs, episode, reward, skipped=False)
                respondent.observe(Point("end", inputs.elapsed, inputs.report(rewarded=rewarded)))
                return EpisodeOutcome(rewarded=rewarded)
            response = respondent.observe(Point(kind, inputs.elapsed, inputs.report()))
            if respondent.finished:
                return EpisodeOutcome()
            if EVENT_SKIP in response.events:
                if "end" in kinds:
                    _rewarded(inputs, episode, reward, skipped=True)
                    end = inputs.report(skipped=True)
                    respondent.observe(Point("end", inputs.elapsed, end))
                return EpisodeOutcome(skipped=True)
        return EpisodeOutcome()


def _rewarded(
    inputs: EpisodeInputs, episode: Episode, reward: RewardDecision | None, *, skipped: bool
) -> bool:
    """Whether the finished episode is rewarded: the robot's decision or the plan's."""
    if reward is None:
        return episode.rewarded and not skipped
    return reward(inputs.report(skipped=skipped), not skipped) and not skipped
