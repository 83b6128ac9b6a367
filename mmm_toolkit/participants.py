"""Simulated participants: a ground truth driven through a protocol by a context's environment.

A :class:`GroundTruth` is a compiled model with one full parameter vector, the normalization of
its inputs and an initial state per session. :func:`simulate_participant` plays every session of
a :class:`~mmm_toolkit.protocol.Protocol`: the context's :class:`Environment` plays each episode
and reports each data point's inputs to the participant (a :class:`Respondent`), whose true state
takes one model step per data point; the model's actions, as the protocol's ``events`` map them,
make the participant quit (the session ends), skip the episode or ask for help. Each data point
is answered by the :class:`AnswerModel`. The result is tidy session data (see
:mod:`mmm_toolkit.data.sessions`) and the true state at every data point.

Draw rule (:func:`draw_ground_truth`, constants in :class:`DrawRule`), seeded by the
participant's seed:

1. typical sessions: the environment plays every session of the protocol with a bystander whose
   state stays at the model's initial values and who never acts; their data points' inputs and
   their maxima (as normalization) are the screen's timelines;
2. candidates: every estimated parameter but the decision thresholds uniform within its bounds
   on its search scale (log10 or linear). A weight into a state with a self weight s in [0, 1)
   (a memory) has a long-run gain 1/(1 - s) (10 for s = 0.9), so its bounds are first shrunk
   towards the bound value nearest 0 by the factor (1 - s) ** gain_exponent;
   with the ``prior`` draw, every one with a prior in the model's ``priors:`` section is
   drawn from it instead (truncated to its bounds, not shrunk: the prior says what a
   participant is);
3. initial states: every measured state uniform in ``initial_range`` for each session; hidden
   states keep the model's initial value;
4. screen: a batch of candidates runs freely over the typical sessions from these initial
   states; a candidate is rejected when more than ``max_outside`` of its state values leave
   [-state_limit, state_limit] or a measured state's standard deviation is below ``min_std``
   (a nearly constant trajectory). The first accepted one of up to ``max_tries`` is kept;
5. thresholds: each estimated intention threshold is the q-quantile of the intention's value
   over the accepted free runs ((1 - q) for a ``<`` comparison), q uniform in
   ``threshold_quantiles``, moved ``warmup_margin`` beyond its values at each session's first
   ``warmup_points`` points, clipped to the bounds: actions are rare but possible, and not
   there from the start.

Normalization: by default (``data_maxima``) the participant is re-simulated with the maxima of
its own data (the study's rule, over every row with inputs) until they agree; every random
draw comes from a stream keyed by (seed, purpose, session, episode), so the repetitions differ
only where the normalization changes the course of the session.
"""

from __future__ import annotations

import inspect
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
import yaml

from mmm_toolkit.compile.model import CompiledModel, FloatArray
from mmm_toolkit.control.policies import PlanPolicy, Policy, RewardDecision, SessionView
from mmm_toolkit.data.sessions import (
    DEFAULT_SCALE,
    RAW_SUFFIX,
    REQUIRED_COLUMNS,
    Scale,
    write_sessions,
)
from mmm_toolkit.errors import ContextError, DataError, ParameterError
from mmm_toolkit.priors import ModelPriors
from mmm_toolkit.protocol import Episode, PointKind, Protocol, RowKind, SessionPlan, expand_session
from mmm_toolkit.simulate import ModelState, SimulationResult, participant_maxima, simulate
from mmm_toolkit.spec.model import ModelSpec

EVENT_QUIT, EVENT_SKIP, EVENT_HELP = "quit", "skip", "help"
NormalizationRule = Literal["data_maxima", "fixed"]
#: How step 2 draws a parameter that has a prior: from it, or uniform as the others.
ParameterDraw = Literal["prior", "uniform"]

# Purposes of the random streams: default_rng([seed, purpose, ...]).
_PARAMETERS, _SCREEN, _INITIAL, _PLAN, _EPISODE, _ANSWERS = 1, 2, 3, 4, 5, 6


def participant_seed(cohort_seed: int, number: int) -> int:
    """The seed of participant `number` (from 1) of a cohort; it alone reproduces them."""
    return int(np.random.SeedSequence([cohort_seed, number]).generate_state(1)[0])


def stream(seed: int, *keys: int) -> np.random.Generator:
    """An independent random stream for one purpose (and session, episode) of a participant."""
    return np.random.default_rng([seed, *keys])


# --- the interface between a participant and a context -------------------------------------------


@dataclass(frozen=True)
class Point:
    """A data point as the environment reports it."""

    kind: PointKind
    time: float  # seconds since the episode started, on the context's clock
    inputs: Mapping[str, float]  # input id -> real-life value (booleans 0/1)


@dataclass(frozen=True)
class Response:
    """The participant after a data point: true values of every slot and the events it caused."""

    state: Mapping[str, float]
    events: frozenset[str]


class Respondent(typing.Protocol):
    """The participant as an environment sees it."""

    @property
    def state(self) -> Mapping[str, float]:
        """True value of every model slot by id, as of the latest data point."""
        ...

    @property
    def finished(self) -> bool:
        """True once the participant quit: the environment must stop the episode."""
        ...

    def observe(self, point: Point) -> Response:
        """Take one model step with the point's inputs, answer its questionnaire."""
        ...


@dataclass(frozen=True)
class EpisodeOutcome:
    skipped: bool = False
    rewarded: bool = False  # a reward was given (never on a skipped episode)


class Environment(typing.Protocol):
    """A context's side of a simulated session (the chess context implements one)."""

    def play_episode(
        self,
        plan: SessionPlan,
        episode: Episode,
        respondent: Respondent,
        rng: np.random.Generator,
    ) -> EpisodeOutcome:
        """Play one episode: report its data points in time order, react to the events.

        After ``skip`` the episode ends with its end point; after ``quit`` (``respondent.
        finished``) nothing more is reported; after ``help`` the context gives its help.
        The episode is rewarded as ``episode.rewarded`` says, unless it is skipped.
        """
        ...


class ClosedLoopEnvironment(Environment, typing.Protocol):
    """An environment whose rewards a robot decides during the episode."""

    def play_episode(
        self,
        plan: SessionPlan,
        episode: Episode,
        respondent: Respondent,
        rng: np.random.Generator,
        reward: RewardDecision | None = None,
    ) -> EpisodeOutcome:
        """As :meth:`Environment.play_episode`; before the end point, `reward` (if given)
        decides whether the episode is rewarded; a skipped episode never is."""
        ...


def closed_loop(environment: Environment) -> ClosedLoopEnvironment:
    """The environment as a closed-loop one; ContextError if it cannot take reward decisions."""
    if "reward" not in inspect.signature(environment.play_episode).parameters:
        raise ContextError(
            f"the environment {type(environment).__name__} cannot let a robot decide rewards "
            "(its play_episode has no `reward` parameter)"
        )
    return typing.cast(ClosedLoopEnvironment, environment)


# --- answers -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AnswerModel:
    """Questionnaire answers from true values.

    An answer to a state with true value x is v = x + e, e ~ N(0, noise_sd) on the [-1, 1]
    scale, mapped to the item's answer scale (lo, hi), rounded to the nearest whole answer
    (halves up) and clipped to lo..hi; its mapped value is (v - lo) / (hi - lo) * 2 - 1. The
    default sd 0.1 is half an answer step on a 0..10 scale. Actions are answered as they are.
    """

    noise_sd: float = 0.1

    def __post_init__(self) -> None:
        if not self.noise_sd >= 0:
            raise ParameterError(f"the answer noise sd must be >= 0, got {self.noise_sd}")

    def raw(self, value: float, scale: Scale, rng: np.random.Generator) -> float:
        noisy = value + self.noise_sd * float(rng.standard_normal())
        return float(min(max(math.floor(scale.from_unit(noisy) + 0.5), scale.lo), scale.hi))

    def answer(self, value: float, scale: Scale, rng: np.random.Generator) -> tuple[float, float]:
        """(mapped to [-1, 1], raw answer on the scale)."""
        raw = self.raw(value, scale, rng)
        return scale.to_unit(raw), raw


def answer_scales(spec: ModelSpec, model: CompiledModel) -> dict[str, Scale]:
    """The answer scale of every measured state (0..10 where the model gives no question)."""
    scales = {}
    for variable_id in model.measured_ids:
        question = spec.variables[variable_id].question
        scales[variable_id] = Scale(*map(float, question.scale)) if question else DEFAULT_SCALE
    return scales


def unused_protocol_ids(protocol: Protocol, model: CompiledModel) -> list[str]:
    """Ids the protocol's events and questionnaires name that the model lacks (never used)."""
    rules = (protocol.events.quit, protocol.events.skip, protocol.events.help)
    named = [r.action for r in rules if r is not None]
    for questionnaire in protocol.questionnaires.values():
        if questionnaire.states != "measured":
            named += questionnaire.states
        named += questionnaire.actions
    known = set(model.slots) | set(model.decision.action_ids)
    return [i for i in dict.fromkeys(named) if i not in known]


# --- ground truths -------------------------------------------------------------------------------


@dataclass(frozen=True)
class GroundTruth:
    """What a simulated participant really is."""

    model: CompiledModel
    theta: FloatArray  # (P,) every parameter, natural scale, model.parameter_ids order
    normalization: dict[str, float]  # divisor per normalized input id
    initial: dict[int, FloatArray]  # session -> every slot's value before its first point

    def thresholds(self) -> dict[str, float]:
        """The estimated intention thresholds by id."""
        index = set(self.model.decision.threshold_param.tolist())
        return {
            self.model.parameters[i].id: float(self.theta[i])
            for i in self.model.estimated
            if i in index
        }

    def parameters(self) -> dict[str, float]:
        """The other estimated parameters by id (fixed ones are the model's)."""
        index = set(self.model.decision.threshold_param.tolist())
        return {
            self.model.parameters[i].id: float(self.theta[i])
            for i in self.model.estimated
            if i not in index
        }

    def initial_states(self) -> dict[int, dict[str, float]]:
        model = self.model
        return {
            session: {model.slots[s]: float(x[s]) for s in model.state_slots}
            for session, x in self.initial.items()
        }


@dataclass(frozen=True)
class DrawRule:
    """Constants of the draw rule of ground truths (the steps are in the module docstring)."""

    gain_exponent: float = 0.7
    state_limit: float = 1.5
    max_outside: float = 0.1
    min_std: float = 0.05
    threshold_quantiles: tuple[float, float] = (0.90, 0.99)
    initial_range: tuple[float, float] = (-0.5, 0.5)
    warmup_points: int = 2
    warmup_margin: float = 0.1
    batch: int = 64
    max_tries: int = 1024
    draw: ParameterDraw = "prior"

    def as_dict(self) -> dict[str, Any]:
        return {
            "draw": self.draw,
            "rule": (
                "estimated parameters uniform within their bounds on their search scale, "
                "weights into a state with self weight s shrunk by (1 - s) ** gain_exponent; "
                "with draw prior, those with a prior from it, truncated to their bounds; "
                "rejected when free runs over typical sessions leave "
                "[-state_limit, state_limit] on more than max_outside of the state values or "
                "a measured state has std < min_std (free runs from the initial states, "
                "measured ones uniform in initial_range); thresholds at a quantile q of the "
                "intention's free-run values, q uniform in threshold_quantiles, beyond its "
                "values at the first warmup_points points of each session by warmup_margin"
            ),
            "gain_exponent": self.gain_exponent,
            "state_limit": self.state_limit,
            "max_outside": self.max_outside,
            "min_std": self.min_std,
            "threshold_quantiles": list(self.threshold_quantiles),
            "initial_range": list(self.initial_range),
            "warmup_points": self.warmup_points,
            "warmup_margin": self.warmup_margin,
            "batch": self.batch,
            "max_tries": self.max_tries,
        }


@dataclass(frozen=True)
class DrawReport:
    """How a ground truth was drawn: tries, its screen values, its threshold quantiles."""

    tries: int
    fraction_outside: float
    min_std: float
    quantiles: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        return {
            "tries": self.tries,
            "fraction_outside": self.fraction_outside,
            "min_std": self.min_std,
            "threshold_quantiles": self.quantiles,
        }


def _memory_factors(model: CompiledModel, exponent: float) -> FloatArray:
    """Per parameter: (1 - s) ** exponent for a weight into a target with self weight s."""
    factors = np.ones(len(model.parameters))
    cog, links = model.cognition, model.linkages
    for t in range(len(cog.targets)):
        own = int(cog.self_param[t])
        s = float(model.nominal[own]) if own >= 0 else 0.0
        if not 0.0 <= s < 1.0:
            continue
        for link in range(int(cog.link_start[t]), int(cog.link_start[t + 1])):
            pieces = links.piece_param[links.piece_start[link] : links.piece_start[link + 1]]
            factors[pieces] = (1.0 - s) ** exponent
    return factors


def _draw_box(model: CompiledModel, rule: DrawRule) -> tuple[FloatArray, FloatArray]:
    """Search-scale bounds of the estimated parameters, memory-shrunk (thresholds: nominal)."""
    lower, upper = model.bounds()
    thresholds = np.isin(model.estimated, model.decision.threshold_param)
    nominal = model.nominal[model.estimated]
    lower = np.where(thresholds, nominal, lower)
    upper = np.where(thresholds, nominal, upper)
    unbounded = [
        model.parameters[i].id
        for i, lo, hi in zip(model.estimated, lower, upper, strict=True)
        if not (math.isfinite(lo) and math.isfinite(hi))
    ]
    if unbounded:
        raise ParameterError(
            "simulated participants need finite bounds on every estimated parameter; "
            f"give bounds to: {', '.join(unbounded)}"
        )
    factor = _memory_factors(model, rule.gain_exponent)[model.estimated]
    anchor = np.clip(0.0, lower, upper)
    lower, upper = anchor + (lower - anchor) * factor, anchor + (upper - anchor) * factor
    return model.to_search_scale(lower), model.to_search_scale(upper)


def draw_candidates(
    model: CompiledModel, rule: DrawRule, rng: np.random.Generator, count: int
) -> FloatArray:
    """`count` full parameter vectors (count, P) by step 2 of the draw rule."""
    low, high = _draw_box(model, rule)
    free = model.from_search_scale(rng.uniform(low, high, size=(count, len(low))))
    theta = model.with_estimated(free)
    if rule.draw == "prior":
        ModelPriors.of(model).draw(theta, rng, skip=model.decision.threshold_param)
    return theta


def _screen(
    model: CompiledModel, result: SimulationResult, rule: DrawRule
) -> tuple[FloatArray, FloatArray]:
    """Per candidate: the share of state values outside the limit, the least measured std."""
    states = result.values[..., model.state_slots]  # (B, R, S, n_states)
    outside = np.mean(np.abs(states) > rule.state_limit, axis=(1, 2, 3))
    measured = result.values[..., model.measured_slots]
    if not measured.shape[-1]:
        return outside, np.full(len(outside), np.inf)
    return outside, measured.std(axis=2).min(axis=(1, 2))


def _set_thresholds(
    model: CompiledModel,
    theta: FloatArray,
    intention_values: FloatArray,
    rule: DrawRule,
    rng: np.random.Generator,
) -> dict[str, float]:
    """Step 4 in place on `theta` from the free runs' values (R, S, I); returns each q."""
    table = model.decision
    estimated = set(model.estimated.tolist())
    quantiles = {}
    for i, intention_id in enumerate(table.intention_ids):
        index = int(table.threshold_param[i])
        if index not in estimated:
            continue
        q = float(rng.uniform(*rule.threshold_quantiles))
        sign = float(table.sign[i])
        values = intention_values[..., i]
        level = float(np.quantile(values, q if sign > 0 else 1.0 - q))
        # Clear of the values at the sessions' first points: a person whose initial state acts
        # at once makes sessions of one episode. The margin covers the difference between the
        # free run and the real one (other inputs, other normalization).
        opening = values[:, : rule.warmup_points]
        if sign > 0:
            value = max(level, float(opening.max()) + rule.warmup_margin)
        else:
            value = min(level, float(opening.min()) - rule.warmup_margin)
        info = model.parameters[index]
        theta[index] = min(max(value, info.lower), info.upper)
        quantiles[intention_id] = q
    return quantiles


class _Bystander:
    """A respondent whose state never changes and who never acts: for the typical sessions."""

    def __init__(self, state: Mapping[str, float]) -> None:
        self._state = dict(state)
        self.points: list[Point] = []

    @property
    def state(self) -> Mapping[str, float]:
        return self._state

    @property
    def finished(self) -> bool:
        return False

    def observe(self, point: Point) -> Response:
        self.points.append(point)
        return Response(self._state, frozenset())


def input_vector(model: CompiledModel, inputs: Mapping[str, float]) -> FloatArray:
    """One point's inputs in the model's column order."""
    missing = [i for i in model.inputs.ids if i not in inputs]
    if missing:
        raise ContextError(f"the environment gives no value for input(s) {', '.join(missing)}")
    return np.array([float(inputs[i]) for i in model.inputs.ids])


def typical_sessions(
    model: CompiledModel, protocol: Protocol, environment: Environment, seed: int
) -> FloatArray:
    """Inputs (R, S, n_inputs) of every session played by a bystander (step 1).

    Sessions are cut to the length of the shortest, so that they run as one batch.
    """
    state = dict(zip(model.slots, model.initial_x.tolist(), strict=True))
    sessions = []
    for spec in protocol.sessions:
        plan = expand_session(protocol, spec.session, stream(seed, _SCREEN, 0, spec.session))
        bystander = _Bystander(state)
        for episode in plan.episodes:
            rng = stream(seed, _SCREEN, 1, spec.session, episode.index)
            environment.play_episode(plan, episode, bystander, rng)
        sessions.append([input_vector(model, p.inputs) for p in bystander.points])
    length = min(len(points) for points in sessions)
    if length == 0:
        raise ContextError("the environment reported no data point in a whole session")
    return np.array([points[:length] for points in sessions])


def draw_ground_truth(
    model: CompiledModel,
    protocol: Protocol,
    environment: Environment,
    seed: int,
    rule: DrawRule | None = None,
) -> tuple[GroundTruth, DrawReport]:
    """A ground truth by the draw rule of the module docstring, and how it was drawn."""
    rule = rule or DrawRule()
    inputs = typical_sessions(model, protocol, environment, seed)
    normalization = participant_maxima(model, inputs)
    initial = _initial_states(model, protocol, rule, stream(seed, _INITIAL))
    start = np.array([initial[spec.session] for spec in protocol.sessions])
    rng = stream(seed, _PARAMETERS)
    for first in range(0, rule.max_tries, rule.batch):
        candidates = draw_candidates(model, rule, rng, min(rule.batch, rule.max_tries - first))
        result = simulate(model, candidates, inputs, initial=start, normalization=normalization)
        outside, spread = _screen(model, result, rule)
        accepted = np.flatnonzero((outside <= rule.max_outside) & (spread >= rule.min_std))
        if accepted.size:
            k = int(accepted[0])
            theta = candidates[k].copy()
            quantiles = _set_thresholds(model, theta, result.intention_values[k], rule, rng)
            report = DrawReport(first + k + 1, float(outside[k]), float(spread[k]), quantiles)
            return GroundTruth(model, theta, normalization, initial), report
    # A fixed value that is not finite makes every run NaN: name it, not the draw rule.
    not_finite = [
        f"'{p.id}' = {v}"
        for p, v in zip(model.parameters, model.nominal, strict=True)
        if not (p.estimate or np.isfinite(v))
    ] + [
        f"the initial value of '{s}' = {v}"
        for s, v in zip(model.slots, model.initial_x, strict=True)
        if not np.isfinite(v)
    ]
    reason = (
        f"{not_finite[0]} is not a finite number; correct it in the model"
        if not_finite
        else "loosen the draw rule or narrow the bounds"
    )
    raise ParameterError(
        f"no parameter draw of model '{model.name}' passed the screen in {rule.max_tries} "
        f"tries; {reason}"
    )


def _initial_states(
    model: CompiledModel, protocol: Protocol, rule: DrawRule, rng: np.random.Generator
) -> dict[int, FloatArray]:
    return {spec.session: _initial_state(model, rule, rng) for spec in protocol.sessions}


def _initial_state(model: CompiledModel, rule: DrawRule, rng: np.random.Generator) -> FloatArray:
    """Step 3 of the draw rule for one session."""
    x = model.initial_x.copy()
    x[model.measured_slots] = rng.uniform(*rule.initial_range, size=len(model.measured_slots))
    return x


def with_session(
    truth: GroundTruth, session: int, seed: int, rule: DrawRule | None = None
) -> GroundTruth:
    """The truth with an initial state for a further `session` (e.g. a controlled one).

    Drawn by step 3 of the draw rule from its own stream (seed, session), so it is the same
    whatever the robot does; a session the truth has keeps its state.
    """
    if session in truth.initial:
        return truth
    rng = stream(seed, _INITIAL, session)
    state = _initial_state(truth.model, rule or DrawRule(), rng)
    return replace(truth, initial={**truth.initial, session: state})


# --- playing a session ---------------------------------------------------------------------------


@dataclass
class SessionSummary:
    session: int
    episodes: int = 0
    data_points: int = 0
    ended_by: str = "plan"  # "plan" (the policy ended it: all episodes played) or "quit"
    skipped: list[int] = field(default_factory=list)
    rewarded: list[int] = field(default_factory=list)
    help_requests: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {
            "session": self.session,
            "episodes": self.episodes,
            "data_points": self.data_points,
            "ended_by": self.ended_by,
            "skipped": self.skipped,
            "rewarded": self.rewarded,
            "help_requests": self.help_requests,
        }


@dataclass(frozen=True)
class _Context:
    """What every session of one participant shares."""

    truth: GroundTruth
    protocol: Protocol
    scales: Mapping[str, Scale]
    answers: AnswerModel
    participant: str
    label: str


class _SessionRun:
    """One session of a participant: the Respondent the environment talks to, and its records.

    Each data point takes one model step from the participant's :class:`ModelState`, so the
    true states are exactly those of one free run over the session's inputs (keep_last
    inputs included) at a cost linear in the points.
    """

    def __init__(self, context: _Context, plan: SessionPlan, rng: np.random.Generator) -> None:
        self.context = context
        self.model = context.truth.model
        self.plan = plan
        self.rng = rng
        initial = context.truth.initial[plan.session]
        self.model_state = ModelState.start(self.model, context.truth.normalization, initial)
        self._state = dict(zip(self.model.slots, initial.tolist(), strict=True))
        self._finished = False
        self.rows: list[dict[str, Any]] = []
        self.true_rows: list[dict[str, Any]] = []
        self.episodes: list[Episode] = []
        self.summary = SessionSummary(plan.session)
        self.episode: Episode | None = None
        self.offset = 0.0  # session time at the start of the episode
        self.elapsed = 0.0  # time into the episode of its latest point

    @property
    def state(self) -> Mapping[str, float]:
        return self._state

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def view(self) -> SessionView:
        """The session so far, as the robot's policy sees it."""
        return SessionView(self.plan.session, self.rows, self.episodes, self._time)

    def _time(self) -> float:
        return self.offset + self.elapsed

    def begin(self, episode: Episode) -> None:
        self.offset += self.elapsed
        self.elapsed = 0.0
        self.episode = episode
        self.episodes.append(episode)
        self.summary.episodes += 1

    def end(self, outcome: EpisodeOutcome) -> None:
        assert self.episode is not None
        if outcome.skipped:
            self.summary.skipped.append(self.episode.index)
        if outcome.rewarded:
            self.summary.rewarded.append(self.episode.index)

    def observe(self, point: Point) -> Response:
        if self._finished:
            raise ContextError("the environment reported a data point after the participant quit")
        if self.episode is None or point.time < self.elapsed:
            raise ContextError(f"data point at {point.time:g} s is out of time order")
        self.elapsed = point.time
        inputs = input_vector(self.model, point.inputs)[None]
        result = simulate(self.model, self.context.truth.theta, inputs, from_state=self.model_state)
        x = result.values[0, 0, -1]
        self.model_state = self.model_state.after(self.model, inputs, x)
        active = result.actions[0, 0, -1]
        self._state = dict(zip(self.model.slots, x.tolist(), strict=True))
        actions = {a for a, on in zip(self.model.decision.action_ids, active, strict=True) if on}
        events = self._events(point.kind, actions)
        self._record_point(point, x, result.intentions[0, 0, -1], active, actions)
        if EVENT_HELP in events:
            self.summary.help_requests += 1
            self._record("help", point, x, actions, with_inputs=False)
        if EVENT_QUIT in events:
            self._record("quit", point, x, actions, with_inputs=True)
            self.summary.ended_by = "quit"
            self._finished = True
        return Response(self._state, frozenset(events))

    def _events(self, kind: PointKind, actions: set[str]) -> set[str]:
        rules = self.context.protocol.events
        named = ((EVENT_QUIT, rules.quit), (EVENT_SKIP, rules.skip), (EVENT_HELP, rules.help))
        return {name for name, r in named if r and r.action in actions and kind in r.at}

    def _base(self, kind: RowKind, point: Point) -> dict[str, Any]:
        assert self.episode is not None
        return {
            "participant": self.context.participant,
            "session": self.plan.session,
            "index": len(self.rows),
            "episode": self.episode.index,
            "kind": kind,
            "time": self.offset + point.time,
            "label": self.context.label,
        }

    def _record(
        self, kind: RowKind, point: Point, x: FloatArray, actions: set[str], *, with_inputs: bool
    ) -> dict[str, Any]:
        row = self._base(kind, point)
        if with_inputs:
            row.update({key: float(value) for key, value in point.inputs.items()})
        row.update(self._answers(kind, x, actions))
        self.rows.append(row)
        return row

    def _record_point(
        self,
        point: Point,
        x: FloatArray,
        intentions: np.ndarray,
        active: np.ndarray,
        actions: set[str],
    ) -> None:
        row = self._record(point.kind, point, x, actions, with_inputs=True)
        truth = {key: row[key] for key in (*REQUIRED_COLUMNS, "label")}
        truth.update(zip(self.model.slots, x.tolist(), strict=True))
        decision = self.model.decision
        truth.update({i: float(v) for i, v in zip(decision.intention_ids, intentions, strict=True)})
        truth.update({a: float(v) for a, v in zip(decision.action_ids, active, strict=True)})
        self.true_rows.append(truth)
        self.summary.data_points += 1

    def _answers(self, kind: RowKind, x: FloatArray, actions: set[str]) -> dict[str, float]:
        model, context = self.model, self.context
        questionnaire = context.protocol.questionnaire(kind)
        asked = questionnaire.states
        states = model.measured_ids if asked == "measured" else asked
        answers: dict[str, float] = {}
        for variable_id in states:
            if variable_id not in context.scales:
                continue  # not measured by this model: the hidden states are never answered
            value = float(x[model.slot(variable_id)])
            mapped, raw = context.answers.answer(value, context.scales[variable_id], self.rng)
            answers[variable_id] = mapped
            answers[variable_id + RAW_SUFFIX] = raw
        for action_id in questionnaire.actions:
            if action_id in model.decision.action_ids:
                answers[action_id] = float(action_id in actions)
        return answers


# --- participants --------------------------------------------------------------------------------


@dataclass(frozen=True)
class SimulatedParticipant:
    """A simulated participant: ground truth, tidy data, true states and how it was made."""

    id: str
    seed: int
    truth: GroundTruth
    sessions: pd.DataFrame  # the tidy session format
    true_states: pd.DataFrame  # one row per data point: every slot, intention and action
    summaries: tuple[SessionSummary, ...]
    normalization_rule: NormalizationRule
    normalization_matches_data: bool  # the normalization is the maxima of these data


def _columns(context: _Context, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Tidy column order: required, label, inputs, measured (mapped, raw), actions."""
    seen = dict.fromkeys(key for row in rows for key in row)
    inputs = [c for c in seen if c.startswith("input.")]
    measured = [c for m in context.scales for c in (m, m + RAW_SUFFIX)]
    actions = [c for c in seen if c.startswith("action.")]
    return [*REQUIRED_COLUMNS, "label", *inputs, *measured, *actions]


def _play_session(
    context: _Context,
    environment: Environment | ClosedLoopEnvironment,
    plan: SessionPlan,
    policy: Policy,
    seed: int,
) -> _SessionRun:
    """One session: the policy's episodes until it ends the session or the participant quits."""
    session = plan.session
    run = _SessionRun(context, plan, stream(seed, _ANSWERS, session))
    while (episode := policy.next_episode(run.view)) is not None:
        run.begin(episode)
        rng = stream(seed, _EPISODE, session, episode.index)
        decision = policy.reward_decision(run.view)
        if decision is None:
            outcome = environment.play_episode(plan, episode, run, rng)
        else:  # only play_with_policy's policies decide, and it takes a closed-loop one
            closed_loop = typing.cast(ClosedLoopEnvironment, environment)
            outcome = closed_loop.play_episode(plan, episode, run, rng, reward=decision)
        run.end(outcome)
        if run.finished:
            break
    return run


def _play(
    context: _Context, environment: Environment, seed: int
) -> tuple[pd.DataFrame, pd.DataFrame, list[SessionSummary]]:
    runs = []
    for spec in context.protocol.sessions:
        plan = expand_session(context.protocol, spec.session, stream(seed, _PLAN, spec.session))
        runs.append(_play_session(context, environment, plan, PlanPolicy(plan), seed))
    return _tables(context, runs)


def _tables(
    context: _Context, runs: Sequence[_SessionRun]
) -> tuple[pd.DataFrame, pd.DataFrame, list[SessionSummary]]:
    """The tidy sessions, the true states and the summaries of played sessions."""
    rows = [row for run in runs for row in run.rows]
    if not rows:
        raise ContextError("the environment reported no data point in any session")
    true_rows = [row for run in runs for row in run.true_rows]
    sessions = pd.DataFrame(rows, columns=_columns(context, rows))
    return sessions, pd.DataFrame(true_rows), [run.summary for run in runs]


@dataclass(frozen=True)
class PlayedSession:
    """A session played by a policy with a simulated participant."""

    sessions: pd.DataFrame  # the tidy session format
    true_states: pd.DataFrame
    summary: SessionSummary


def play_with_policy(
    truth: GroundTruth,
    protocol: Protocol,
    environment: ClosedLoopEnvironment,
    scales: Mapping[str, Scale],
    policy: Policy,
    *,
    session: int,
    participant: str,
    seed: int,
    answers: AnswerModel | None = None,
    label: str = "",
) -> PlayedSession:
    """One session `session` of the participant `truth` with a robot following `policy`.

    The protocol gives the data points, events and questionnaires (not the episodes); the
    participant's normalization stays the truth's; the random streams are those of the
    protocol's sessions, keyed by `seed` and `session`.
    """
    if session not in truth.initial:
        raise DataError(f"the ground truth has no initial state for session {session}")
    context = _Context(truth, protocol, scales, answers or AnswerModel(), participant, label)
    plan = SessionPlan(session, (), protocol.data_points)
    run = _play_session(context, environment, plan, policy, seed)
    sessions, true_states, [summary] = _tables(context, [run])
    return PlayedSession(sessions, true_states, summary)


def _data_maxima(model: CompiledModel, sessions: pd.DataFrame) -> dict[str, float]:
    """The study's normalization over every row with inputs (help rows have none)."""
    with_inputs = sessions[sessions[list(model.inputs.ids)].notna().all(axis=1)]
    return participant_maxima(model, with_inputs[list(model.inputs.ids)].to_numpy(float))


def simulate_participant(
    truth: GroundTruth,
    protocol: Protocol,
    environment: Environment,
    scales: Mapping[str, Scale],
    *,
    participant: str,
    seed: int,
    answers: AnswerModel | None = None,
    normalization: NormalizationRule = "data_maxima",
    max_iterations: int = 10,
    label: str = "",
) -> SimulatedParticipant:
    """Play every session of `protocol` with the participant `truth` (see the module docstring).

    With ``data_maxima`` the normalization is replaced by the maxima of the data until they
    agree (at most `max_iterations` plays). If they do not (the maxima cycle: a normalization
    changes an event that changes a maximum), the last play is returned with the normalization
    it was made with, and ``normalization_matches_data`` False.
    """
    if max_iterations < 1:
        raise ParameterError("max_iterations must be at least 1")
    missing = [s.session for s in protocol.sessions if s.session not in truth.initial]
    if missing:
        raise DataError(f"the ground truth has no initial state for session(s) {missing}")
    current, used = truth, [truth.normalization]
    for _ in range(max_iterations):
        context = _Context(current, protocol, scales, answers or AnswerModel(), participant, label)
        sessions, true_states, summaries = _play(context, environment, seed)
        maxima = _data_maxima(truth.model, sessions)
        converged = maxima == current.normalization
        # A maximum reached only under another normalization makes a cycle: stop there.
        if normalization == "fixed" or converged or maxima in used:
            break
        current = replace(current, normalization=maxima)
        used.append(maxima)
    return SimulatedParticipant(
        participant,
        seed,
        context.truth,
        sessions,
        true_states,
        tuple(summaries),
        normalization,
        converged,
    )


# --- files ---------------------------------------------------------------------------------------


SESSIONS_FILE, TRUTH_FILE, TRUE_STATES_FILE = "sessions.csv", "truth.yaml", "true_states.csv"


def truth_document(participant: SimulatedParticipant, meta: Mapping[str, Any]) -> dict[str, Any]:
    """The ground truth as plain data; `parameters` + `thresholds` read as a parameter file."""
    truth = participant.truth
    return {
        "participant": participant.id,
        "seed": participant.seed,
        **meta,
        "parameters": truth.parameters(),
        "thresholds": truth.thresholds(),
        "normalization": dict(truth.normalization),
        "normalization_rule": participant.normalization_rule,
        "normalization_matches_data": participant.normalization_matches_data,
        "initial_states": truth.initial_states(),
        "sessions": [s.as_dict() for s in participant.summaries],
    }


def write_participant(
    participant: SimulatedParticipant, directory: str | Path, meta: Mapping[str, Any]
) -> Path:
    """Write sessions.csv, truth.yaml and true_states.csv into `directory`/<participant id>."""
    folder = Path(directory) / participant.id
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_sessions(participant.sessions, folder / SESSIONS_FILE)
        participant.true_states.to_csv(folder / TRUE_STATES_FILE, index=False, float_format="%.17g")
        header = (
            f"# Ground truth of simulated participant {participant.id} (seed {participant.seed}).\n"
            "# parameters + thresholds: every estimated parameter (natural scale); the fixed\n"
            "# ones are the model's. initial_states: per session, before its first data point.\n"
        )
        text = yaml.safe_dump(truth_document(participant, meta), sort_keys=False)
        (folder / TRUTH_FILE).write_text(header + text, encoding="utf-8")
    except OSError as error:
        raise DataError(f"{folder}: cannot write: {error}") from error
    return folder


def read_truth(directory: str | Path, model: CompiledModel) -> GroundTruth:
    """The ground truth written by :func:`write_participant` into `directory` (or the file
    itself), for `model`."""
    from mmm_toolkit.files import read_parameter_file
    from mmm_toolkit.simulate import state_vector

    path = Path(directory)
    path = path if path.is_file() else path / TRUTH_FILE
    theta = model.parameter_vector(read_parameter_file(path))
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
        normalization = {str(k): float(v) for k, v in document["normalization"].items()}
        states = document["initial_states"].items()
        initial = {int(session): state_vector(model, values) for session, values in states}
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as error:
        raise DataError(f"{path}: not a ground truth file ({error})") from error
    return GroundTruth(model, theta, normalization, initial)
