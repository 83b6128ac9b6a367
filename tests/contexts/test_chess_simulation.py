"""The chess context of simulated participants: performance model, puzzle points, whole sessions."""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from pathlib import Path

import numpy as np
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.contexts.chess.simulation import (
    ChessEnvironment,
    PerformanceModel,
    PuzzleDraws,
    PuzzleProgress,
    default_protocol,
    poisson_quantile,
)
from mmm_toolkit.contexts.chess.study_import import (
    HALF_MOVES_BY_LEVEL,
    INPUT_IDS,
    regular_mid_moves,
)
from mmm_toolkit.data.sessions import data_points, validate_sessions
from mmm_toolkit.errors import ContextError, Severity
from mmm_toolkit.participants import (
    EVENT_HELP,
    EVENT_QUIT,
    EVENT_SKIP,
    EpisodeOutcome,
    Point,
    Response,
    SimulatedParticipant,
    answer_scales,
    draw_ground_truth,
    participant_seed,
    simulate_participant,
)
from mmm_toolkit.protocol import DataPoints, Episode, SessionPlan

MODEL = Path(__file__).resolve().parents[2] / "models" / "chess_nao.yaml"
NEUTRAL = {"emotion.frustrated": 0.0, "belief.game_difficulty": 0.0}

Events = Callable[[Point], set[str]]


class Scripted:
    """A respondent with a fixed state whose events a test decides."""

    def __init__(self, state: Mapping[str, float] = NEUTRAL, events: Events | None = None) -> None:
        self._state = dict(state)
        self.events = events or (lambda point: set())
        self.points: list[Point] = []
        self._finished = False

    @property
    def state(self) -> Mapping[str, float]:
        return self._state

    @property
    def finished(self) -> bool:
        return self._finished

    def observe(self, point: Point) -> Response:
        assert not self._finished
        self.points.append(point)
        events = self.events(point)
        self._finished = EVENT_QUIT in events
        return Response(self._state, frozenset(events))


def _plan(
    levels: list[int], rewarded: Collection[int] = (), timer: float | None = 200
) -> SessionPlan:
    episodes = tuple(Episode(i, i // 3, d, i in rewarded) for i, d in enumerate(levels))
    return SessionPlan(1, episodes, DataPoints(timer_seconds=timer))


def _play(
    plan: SessionPlan,
    respondent: Scripted,
    seed: int = 0,
    performance: PerformanceModel | None = None,
) -> list[EpisodeOutcome]:
    environment = ChessEnvironment(performance)
    outcomes = []
    for episode in plan.episodes:
        outcomes.append(
            environment.play_episode(
                plan, episode, respondent, np.random.default_rng([seed, episode.index])
            )
        )
        if respondent.finished:
            break
    return outcomes


# --- the performance model -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("u", "count"),
    # Poisson(2) by hand: P(K <= k) = e^-2 (1, 3, 5, 19/3) = 0.1353, 0.4060, 0.6767, 0.8571.
    [(0.0, 0), (0.1, 0), (0.1354, 1), (0.2, 1), (0.406, 1), (0.4061, 2), (0.5, 2), (0.7, 3)],
)
def test_poisson_quantile_is_the_smallest_count_reaching_u(u: float, count: int) -> None:
    assert poisson_quantile(u, 2.0) == count


def test_poisson_quantile_at_rate_zero_is_zero() -> None:
    assert [poisson_quantile(u, 0.0) for u in (0.0, 0.5, 0.999999)] == [0, 0, 0]


def test_poisson_quantile_is_poisson() -> None:
    rng = np.random.default_rng(0)
    for rate in (0.3, 1.5, 4.0):
        counts = np.array([poisson_quantile(u, rate) for u in rng.uniform(size=20000)])
        assert abs(counts.mean() - rate) < 0.05 * max(rate, 1)
        assert abs(counts.var() - rate) < 0.1 * max(rate, 1)
    # One uniform, a count that never falls as the rate grows.
    assert all(poisson_quantile(u, 0.5) <= poisson_quantile(u, 2.0) for u in rng.uniform(size=200))


def test_rates_and_times_follow_the_documented_formulas() -> None:
    performance = PerformanceModel()
    assert performance.wrong_attempts_rate(0, NEUTRAL) == pytest.approx(0.3)
    assert performance.wrong_attempts_rate(5, NEUTRAL) == pytest.approx(0.3 * math.exp(1.6))
    frustrated = {"emotion.frustrated": 3.0}  # clipped to 1
    assert performance.wrong_attempts_rate(0, frustrated) == pytest.approx(0.3 * math.exp(0.5))
    assert performance.hint_rate_per_move(5, {"belief.game_difficulty": -1.0}) == pytest.approx(
        0.03 * math.exp(2.0 - 0.5)
    )
    assert performance.hint_rate_per_move(0, {}) == pytest.approx(0.03)  # absent states: 0
    assert performance.move_time(0, 0, 0.0) == pytest.approx(18.0)
    assert performance.move_time(4, 2, 1.0) == pytest.approx(
        18.0 * math.exp(1.0) * 1.3 * math.exp(0.5)
    )


@pytest.mark.parametrize("level", range(6))
def test_puzzle_lengths_follow_the_level(level: int) -> None:
    rng = np.random.default_rng(level)
    seen = {PuzzleDraws.draw(level, rng).half_moves for _ in range(100)}
    assert seen == set(HALF_MOVES_BY_LEVEL[level])
    draws = PuzzleDraws.draw(level, rng)
    assert draws.moves == (draws.half_moves + 1) // 2
    assert len(draws.wrong) >= draws.moves


def test_an_unknown_level_is_a_context_error() -> None:
    with pytest.raises(ContextError, match="difficulty 6"):
        PuzzleDraws.draw(6, np.random.default_rng(0))


def test_hints_follow_the_study_levels() -> None:
    progress = PuzzleProgress(level=3, moves=4)
    progress.give_hint()  # the theme
    assert (progress.hints, progress.revealed) == (1, 0)
    progress.give_hint()  # the piece to move
    progress.give_hint()  # the move itself
    assert (progress.hints, progress.revealed) == (3, 1)
    progress.give_hint()  # nothing left to tell about this move
    assert progress.hints == 3
    progress.completed = 1
    progress.give_hint()
    progress.give_hint()
    assert (progress.hints, progress.revealed) == (5, 2)
    assert progress.inputs()["input.proportion_of_moves_revealed"] == 0.5


# --- the points of a puzzle ------------------------------------------------------------------


def _expected_points(
    level: int, seed: int, performance: PerformanceModel
) -> tuple[list[int], list[float]]:
    """Cumulative wrong attempts and times after each move, from the puzzle's own draws."""
    draws = PuzzleDraws.draw(level, np.random.default_rng([seed, 0]))
    wrong, times, total, clock = [], [], 0, 0.0
    for move in range(draws.moves):
        attempts = poisson_quantile(
            draws.wrong[move], performance.wrong_attempts_rate(level, NEUTRAL)
        )
        total += attempts
        clock += performance.move_time(level, attempts, draws.time[move])
        wrong.append(total)
        times.append(clock)
    return wrong, times


@pytest.mark.parametrize("level", range(6))
@pytest.mark.parametrize("seed", range(4))
def test_a_solved_puzzle_has_a_mid_and_an_end_point(level: int, seed: int) -> None:
    respondent = Scripted()
    performance = PerformanceModel()
    [outcome] = _play(_plan([level], timer=None), respondent, seed, performance)
    assert outcome == EpisodeOutcome()
    assert [p.kind for p in respondent.points] == ["mid", "end"]
    draws = PuzzleDraws.draw(level, np.random.default_rng([seed, 0]))
    wrong, times = _expected_points(level, seed, performance)
    mid, end = respondent.points
    moves = regular_mid_moves(draws.half_moves)  # after the human move at index floor(N/2)-1
    assert mid.inputs["input.n_wrong_attempts"] == wrong[moves - 1]
    assert mid.time == pytest.approx(times[moves - 1])
    assert mid.inputs["input.time_to_solve"] == mid.time
    assert end.inputs["input.n_wrong_attempts"] == wrong[-1]
    assert end.time == pytest.approx(times[-1])
    for point in respondent.points:
        assert set(point.inputs) == set(INPUT_IDS)
        assert point.inputs["input.puzzle_difficulty"] == level
        assert point.inputs["input.nao_helping"] == point.inputs["input.nao_offering_rewards"] == 1


def test_timer_points_every_200_s_without_a_questionnaire() -> None:
    # No wrong attempts and no spread: every move takes 150 s * e^1.25 = 524 s at level 5.
    slow = PerformanceModel(move_seconds=150.0, time_sigma=0.0, wrong_rate=0.0)
    move = slow.move_time(5, 0, 0.0)
    respondent = Scripted()
    _play(_plan([5]), respondent, 0, slow)
    draws = PuzzleDraws.draw(5, np.random.default_rng([0, 0]))
    expected, last = [], 0.0
    for done in range(1, draws.moves + 1):
        while last + 200 < done * move:
            last += 200
            expected.append(("timer", last))
        if done == regular_mid_moves(draws.half_moves) or done == draws.moves:
            last = done * move
            expected.append(("mid" if done < draws.moves else "end", last))
    found = [(p.kind, p.time) for p in respondent.points]
    assert [k for k, _ in found] == [k for k, _ in expected]
    assert [t for _, t in found] == pytest.approx([t for _, t in expected])
    timers = [p for p in respondent.points if p.kind == "timer"]
    assert all(p.inputs["input.time_to_solve"] == p.time for p in timers)
    assert timers[0].time == 200.0 and timers[0].inputs["input.n_wrong_attempts"] == 0


def test_inputs_are_cumulative_within_a_puzzle_and_reset_at_its_start() -> None:
    respondent = Scripted(state={"emotion.frustrated": 1.0, "belief.game_difficulty": 1.0})
    _play(_plan([5, 5, 0]), respondent, 3)
    by_puzzle: list[list[Point]] = [[]]
    for point in respondent.points:
        by_puzzle[-1].append(point)
        if point.kind == "end":
            by_puzzle.append([])
    for points in by_puzzle[:-1]:
        for name in ("input.n_wrong_attempts", "input.n_hints", "input.time_to_solve"):
            values = [p.inputs[name] for p in points]
            assert values == sorted(values)
    first = by_puzzle[2][0]  # the level-0 puzzle after two level-5 ones
    assert first.inputs["input.time_to_solve"] < by_puzzle[1][-1].inputs["input.time_to_solve"]
    assert first.inputs["input.puzzle_difficulty"] == 0


def test_rewards_only_on_the_end_row_of_a_solved_rewarded_puzzle() -> None:
    respondent = Scripted()
    outcomes = _play(_plan([0, 0, 0], rewarded={1}), respondent)
    assert [o.rewarded for o in outcomes] == [False, True, False]
    flagged = [(p.kind, p.inputs["input.reward_given"]) for p in respondent.points]
    assert [k for k, r in flagged if r == 1.0] == ["end"]
    assert sum(r for _, r in flagged) == 1


def test_a_skipped_puzzle_ends_at_once_without_its_reward() -> None:
    respondent = Scripted(events=lambda p: {EVENT_SKIP} if p.kind == "mid" else set())
    outcomes = _play(_plan([3, 3], rewarded={0, 1}, timer=None), respondent)
    assert outcomes == [EpisodeOutcome(skipped=True)] * 2
    assert [p.kind for p in respondent.points] == ["mid", "end"] * 2
    mid, end = respondent.points[:2]
    assert end.inputs["input.skipped_puzzle"] == 1.0 and end.inputs["input.reward_given"] == 0.0
    assert mid.inputs["input.skipped_puzzle"] == 0.0
    assert end.inputs["input.n_wrong_attempts"] == mid.inputs["input.n_wrong_attempts"]
    assert 0 < end.time - mid.time < 60


def test_a_help_request_gives_a_hint_at_once() -> None:
    respondent = Scripted(events=lambda p: {EVENT_HELP} if p.kind == "mid" else set())
    quiet = Scripted()
    never = PerformanceModel(hint_rate=0.0)
    _play(_plan([4], timer=None), respondent, 1, never)
    _play(_plan([4], timer=None), quiet, 1, never)
    assert [p.inputs["input.n_hints"] for p in respondent.points] == [0.0, 1.0]
    assert [p.inputs["input.n_hints"] for p in quiet.points] == [0.0, 0.0]


def test_quit_stops_the_session() -> None:
    respondent = Scripted(events=lambda p: {EVENT_QUIT} if p.kind == "end" else set())
    outcomes = _play(_plan([0, 0, 0]), respondent)
    assert len(outcomes) == 1
    assert [p.kind for p in respondent.points] == ["mid", "end"]


def test_frustration_brings_more_wrong_attempts() -> None:
    def wrong(frustration: float) -> float:
        respondent = Scripted(state={"emotion.frustrated": frustration})
        _play(_plan([4] * 30, timer=None), respondent, 5)
        ends = [p for p in respondent.points if p.kind == "end"]
        return float(np.mean([p.inputs["input.n_wrong_attempts"] for p in ends]))

    assert wrong(1.0) > wrong(-1.0) * 1.5


# --- whole participants with the shipped model ----------------------------------------------


def test_the_shipped_training_protocol() -> None:
    protocol = default_protocol()
    assert [s.groups for s in protocol.sessions] == [[0, 2, 4, 4, 2, 0], [5, 3, 1, 1, 3, 5]]
    assert (protocol.group_size, protocol.max_episodes, protocol.rewards.per_group) == (3, 30, 1)
    assert protocol.data_points.timer_seconds == 200
    assert protocol.events.quit is not None and protocol.events.quit.action == "action.quit_game"


@pytest.fixture(scope="module", params=[(), ("simplified",)], ids=["complete", "simplified"])
def cohort(request: pytest.FixtureRequest) -> list[SimulatedParticipant]:
    loaded = load_model(MODEL, request.param)
    model = loaded.compile()
    protocol, environment = default_protocol(), ChessEnvironment()
    participants = []
    for number in range(1, 7):
        seed = participant_seed(2024, number)
        truth, _ = draw_ground_truth(model, protocol, environment, seed)
        participants.append(
            simulate_participant(
                truth,
                protocol,
                environment,
                answer_scales(loaded.spec, model),
                participant=f"p{number}",
                seed=seed,
            )
        )
    return participants


def test_simulated_chess_data_validate(cohort: list[SimulatedParticipant]) -> None:
    for participant in cohort:
        problems = validate_sessions(participant.sessions, participant.id)
        assert [p for p in problems if p.severity is Severity.ERROR] == []
        assert "belief.nao_offering_rewards" not in participant.sessions.columns


def test_every_puzzle_has_one_end_and_at_most_one_mid(cohort: list[SimulatedParticipant]) -> None:
    for participant in cohort:
        df = participant.sessions
        last = {s.session: s.episodes - 1 for s in participant.summaries}
        points = data_points(df)
        for session, puzzle in (
            points[["session", "episode"]].drop_duplicates().itertuples(index=False)
        ):
            rows = points[(points["session"] == session) & (points["episode"] == puzzle)]
            kinds = list(rows["kind"])
            quit_here = (
                participant.summaries[session - 1].ended_by == "quit" and puzzle == last[session]
            )
            if not quit_here:
                assert kinds[-1] == "end" and kinds.count("end") == 1
            assert kinds.count("mid") <= 1
            skipped = puzzle in participant.summaries[session - 1].skipped
            if not skipped and not quit_here:
                # 2 per completed puzzle, plus timer points.
                assert len(kinds) == 2 + kinds.count("timer")


def test_rewards_one_per_group_never_on_a_skip(cohort: list[SimulatedParticipant]) -> None:
    for participant in cohort:
        ends = participant.sessions[participant.sessions["kind"] == "end"]
        rewarded = ends[ends["input.reward_given"] == 1.0]
        assert (rewarded["input.skipped_puzzle"] == 0.0).all()
        groups = rewarded.groupby(["session", rewarded["episode"] // 3]).size()
        assert (groups == 1).all()
        skipped = ends[ends["input.skipped_puzzle"] == 1.0]
        for summary in participant.summaries:
            mine = skipped[skipped["session"] == summary.session]
            assert sorted(mine["episode"]) == summary.skipped


def test_sessions_end_by_quit_or_after_the_plan(cohort: list[SimulatedParticipant]) -> None:
    for participant in cohort:
        for summary in participant.summaries:
            rows = participant.sessions[participant.sessions["session"] == summary.session]
            if summary.ended_by == "quit":
                assert rows["kind"].iloc[-1] == "quit"
                assert (rows["kind"] == "quit").sum() == 1
                states = participant.true_states
                last = states[states["session"] == summary.session].iloc[-1]
                assert last["action.quit_game"] == 1.0
            else:
                assert summary.episodes == 30 and "quit" not in set(rows["kind"])


def test_quitting_happens_in_some_sessions_but_not_most(cohort: list[SimulatedParticipant]) -> None:
    sessions = [s for p in cohort for s in p.summaries]
    quits = sum(s.ended_by == "quit" for s in sessions)
    assert 0 < quits < len(sessions)
    assert all(s.data_points >= 1 for s in sessions)


def test_the_states_vary_and_mostly_stay_in_range(cohort: list[SimulatedParticipant]) -> None:
    for participant in cohort:
        model = participant.truth.model
        states = participant.true_states[[model.slots[i] for i in model.state_slots]]
        assert (states.abs() > 1.5).to_numpy().mean() < 0.25
        measured = participant.true_states[list(model.measured_ids)]
        assert (measured.std() > 0.02).all()
