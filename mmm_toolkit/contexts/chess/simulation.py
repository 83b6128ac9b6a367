"""The chess puzzle context of simulated participants: a performance model and its environment.

A puzzle of level d (0..5) has N half-moves after the opponent's set-up move, uniform among the
level's counts (3, 3, 5, 5-7, 7-9, 9-11), so the person makes M = (N + 1) / 2 moves. For each
move, with f and b the person's true ``emotion.frustrated`` and ``belief.game_difficulty`` at
the latest data point (clipped to [-1, 1], 0 if the model lacks them):

- wrong attempts ~ Poisson(0.3 * exp(1.6 * d / 5 + 0.5 * f)): 0.3 a move at level 0, about 1.5
  at level 5, more when frustrated;
- hints Nao gives unasked ~ Poisson(0.03 * exp(2.0 * d / 5 + 0.5 * b)), more for a person who
  finds the game too difficult; one more hint on the current move after each help request;
- time ~ LogNormal(log(18 s * exp(0.25 * d) * (1 + 0.15 * wrong attempts)), 0.5).

Hints follow the study's levels: the puzzle's first hint names its theme; after that the first
hint on a move names the piece and the second reveals the move (``proportion_of_moves_revealed``
= revealed moves / M); a revealed move gets no more hints. A move's wrong attempts and unasked
hints count when the move is completed; asked hints count at once.

Data points (the protocol's ``data_points``): the mid point after the human move at half-move
index floor(N/2) - 1 rounded down to even, the end point after the last move (or, for a skipped
puzzle, 10 s * LogNormal(0, 0.5) after the point where the person skipped), and a timer point
whenever ``timer_seconds`` of puzzle time pass without a questionnaire. Inputs are cumulative
within a puzzle and reset at its start; ``time_to_solve`` is puzzle time without questionnaires;
``reward_given`` is 1 on the end row of a rewarded puzzle that was solved, ``skipped_puzzle`` 1
on the end row of a skipped one; ``nao_helping`` and ``nao_offering_rewards`` are 1.

Every random number of a puzzle is drawn when it starts, the same whatever happens in it, so a
change of the person's state changes the puzzle only where it must.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
from scipy.stats import poisson

from mmm_toolkit.contexts.chess.study_import import HALF_MOVES_BY_LEVEL, regular_mid_moves
from mmm_toolkit.control.policies import RewardDecision
from mmm_toolkit.errors import ContextError
from mmm_toolkit.participants import (
    EVENT_HELP,
    EVENT_SKIP,
    EpisodeOutcome,
    Point,
    Respondent,
    Response,
)
from mmm_toolkit.protocol import Episode, PointKind, Protocol, SessionPlan, load_protocol

PROTOCOL_RESOURCE = "data/training_protocol.yaml"
FRUSTRATION, BELIEF = "emotion.frustrated", "belief.game_difficulty"
MAX_HINTS_PER_MOVE = 2  # the piece, then the move itself


@dataclass(frozen=True)
class PerformanceModel:
    """The constants of the formulas in the module docstring."""

    wrong_rate: float = 0.3
    wrong_difficulty: float = 1.6
    wrong_frustration: float = 0.5
    hint_rate: float = 0.03
    hint_difficulty: float = 2.0
    hint_belief: float = 0.5
    move_seconds: float = 18.0
    time_difficulty: float = 0.25
    time_per_wrong: float = 0.15
    time_sigma: float = 0.5
    skip_seconds: float = 10.0
    skip_sigma: float = 0.5

    def wrong_attempts_rate(self, level: int, state: Mapping[str, float]) -> float:
        f = _clipped(state, FRUSTRATION)
        return self.wrong_rate * math.exp(
            self.wrong_difficulty * level / 5 + self.wrong_frustration * f
        )

    def hint_rate_per_move(self, level: int, state: Mapping[str, float]) -> float:
        b = _clipped(state, BELIEF)
        return self.hint_rate * math.exp(self.hint_difficulty * level / 5 + self.hint_belief * b)

    def move_time(self, level: int, wrong: int, normal: float) -> float:
        median = self.move_seconds * math.exp(self.time_difficulty * level)
        return median * (1 + self.time_per_wrong * wrong) * math.exp(self.time_sigma * normal)

    def skip_time(self, normal: float) -> float:
        return self.skip_seconds * math.exp(self.skip_sigma * normal)


def _clipped(state: Mapping[str, float], variable_id: str) -> float:
    return min(max(state.get(variable_id, 0.0), -1.0), 1.0)


def poisson_quantile(u: float, rate: float) -> int:
    """The Poisson(rate) count at cumulative probability u (inverse transform sampling): the
    smallest k with P(K <= k) >= u.

    One uniform per count keeps a count monotone in the rate for a fixed u.
    """
    return max(int(poisson.ppf(u, rate)), 0)  # ppf(0) is -1, below the support


@dataclass(frozen=True)
class PuzzleDraws:
    """Every random number of one puzzle, drawn at its start."""

    half_moves: int
    wrong: tuple[float, ...]  # a uniform per move
    hints: tuple[float, ...]  # a uniform per move
    time: tuple[float, ...]  # a standard normal per move
    skip: float  # a standard normal

    @property
    def moves(self) -> int:
        return (self.half_moves + 1) // 2

    @classmethod
    def draw(cls, level: int, rng: np.random.Generator) -> PuzzleDraws:
        counts = HALF_MOVES_BY_LEVEL.get(level)
        if counts is None:
            raise ContextError(f"no chess puzzles of difficulty {level}; levels are 0..5")
        most = (max(counts) + 1) // 2
        half_moves = int(rng.choice(counts))
        return cls(
            half_moves,
            tuple(rng.uniform(size=most).tolist()),
            tuple(rng.uniform(size=most).tolist()),
            tuple(rng.standard_normal(size=most).tolist()),
            float(rng.standard_normal()),
        )


@dataclass
class PuzzleProgress:
    """The cumulative inputs of a puzzle in play."""

    level: int
    moves: int
    completed: int = 0
    wrong: int = 0
    hints: int = 0
    revealed: int = 0
    time: float = 0.0
    theme_given: bool = False
    hints_on_move: dict[int, int] = field(default_factory=dict)

    def give_hint(self) -> None:
        """The next hint of the study's levels on the current move (none once it is revealed)."""
        if not self.theme_given:
            self.theme_given = True
            self.hints += 1
            return
        given = self.hints_on_move.get(self.completed, 0)
        if given >= MAX_HINTS_PER_MOVE:
            return
        self.hints_on_move[self.completed] = given + 1
        self.hints += 1
        if given + 1 == MAX_HINTS_PER_MOVE:
            self.revealed += 1

    def inputs(self, *, reward: bool = False, skipped: bool = False) -> dict[str, float]:
        return {
            "input.n_hints": float(self.hints),
            "input.n_wrong_attempts": float(self.wrong),
            "input.puzzle_difficulty": float(self.level),
            "input.proportion_of_moves_revealed": self.revealed / self.moves,
            "input.time_to_solve": self.time,
            "input.nao_helping": 1.0,
            "input.nao_offering_rewards": 1.0,
            "input.reward_given": float(reward),
            "input.skipped_puzzle": float(skipped),
        }


class _Stop(Exception):
    """The puzzle ended early: the person skipped it or quit."""

    def __init__(self, skipped: bool) -> None:
        self.skipped = skipped


class _Puzzle:
    """One puzzle being played: reports its points to the respondent and reacts to events."""

    def __init__(
        self,
        plan: SessionPlan,
        episode: Episode,
        respondent: Respondent,
        draws: PuzzleDraws,
        performance: PerformanceModel,
        reward: RewardDecision | None = None,
    ) -> None:
        self.rules = plan.data_points
        self.episode = episode
        self.respondent = respondent
        self.draws = draws
        self.performance = performance
        self.reward = reward
        self.progress = PuzzleProgress(episode.difficulty, draws.moves)
        self.last_questionnaire = 0.0
        self.state = dict(respondent.state)

    def play(self) -> EpisodeOutcome:
        mid_after = regular_mid_moves(self.draws.half_moves)
        try:
            for move in range(self.draws.moves):
                self._move(move)
                if self.rules.mid and self.progress.completed == mid_after:
                    self._point("mid", self.progress.time)
        except _Stop as stop:
            return EpisodeOutcome(skipped=stop.skipped)
        if not self.rules.end:
            return EpisodeOutcome()
        return EpisodeOutcome(rewarded=self._finish(self.progress.time, skipped=False))

    def _move(self, move: int) -> None:
        level, draws, performance = self.episode.difficulty, self.draws, self.performance
        wrong = poisson_quantile(
            draws.wrong[move], performance.wrong_attempts_rate(level, self.state)
        )
        unasked = poisson_quantile(
            draws.hints[move], performance.hint_rate_per_move(level, self.state)
        )
        finish = self.progress.time + performance.move_time(level, wrong, draws.time[move])
        timer = self.rules.timer_seconds
        while timer is not None and self.last_questionnaire + timer < finish:
            self._point("timer", self.last_questionnaire + timer)
        for _ in range(unasked):
            self.progress.give_hint()
        self.progress.wrong += wrong
        self.progress.completed += 1
        self.progress.time = finish

    def _point(self, kind: PointKind, time: float) -> None:
        """A mid or timer point, and what the person does after it."""
        response = self._report(kind, time)
        if self.respondent.finished:
            raise _Stop(skipped=False)
        if EVENT_SKIP in response.events:
            self._finish(time + self.performance.skip_time(self.draws.skip), skipped=True)
            raise _Stop(skipped=True)
        if EVENT_HELP in response.events:
            self.progress.give_hint()

    def _finish(self, time: float, skipped: bool) -> bool:
        """The end point, rewarded as decided (never a skipped puzzle); returns the reward."""
        self.progress.time = time
        if self.reward is None:
            rewarded = self.episode.rewarded and not skipped
        else:
            rewarded = self.reward(self.progress.inputs(skipped=skipped), not skipped)
            rewarded = rewarded and not skipped
        self._report("end", time, reward=rewarded, skipped=skipped)
        return rewarded

    def _report(self, kind: PointKind, time: float, **flags: bool) -> Response:
        self.progress.time = time
        response = self.respondent.observe(Point(kind, time, self.progress.inputs(**flags)))
        self.state = dict(response.state)
        self.last_questionnaire = time
        return response


class ChessEnvironment:
    """The Nao chess puzzle sessions as an :class:`~mmm_toolkit.participants.Environment`."""

    def __init__(self, performance: PerformanceModel | None = None) -> None:
        self.performance = performance or PerformanceModel()

    def play_episode(
        self,
        plan: SessionPlan,
        episode: Episode,
        respondent: Respondent,
        rng: np.random.Generator,
        reward: RewardDecision | None = None,
    ) -> EpisodeOutcome:
        draws = PuzzleDraws.draw(episode.difficulty, rng)
        return _Puzzle(plan, episode, respondent, draws, self.performance, reward).play()


def environment() -> ChessEnvironment:
    """The context's environment for ``mmm simulate-cohort``."""
    return ChessEnvironment()


def default_protocol() -> Protocol:
    """The study's two training sessions (``data/training_protocol.yaml``)."""
    resource = resources.files("mmm_toolkit.contexts.chess").joinpath(PROTOCOL_RESOURCE)
    with resources.as_file(resource) as path:
        return load_protocol(path)
