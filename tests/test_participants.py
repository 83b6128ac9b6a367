"""Simulated participants in the core: answers, the draw rule, sessions played by a toy context."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from mmm_toolkit.api import LoadedModel, load_model
from mmm_toolkit.compile.model import CompiledModel
from mmm_toolkit.data.sessions import DEFAULT_SCALE, Scale, load_sessions, validate_sessions
from mmm_toolkit.errors import ContextError, ParameterError, Severity
from mmm_toolkit.participants import (
    EVENT_HELP,
    EVENT_SKIP,
    AnswerModel,
    DrawRule,
    EpisodeOutcome,
    GroundTruth,
    NormalizationRule,
    Point,
    Respondent,
    SimulatedParticipant,
    answer_scales,
    draw_candidates,
    draw_ground_truth,
    participant_seed,
    read_truth,
    simulate_participant,
    unused_protocol_ids,
    write_participant,
)
from mmm_toolkit.protocol import Episode, Protocol, SessionPlan
from mmm_toolkit.simulate import simulate, state_vector

TOY_MODEL = """\
mmm: 1
model:
  name: toy
variables:
  input.load:
    concept: how much the task asks
    normalize: participant_max
  input.flag:
    concept: a reward
    type: boolean
  rpk.load:
    concept: reasoned load
  pk.load:
    concept: perceived load
  belief.load:
    concept: the task is too hard
    range: [-1, 1]
    measured: true
    question: {text: "the task is:", scale: [0, 10]}
  belief.reward:
    concept: a reward came (hidden)
    range: [-1, 1]
    initial: -1
  rpk.reward:
    concept: reward
  pk.reward:
    concept: perceived reward
  goal.stop:
    concept: wants to stop
    range: [-1, 1]
    measured: true
    question: {text: item 1}
  goal.skip:
    concept: wants to skip
    range: [-1, 1]
    measured: true
    question: {text: item 2}
  goal.help:
    concept: wants help
    range: [-1, 1]
    measured: true
    question: {text: item 3}
  emotion.strain:
    concept: strained
    range: [-1, 1]
    measured: true
    question: {text: item 4}
  constant.c:
    concept: a trait
    value: 1
  intention.stop: {concept: intends to stop}
  intention.skip: {concept: intends to skip}
  intention.help: {concept: intends to ask for help}
  action.stop: {concept: stops}
  action.skip: {concept: skips}
  action.help: {concept: asks for help}
perception:
  reasoning:
    rpk.load <- input.load:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.reward <- input.flag:
      family: boolean
      if_true: 1
      if_false: -1
cognition:
  self_weights:
    belief: 0
    goal: 0.9
    emotion: 0.9
  default_bounds:
    pk: [0, 1]
    goal: [-0.5, 0.5]
    emotion: [-0.5, 0.5]
  linkages:
    pk.load <- rpk.load: estimate
    pk.reward <- rpk.reward: 1
    belief.load <- pk.load: 1
    belief.reward <- pk.reward: 1
    emotion.strain <- belief.load: {schedule: sign}
    emotion.strain <- belief.reward: estimate
    goal.stop <- emotion.strain: estimate
    goal.stop <- constant.c: estimate
    goal.skip <- belief.load: estimate
    goal.help <- emotion.strain: estimate
decision:
  intentions:
    intention.stop:
      terms: {goal.stop: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
    intention.skip:
      terms: {goal.skip: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
    intention.help:
      terms: {goal.help: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
  actions:
    action.stop: intention.stop
    action.skip: intention.skip
    action.help: intention.help
"""

TOY_PROTOCOL = Protocol.model_validate(
    {
        "protocol": 1,
        "name": "toy",
        "group_size": 2,
        "max_episodes": 8,
        "rewards": {"per_group": 1},
        "events": {
            "quit": {"action": "action.stop", "at": ["mid", "end"]},
            "skip": {"action": "action.skip", "at": ["mid"]},
            "help": {"action": "action.help", "at": ["mid"]},
        },
        "questionnaires": {
            "end": {"states": "measured", "actions": ["action.skip"]},
            "help": {"states": ["goal.help", "belief.reward"]},
        },
        "sessions": [{"session": 1, "groups": [0, 2, 1]}, {"session": 2, "groups": [2, 0]}],
    }
)


class ToyEnvironment:
    """An episode: a mid point, then an end point; load = difficulty + hints + noise."""

    def __init__(self) -> None:
        self.plans: list[SessionPlan] = []

    def play_episode(
        self, plan: SessionPlan, episode: Episode, respondent: Respondent, rng: np.random.Generator
    ) -> EpisodeOutcome:
        self.plans.append(plan)
        load = episode.difficulty + float(rng.uniform())
        mid = respondent.observe(Point("mid", 10.0 + rng.uniform(), _inputs(load)))
        if respondent.finished:
            return EpisodeOutcome()
        if EVENT_SKIP in mid.events:
            respondent.observe(Point("end", 15.0, _inputs(load)))
            return EpisodeOutcome(skipped=True)
        hints = 1.0 if EVENT_HELP in mid.events else 0.0
        end = _inputs(load + 1 - hints, flag=episode.rewarded)
        respondent.observe(Point("end", 20.0 + rng.uniform(), end))
        return EpisodeOutcome(rewarded=episode.rewarded)


def _inputs(load: float, flag: bool = False) -> dict[str, float]:
    return {"input.load": load, "input.flag": float(flag)}


@pytest.fixture(scope="module")
def toy(tmp_path_factory: pytest.TempPathFactory) -> LoadedModel:
    path = tmp_path_factory.mktemp("toy") / "toy.yaml"
    path.write_text(TOY_MODEL, encoding="utf-8")
    return load_model(path)


@pytest.fixture(scope="module")
def model(toy: LoadedModel) -> CompiledModel:
    return toy.compile()


Make = Callable[..., SimulatedParticipant]


@pytest.fixture
def make(toy: LoadedModel, model: CompiledModel) -> Make:
    def run(
        seed: int = 1,
        truth: GroundTruth | None = None,
        normalization: NormalizationRule = "data_maxima",
    ) -> SimulatedParticipant:
        environment = ToyEnvironment()
        if truth is None:
            truth, _ = draw_ground_truth(model, TOY_PROTOCOL, environment, seed)
        scales = answer_scales(toy.spec, model)
        return simulate_participant(
            truth,
            TOY_PROTOCOL,
            environment,
            scales,
            participant="p1",
            seed=seed,
            normalization=normalization,
        )

    return run


def _truth_with_thresholds(model: CompiledModel, base: GroundTruth, **values: float) -> GroundTruth:
    theta = base.theta.copy()
    for intention, value in values.items():
        theta[model.parameter_ids.index(f"intention.{intention} : threshold")] = value
    return replace(base, theta=theta)


# --- answers -----------------------------------------------------------------------------------


def test_answers_round_to_the_nearest_step_and_map_back() -> None:
    exact = AnswerModel(noise_sd=0.0)
    rng = np.random.default_rng(0)
    scale = Scale(0, 10)
    assert exact.answer(0.0, scale, rng) == (0.0, 5.0)
    assert exact.answer(0.03, scale, rng) == (0.0, 5.0)
    assert exact.answer(-0.13, scale, rng) == pytest.approx((-0.2, 4.0))
    assert exact.answer(0.1, scale, rng)[1] == 6.0  # 5.5: halves go up
    assert exact.answer(1.7, scale, rng) == (1.0, 10.0)  # clipped to the scale
    assert exact.answer(-3.0, scale, rng) == (-1.0, 0.0)


def test_answers_on_another_scale() -> None:
    exact = AnswerModel(noise_sd=0.0)
    rng = np.random.default_rng(0)
    scale = Scale(1, 7)
    assert exact.answer(0.0, scale, rng) == (0.0, 4.0)
    assert exact.answer(1.0, scale, rng) == (1.0, 7.0)
    mapped, raw = exact.answer(0.4, scale, rng)  # 1 + 1.4 / 2 * 6 = 5.2 -> 5
    assert raw == 5.0 and mapped == pytest.approx((5 - 1) / (7 - 1) * 2 - 1)


def test_answer_noise_has_the_documented_sd() -> None:
    rng = np.random.default_rng(3)
    scale = Scale(0, 100)  # fine steps: the rounding hardly adds to the spread
    raw = np.array([AnswerModel(noise_sd=0.1).raw(0.0, scale, rng) for _ in range(4000)])
    mapped = raw / 100 * 2 - 1
    assert abs(mapped.mean()) < 0.01
    assert abs(mapped.std() - 0.1) < 0.01


def test_negative_noise_is_refused() -> None:
    with pytest.raises(ParameterError):
        AnswerModel(noise_sd=-1.0)


def test_answer_scales_come_from_the_questions(tmp_path: Path) -> None:
    path = tmp_path / "toy.yaml"
    path.write_text(TOY_MODEL.replace("scale: [0, 10]", "scale: [1, 7]"), encoding="utf-8")
    loaded = load_model(path)
    scales = answer_scales(loaded.spec, loaded.compile())
    assert scales["belief.load"] == Scale(1, 7)
    assert scales["goal.stop"] == DEFAULT_SCALE
    assert "belief.reward" not in scales  # hidden


# --- the draw rule -----------------------------------------------------------------------------


def test_participant_seeds_are_stable_and_distinct() -> None:
    assert participant_seed(42, 1) == participant_seed(42, 1)
    assert len({participant_seed(42, n) for n in range(1, 50)}) == 49
    assert participant_seed(42, 1) != participant_seed(43, 1)


def test_candidates_stay_in_their_bounds_and_memory_shrinks_weights(model: CompiledModel) -> None:
    theta = draw_candidates(model, DrawRule(), np.random.default_rng(0), 500)
    lower, upper = model.bounds()
    free = theta[:, model.estimated]
    assert (free >= lower).all() and (free <= upper).all()
    ids = model.parameter_ids
    into_goal = theta[:, ids.index("goal.stop <- emotion.strain")]
    # Self weight 0.9: the bounds +-0.5 shrink to +-0.5 * 0.1 ** 0.7.
    assert np.abs(into_goal).max() <= 0.5 * 0.1**0.7
    assert np.abs(into_goal).max() > 0.9 * 0.5 * 0.1**0.7
    slope = theta[:, ids.index("rpk.load <- input.load : slope")]
    assert slope.max() > 1.8  # no memory: the whole range


def test_draws_pass_the_screen_and_set_thresholds(model: CompiledModel) -> None:
    truth, report = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 5)
    rule = DrawRule()
    assert report.fraction_outside <= rule.max_outside
    assert report.min_std >= rule.min_std
    assert set(truth.thresholds()) == {
        f"intention.{n} : threshold" for n in ("stop", "skip", "help")
    }
    assert all(-2 <= v <= 2 for v in truth.thresholds().values())
    assert all(0.9 <= q <= 0.99 for q in report.quantiles.values())
    assert set(truth.initial) == {1, 2}
    for x in truth.initial.values():
        measured = x[model.measured_slots]
        assert ((measured >= -0.5) & (measured <= 0.5)).all()
        assert x[model.slot("belief.reward")] == -1.0  # hidden: the model's initial value


def test_draws_are_deterministic(model: CompiledModel) -> None:
    first, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 11)
    again, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 11)
    other, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 12)
    assert np.array_equal(first.theta, again.theta)
    assert not np.array_equal(first.theta, other.theta)


def test_an_impossible_screen_fails_clearly(model: CompiledModel) -> None:
    rule = DrawRule(min_std=10.0, batch=8, max_tries=16)
    with pytest.raises(ParameterError, match="16 tries"):
        draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 1, rule)


def test_a_fixed_value_that_is_nan_is_named(model: CompiledModel) -> None:
    # Validation rejects NaN in a model file; a model built otherwise can still carry one.
    fixed = next(i for i, p in enumerate(model.parameters) if not p.estimate)
    nominal = model.nominal.copy()
    nominal[fixed] = math.nan
    broken = replace(model, nominal=nominal)
    rule = DrawRule(batch=8, max_tries=8)
    name = re.escape(f"'{model.parameters[fixed].id}' = nan is not a finite number")
    with pytest.raises(ParameterError, match=name):
        draw_ground_truth(broken, TOY_PROTOCOL, ToyEnvironment(), 1, rule)


# --- playing sessions --------------------------------------------------------------------------


def test_same_seed_same_participant_other_seed_other(make: Make) -> None:
    first, again, other = make(3), make(3), make(4)
    pd.testing.assert_frame_equal(first.sessions, again.sessions)
    pd.testing.assert_frame_equal(first.true_states, again.true_states)
    assert not first.sessions.equals(other.sessions)


def test_the_tidy_output_validates(make: Make, tmp_path: Path) -> None:
    participant = make(2)
    problems = validate_sessions(participant.sessions, "toy")
    assert [p for p in problems if p.severity is Severity.ERROR] == []
    path = tmp_path / "s.csv"
    participant.sessions.to_csv(path, index=False)
    loaded = load_sessions(path)
    assert len(loaded) == len(participant.sessions)


def test_rows_answers_and_time(make: Make, model: CompiledModel) -> None:
    participant = make(2)
    df = participant.sessions
    points = df[df["kind"].isin(["mid", "end"])]
    # Every measured state is answered at every data point, on its own scale.
    assert points[list(model.measured_ids)].notna().all().all()
    assert set(points["belief.load:raw"]) <= set(range(11))
    assert np.allclose(points["belief.load"], points["belief.load:raw"] / 10 * 2 - 1)
    assert "belief.reward" not in df.columns  # the hidden belief is never answered
    # The end questionnaire reports the action it lists, the mid one does not.
    assert points.loc[points["kind"] == "end", "action.skip"].notna().all()
    assert points.loc[points["kind"] == "mid", "action.skip"].isna().all()
    for _, session in df.groupby("session"):
        assert list(session["index"]) == list(range(len(session)))
        assert session["time"].is_monotonic_increasing


def test_time_continues_across_episodes(make: Make) -> None:
    df = make(2).sessions
    first = df[df["session"] == 1]
    ends = first[first["kind"] == "end"]
    mids = first[first["kind"] == "mid"]
    # An episode's points are offset by the final times of the earlier episodes.
    assert mids["time"].iloc[1] > ends["time"].iloc[0]
    assert mids["time"].iloc[1] - ends["time"].iloc[0] < 12.0


def test_quit_ends_the_session_with_a_quit_row(make: Make, model: CompiledModel) -> None:
    base, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 1)
    truth = _truth_with_thresholds(model, base, stop=-2.0, skip=2.0, help=2.0)
    participant = make(1, truth=truth)
    df = participant.sessions
    for session, rows in df.groupby("session"):
        assert list(rows["kind"]) == ["mid", "quit"], session
        quit_row, point = rows.iloc[1], rows.iloc[0]
        assert quit_row["time"] == point["time"]
        assert quit_row["input.load"] == point["input.load"]
        assert not math.isnan(quit_row["goal.stop"])
    assert [s.ended_by for s in participant.summaries] == ["quit", "quit"]
    assert len(participant.true_states) == 2


def test_skip_at_a_mid_point_ends_the_episode(make: Make, model: CompiledModel) -> None:
    base, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 1)
    truth = _truth_with_thresholds(model, base, stop=2.0, skip=-2.0, help=2.0)
    participant = make(1, truth=truth)
    summary = participant.summaries[0]
    assert summary.skipped == list(range(8))
    assert summary.rewarded == []
    ends = participant.sessions[participant.sessions["kind"] == "end"]
    assert (ends["action.skip"] == 1.0).all()


def test_help_requests_write_help_rows(make: Make, model: CompiledModel) -> None:
    base, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 1)
    truth = _truth_with_thresholds(model, base, stop=2.0, skip=2.0, help=-2.0)
    participant = make(1, truth=truth)
    df = participant.sessions
    help_rows = df[df["kind"] == "help"]
    assert len(help_rows) == 16  # after every mid point of 2 sessions x 8 episodes
    assert help_rows["input.load"].isna().all()  # a help row carries no inputs
    asked = [c for c in df.columns if c.endswith(":raw") and help_rows[c].notna().any()]
    assert asked == ["goal.help:raw"]  # the help questionnaire; the hidden belief is not asked
    after = df.shift(1)[df["kind"] == "help"]
    assert (after["kind"] == "mid").all()
    assert (help_rows["time"].to_numpy() == after["time"].to_numpy()).all()
    assert [s.help_requests for s in participant.summaries] == [8, 8]


def test_rewards_follow_the_plan(make: Make) -> None:
    participant = make(6)
    ends = participant.sessions[participant.sessions["kind"] == "end"]
    for summary in participant.summaries:
        rows = ends[ends["session"] == summary.session]
        rewarded = rows.loc[rows["input.flag"] == 1.0, "episode"].tolist()
        assert rewarded == summary.rewarded
        assert not set(rewarded) & set(summary.skipped)


def test_true_states_are_one_free_run_per_session(make: Make, model: CompiledModel) -> None:
    participant = make(9)
    truth, df, states = participant.truth, participant.sessions, participant.true_states
    points = df[df["kind"].isin(["mid", "end", "timer"])]
    for session in map(int, points["session"].unique()):
        rows = points[points["session"] == session]
        inputs = rows[list(model.inputs.ids)].to_numpy(float)
        result = simulate(
            model,
            truth.theta,
            inputs,
            initial=truth.initial[session],
            normalization=truth.normalization,
        )
        expected = states[states["session"] == session][list(model.slots)].to_numpy()
        assert np.abs(result.values[0, 0] - expected).max() <= 1e-12


def test_normalization_is_the_maxima_of_the_data(make: Make) -> None:
    participant = make(9)
    assert participant.normalization_matches_data
    rows = participant.sessions.dropna(subset=["input.load"])
    assert participant.truth.normalization == {"input.load": rows["input.load"].max()}


def test_a_fixed_normalization_is_kept(make: Make, model: CompiledModel) -> None:
    truth, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 9)
    truth = replace(truth, normalization={"input.load": 100.0})
    participant = make(9, truth=truth, normalization="fixed")
    assert participant.truth.normalization == {"input.load": 100.0}
    assert not participant.normalization_matches_data


def test_protocol_ids_the_model_lacks(model: CompiledModel) -> None:
    events = TOY_PROTOCOL.events.model_copy(update={"help": None})
    protocol = TOY_PROTOCOL.model_copy(update={"events": events})
    assert unused_protocol_ids(protocol, model) == []
    other = protocol.model_copy(
        update={
            "questionnaires": {
                "help": TOY_PROTOCOL.questionnaire("help").model_copy(
                    update={"states": ["goal.nothing"]}
                )
            }
        }
    )
    assert unused_protocol_ids(other, model) == ["goal.nothing"]


# --- a misbehaving environment -----------------------------------------------------------------


class _AfterQuit(ToyEnvironment):
    def play_episode(
        self, plan: SessionPlan, episode: Episode, respondent: Respondent, rng: np.random.Generator
    ) -> EpisodeOutcome:
        respondent.observe(Point("mid", 1.0, _inputs(1.0)))
        respondent.observe(Point("end", 2.0, _inputs(1.0)))
        return EpisodeOutcome()


class _Backwards(ToyEnvironment):
    def play_episode(
        self, plan: SessionPlan, episode: Episode, respondent: Respondent, rng: np.random.Generator
    ) -> EpisodeOutcome:
        respondent.observe(Point("mid", 5.0, _inputs(1.0)))
        respondent.observe(Point("end", 4.0, _inputs(1.0)))
        return EpisodeOutcome()


class _NoInputs(ToyEnvironment):
    def play_episode(
        self, plan: SessionPlan, episode: Episode, respondent: Respondent, rng: np.random.Generator
    ) -> EpisodeOutcome:
        respondent.observe(Point("mid", 5.0, {"input.load": 1.0}))
        return EpisodeOutcome()


@pytest.mark.parametrize(
    ("environment", "stop", "message"),
    [
        (_AfterQuit(), -2.0, "after the participant quit"),
        (_Backwards(), 2.0, "out of time order"),
        (_NoInputs(), 2.0, "no value for input"),
    ],
)
def test_environment_mistakes_are_reported(
    toy: LoadedModel, model: CompiledModel, environment: ToyEnvironment, stop: float, message: str
) -> None:
    base, _ = draw_ground_truth(model, TOY_PROTOCOL, ToyEnvironment(), 1)
    truth = _truth_with_thresholds(model, base, stop=stop)
    with pytest.raises(ContextError, match=message):
        simulate_participant(
            truth, TOY_PROTOCOL, environment, answer_scales(toy.spec, model),
            participant="p", seed=1,
        )  # fmt: skip


# --- files -------------------------------------------------------------------------------------


def test_written_truth_reads_back(make: Make, model: CompiledModel, tmp_path: Path) -> None:
    participant = make(2)
    folder = write_participant(participant, tmp_path, {"cohort_seed": 7})
    assert sorted(p.name for p in folder.iterdir()) == [
        "sessions.csv",
        "true_states.csv",
        "truth.yaml",
    ]
    document = yaml.safe_load((folder / "truth.yaml").read_text())
    assert document["seed"] == participant.seed and document["cohort_seed"] == 7
    truth = read_truth(folder, model)
    assert np.array_equal(truth.theta, participant.truth.theta)
    assert truth.normalization == participant.truth.normalization
    for session, x in participant.truth.initial.items():
        assert np.array_equal(truth.initial[session], x)
        assert np.array_equal(x, state_vector(model, document["initial_states"][session]))
