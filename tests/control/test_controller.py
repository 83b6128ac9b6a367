"""The model-based controller against hand-built look-aheads, one simulation per candidate."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from mmm_toolkit.api import LoadedModel
from mmm_toolkit.control.controller import Controller, Estimate, Search
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.simulate import ModelState, input_matrix, simulate

NORMALIZATION = {
    "input.n_hints": 4.0,
    "input.n_wrong_attempts": 6.0,
    "input.puzzle_difficulty": 5.0,
    "input.time_to_solve": 300.0,
}
FINISHED = {
    "input.n_hints": 2.0,
    "input.n_wrong_attempts": 3.0,
    "input.puzzle_difficulty": 4.0,
    "input.proportion_of_moves_revealed": 0.0,
    "input.time_to_solve": 140.0,
    "input.nao_helping": 1.0,
    "input.nao_offering_rewards": 1.0,
    "input.reward_given": 0.0,
    "input.skipped_puzzle": 0.0,
}


def training_frame() -> pd.DataFrame:
    """Mid points: time = 20 + 10 d, wrong = d / 2; end points: hints 3, wrong d, time x2."""
    rows = []
    for d in (0, 2, 4):
        rows.append(
            {
                "kind": "mid",
                "input.puzzle_difficulty": d,
                "input.time_to_solve": 20.0 + 10 * d,
                "input.n_wrong_attempts": 0.5 * d,
                "input.n_hints": 0.0,
            }
        )
        rows.append(
            {
                "kind": "end",
                "input.puzzle_difficulty": d,
                "input.time_to_solve": 40.0 + 20 * d,
                "input.n_wrong_attempts": float(d),
                "input.n_hints": 3.0,
            }
        )
    return pd.DataFrame(rows)


def _start(d: float) -> dict[str, float]:
    """The authors' synthetic start, by hand from the regression of training_frame."""
    return {
        **dict.fromkeys(FINISHED, 0.0),
        "input.nao_helping": 1.0,
        "input.nao_offering_rewards": 1.0,
        "input.puzzle_difficulty": d,
        "input.time_to_solve": 20.0 + 10 * d,
        "input.n_wrong_attempts": 0.5 * d,
    }


def _end(d: float, reward: float) -> dict[str, float]:
    return {
        **_start(d),
        "input.time_to_solve": 40.0 + 20 * d,
        "input.n_wrong_attempts": d,
        "input.n_hints": 3.0,
        "input.reward_given": reward,
    }


def _j(loaded: LoadedModel, x: np.ndarray) -> float:
    model = loaded.compile()

    def v(i: str) -> float:
        return float(np.clip(x[model.slot(i)], -1, 1))

    return (
        v("emotion.frustrated")
        + v("emotion.bored")
        + v("goal.quit_game")
        + v("goal.skip_puzzle")
        + abs(v("belief.game_difficulty"))
    )


Setting = tuple[ControlProblem, Lookahead, ModelState]


@pytest.fixture
def setting(chess: LoadedModel, theta: np.ndarray) -> Setting:
    model = chess.compile()
    problem = ControlProblem.from_spec(chess.spec, model)
    lookahead = Lookahead.fit(chess.spec, problem, training_frame())
    initial = model.initial_x.copy()
    for variable_id, value in {"belief.game_difficulty": 0.3, "emotion.frustrated": 0.2}.items():
        initial[model.slot(variable_id)] = value
    return problem, lookahead, ModelState.start(model, NORMALIZATION, initial)


def _by_hand(
    chess: LoadedModel, theta: np.ndarray, state: ModelState, rows: list[dict[str, float]]
) -> tuple[np.ndarray, np.ndarray]:
    model = chess.compile()
    result = simulate(
        model, theta, input_matrix(model, rows), initial=state.x, normalization=NORMALIZATION
    )
    return result.values[0, 0], result.actions[0, 0]


def test_horizon_one_is_the_authors_controller(
    chess: LoadedModel, theta: np.ndarray, setting: Setting
) -> None:
    problem, lookahead, state = setting
    model = chess.compile()
    grid = list(itertools.product(range(6), (0.0, 1.0)))
    # Thresholds that make the constraint decide: never quit, skip for half the candidates.
    skip = [
        _by_hand(
            chess, theta, state, [{**FINISHED, "input.reward_given": r}, _start(d), _start(d)]
        )[0][-1, model.slot("goal.skip_puzzle")]
        for d, r in grid
    ]
    theta = theta.copy()
    theta[model.parameter_ids.index("intention.quit_game : threshold")] = 10.0
    theta[model.parameter_ids.index("intention.skip_puzzle : threshold")] = float(np.median(skip))
    plan = Controller(problem, lookahead, theta).plan([state], FINISHED, True)
    expected, breaks = [], []
    actions_ids = model.decision.action_ids
    hard = [actions_ids.index(a) for a in ("action.quit_game", "action.skip_puzzle")]
    for d, r in grid:
        rows = [{**FINISHED, "input.reward_given": r}, _start(d), _start(d)]
        values, actions = _by_hand(chess, theta, state, rows)
        expected.append(_j(chess, values[-1]))
        breaks.append(bool(actions[-1, hard].any()))
    assert plan.cost == pytest.approx(expected, abs=1e-12)
    assert plan.first.tolist() == list(range(12))
    assert plan.status.tolist() == [2 if b else 0 for b in breaks]
    assert any(breaks) and not all(breaks)  # the constraint decides here
    feasible = [j if not b else np.inf for j, b in zip(expected, breaks, strict=True)]
    assert plan.choice == int(np.argmin(feasible))
    assert plan.reason == "lowest predicted cost meeting every constraint"


def test_no_reward_after_a_skip(setting: Setting, theta: np.ndarray) -> None:
    problem, lookahead, state = setting
    plan = Controller(problem, lookahead, theta).plan([state], FINISHED, False)
    assert plan.first.tolist() == [0, 2, 4, 6, 8, 10]
    assert problem.candidates[plan.choice, 1] == 0.0


def test_horizon_two_by_hand(chess: LoadedModel, theta: np.ndarray, setting: Setting) -> None:
    problem, lookahead, state = setting
    plan = Controller(problem, lookahead, theta, Search(horizon=2)).plan([state], FINISHED, True)
    model = chess.compile()
    grid = list(itertools.product(range(6), (0.0, 1.0)))
    runs = []
    for (d1, r1), (d2, r2) in itertools.product(grid, grid):
        rows = [{**FINISHED, "input.reward_given": r1}, _start(d1), _start(d1)]
        rows += [_end(d1, r2), _start(d2), _start(d2)]
        runs.append(input_matrix(model, rows))
    # One run per sequence, each from the state as a plain initial value.
    values = simulate(
        model, theta, np.stack(runs), initial=state.x, normalization=NORMALIZATION
    ).values[0]
    costs = [_j(chess, v[2]) + _j(chess, v[5]) for v in values]
    best = [min(costs[12 * k : 12 * (k + 1)]) for k in range(12)]
    assert plan.cost == pytest.approx(best, abs=1e-12)


def test_a_wide_beam_is_the_exhaustive_search(setting: Setting, theta: np.ndarray) -> None:
    problem, lookahead, state = setting
    exhaustive = Controller(problem, lookahead, theta, Search(horizon=3)).plan(
        [state], FINISHED, True
    )
    wide = Controller(problem, lookahead, theta, Search(horizon=3, max_sequences=1, beam=144)).plan(
        [state], FINISHED, True
    )
    assert wide.cost.tolist() == exhaustive.cost.tolist()
    assert wide.sequence == exhaustive.sequence
    narrow = Controller(problem, lookahead, theta, Search(horizon=3, max_sequences=1, beam=3)).plan(
        [state], FINISHED, True
    )
    assert np.isinf(narrow.cost).sum() >= 12 - 3  # pruned first candidates
    kept = np.isfinite(narrow.cost)
    assert np.all(narrow.cost[kept] >= exhaustive.cost[kept] - 1e-12)


def test_robust_scores_over_the_ensemble(
    chess: LoadedModel, theta: np.ndarray, setting: Setting
) -> None:
    problem, lookahead, state = setting
    other = theta.copy()
    model = chess.compile()
    other[model.parameter_ids.index("emotion.bored <- constant.focused")] *= -1
    thetas = np.stack([theta, other])
    one = [Controller(problem, lookahead, t).plan([state], FINISHED, True).cost for t in thetas]
    mean = Controller(problem, lookahead, thetas, Search(robust="mean"))
    worst = Controller(problem, lookahead, thetas, Search(robust="worst"))
    assert mean.plan([state, state], FINISHED, True).cost == pytest.approx((one[0] + one[1]) / 2)
    assert worst.plan([state, state], FINISHED, True).cost.tolist() == np.maximum(*one).tolist()


def _row(kind: str, episode: int, time: float, answer: float) -> dict[str, object]:
    return {
        "kind": kind,
        "episode": episode,
        "time": time,
        **FINISHED,
        "belief.game_difficulty": answer,
        "emotion.frustrated": answer,
    }


def test_resets_follow_the_declared_rule(chess: LoadedModel, theta: np.ndarray) -> None:
    model = chess.compile()
    estimate = Estimate(ControlProblem.from_spec(chess.spec, model), theta, NORMALIZATION)
    rows = [
        _row("mid", 0, 10.0, 0.4),  # first mid point: reset
        _row("end", 0, 20.0, 0.6),  # end points never
        _row("mid", 1, 100.0, 0.2),  # 1 episode, 90 s: no
        _row("mid", 2, 161.0, 0.8),  # 151 s > 150: reset
        _row("mid", 4, 200.0, 0.0),  # 2 episodes, 39 s: no
        _row("mid", 5, 210.0, -0.2),  # 3 episodes: reset
    ]
    resets = []
    for k in range(len(rows)):
        before = estimate.resets
        estimate.catch_up(rows[: k + 1])
        resets.append(estimate.resets > before)
    assert resets == [True, False, False, True, False, True]
    x = estimate.states[0].x
    assert x[model.slot("belief.game_difficulty")] == -0.2
    assert x[model.slot("belief.nao_offering_rewards")] == -1.0
