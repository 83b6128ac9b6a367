"""The baselines: the rule-based robot's levels, session length and reward rate; random."""

from __future__ import annotations

import numpy as np
import pytest

from mmm_toolkit.api import LoadedModel
from mmm_toolkit.control.baselines import RandomPolicy, RuleBasedPolicy
from mmm_toolkit.control.policies import SessionLimits, SessionView
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.session_file import RuleBasedRobot
from mmm_toolkit.errors import ParameterError

RULE = RuleBasedRobot(
    difficulty_order=[5, 3, 1, 0, 2, 4], seconds_per_level=350, reward_probability=1 / 3
)


def _view(time: float, episodes: int = 0) -> SessionView:
    from mmm_toolkit.protocol import Episode

    return SessionView(3, [], [Episode(i, i, 0, False) for i in range(episodes)], lambda: time)


def _rule(chess: LoadedModel, seed: int = 1) -> RuleBasedPolicy:
    problem = ControlProblem.from_spec(chess.spec, chess.compile())
    return RuleBasedPolicy(problem, SessionLimits(2100), RULE, np.random.default_rng(seed))


def test_one_level_per_350_s_for_35_minutes(chess: LoadedModel) -> None:
    policy = _rule(chess)
    levels = []
    for time in (0, 349.9, 350, 700, 1049, 1050, 1400, 1750, 2099.9):
        episode = policy.next_episode(_view(time))
        assert episode is not None
        levels.append(episode.difficulty)
    assert levels == [5, 5, 3, 1, 1, 0, 2, 4, 4]
    assert policy.next_episode(_view(2100)) is None


def test_a_third_of_the_episodes_rewarded_seeded(chess: LoadedModel) -> None:
    policy = _rule(chess)
    decide = policy.reward_decision(_view(10.0))
    assert decide is not None
    rewards = [decide({}, True) for _ in range(3000)]
    assert np.mean(rewards) == pytest.approx(1 / 3, abs=0.03)  # 3.5 sd
    again = _rule(chess).reward_decision(_view(10.0))
    assert again is not None
    assert [again({}, True) for _ in range(3000)] == rewards
    skipped = _rule(chess).reward_decision(_view(10.0))
    assert skipped is not None
    assert not any(skipped({}, False) for _ in range(100))


def test_levels_must_be_candidates(chess: LoadedModel) -> None:
    problem = ControlProblem.from_spec(chess.spec, chess.compile())
    rule = RULE.model_copy(update={"difficulty_order": [6]})
    with pytest.raises(ParameterError, match=r"\[6\]"):
        RuleBasedPolicy(problem, SessionLimits(), rule, np.random.default_rng(0))


def test_random_is_uniform_over_the_allowed(chess: LoadedModel) -> None:
    problem = ControlProblem.from_spec(chess.spec, chess.compile())
    policy = RandomPolicy(problem, SessionLimits(), np.random.default_rng(3))
    chosen = [policy.decide(_view(0.0), {}, True).choice for _ in range(1200)]
    counts = np.bincount(chosen, minlength=12)
    assert counts.min() > 60 and counts.max() < 140  # 100 expected, sd 9.6
    without = {policy.decide(_view(0.0), {}, False).choice for _ in range(200)}
    assert without == {0, 2, 4, 6, 8, 10}
