"""Split, optimizers and verdicts against hand computations and known truths."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.identify.dataset import build_dataset
from mmm_toolkit.identify.optimize import OPTIMIZERS, StartResults, draw_starts, minimize
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals
from mmm_toolkit.identify.split import blocked_train_mask, split_dataset
from mmm_toolkit.identify.uncertainty import algorithm1, standard_errors

# belief.y = slope * u + intercept through one affine term: ordinary linear regression.
LINEAR = """\
mmm: 1
model: {name: linear}
variables:
  input.u: {concept: u}
  rpk.y: {concept: reasoned y}
  pk.y: {concept: perceived y}
  belief.y: {concept: believed y, measured: true, question: {text: "y?"}}
perception:
  reasoning:
    rpk.y <- input.u:
      family: affine
      slope: {bounds: [-3, 3]}
      intercept: {bounds: [-1, 1]}
cognition:
  linkages:
    pk.y <- rpk.y: 1
    belief.y <- pk.y: 1
"""


@pytest.fixture(scope="module")
def linear(tmp_path_factory: pytest.TempPathFactory) -> Any:
    path = tmp_path_factory.mktemp("linear") / "linear.yaml"
    path.write_text(LINEAR)
    loaded = load_model(path)
    model = loaded.compile()
    rng = np.random.default_rng(7)
    u = rng.uniform(0, 1, 40)
    y = 0.8 * u - 0.3 + rng.normal(0, 0.05, 40)
    table = pd.DataFrame(
        {"participant": "p", "session": 1, "index": np.arange(40), "episode": 0,
         "kind": "end", "time": np.arange(40.0), "input.u": u, "belief.y": y}
    )  # fmt: skip
    dataset = build_dataset(model, loaded.spec, table, {})
    residuals = Residuals(dataset, CostSpec())
    free = FreeParameters.of(model, list(model.estimated_ids))
    return dataset, residuals, free, u[1:], y[1:]


def test_blocked_split_by_hand() -> None:
    rng = np.random.default_rng(0)
    mask = blocked_train_mask(8, 3, 2, rng)
    # Two full blocks with 2 of 3 each; the tail of 2 gets 1 more (round(16/3) = 5).
    assert mask[:3].sum() == 2 and mask[3:6].sum() == 2
    assert mask[6:].tolist() == [True, False]
    again = blocked_train_mask(8, 3, 2, np.random.default_rng(0))
    assert np.array_equal(mask, again)


def test_split_never_uses_the_first_point(linear: Any) -> None:
    dataset = linear[0]
    split = split_dataset(dataset, seed=3)
    assert not split.train[0] and not split.test[0]
    assert (split.train | split.test).sum() == 39 and not (split.train & split.test).any()
    assert split.train.sum() == 26
    chronological = split_dataset(dataset, "chronological")
    assert np.flatnonzero(chronological.train).max() < np.flatnonzero(chronological.test).min()


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_every_optimizer_finds_the_least_squares_solution(linear: Any, optimizer: str) -> None:
    _, residuals, free, u, y = linear
    design = np.column_stack([u, np.ones_like(u)])
    exact = np.linalg.lstsq(design, y, rcond=None)[0]
    starts = draw_starts(free, 3, seed=1)
    result = minimize(residuals, free, starts, optimizer, _settings(optimizer))  # type: ignore[arg-type]
    best = result.z[result.best()]
    assert best == pytest.approx(exact, abs=1e-4)
    assert result.cost[result.best()] == pytest.approx(np.sum((design @ exact - y) ** 2), rel=1e-6)


def _settings(optimizer: str) -> Any:
    from mmm_toolkit.identify.optimize import Settings

    return Settings(max_iterations=300 if optimizer == "de" else 120, ftol=1e-12, part="all")


def test_a_bound_holds_and_the_rest_is_optimal_there(linear: Any) -> None:
    dataset, residuals, _, u, y = linear
    model = dataset.model
    # Slope bounded at 0.5 (< 0.8): the solution sits on the bound; the intercept is the
    # least-squares intercept given that slope.
    free = FreeParameters.of(model, list(model.estimated_ids))
    free = FreeParameters(
        model, free.index, free.base, free.log_scale, free.lower, np.array([0.5, 1.0])
    )
    from mmm_toolkit.identify.optimize import Settings

    result = minimize(residuals, free, draw_starts(free, 4, 2), "lm", Settings(part="all"))
    slope, intercept = result.z[result.best()]
    assert slope == pytest.approx(0.5, abs=1e-12)
    assert intercept == pytest.approx(np.mean(y - 0.5 * u), abs=1e-6)


def test_a_start_does_not_depend_on_its_batch(linear: Any) -> None:
    _, residuals, free, _, _ = linear
    from mmm_toolkit.identify.optimize import Settings

    starts = draw_starts(free, 6, 5)
    together = minimize(residuals, free, starts, "lm", Settings(part="all"))
    alone = [
        minimize(residuals, free, starts[i : i + 1], "lm", Settings(part="all")) for i in range(6)
    ]
    for i, single in enumerate(alone):
        assert np.array_equal(single.z[0], together.z[i])
        assert single.iterations[0] == together.iterations[i]


def test_standard_errors_equal_linear_regression(linear: Any) -> None:
    _, residuals, free, u, y = linear
    design = np.column_stack([u, np.ones_like(u)])
    exact, sse = np.linalg.lstsq(design, y, rcond=None)[:2]
    sigma2 = sse[0] / (len(y) - 2)
    expected = np.sqrt(np.diag(sigma2 * np.linalg.inv(design.T @ design)))
    se, rank, s2 = standard_errors(residuals, free, exact, part="all")
    assert rank == 2
    assert s2 == pytest.approx(sigma2, rel=1e-6)
    assert se == pytest.approx(expected, rel=1e-4)


def test_algorithm1_by_hand(linear: Any) -> None:
    free = linear[2]
    z = np.array([[0.80, 0.1], [0.81, 0.5], [0.79, -0.4], [2.0, 0.0], [0.8, 0.1], [0.0, 0.0]])
    cost = np.array([1.0, 1.05, 1.09, 1.5, 1.2, 1.01])
    results = StartResults(z, z, cost, np.zeros(6, np.int64), np.zeros(6, np.int64))
    # The 5 best: 1.0, 1.01, 1.05, 1.09, 1.2; within 10%: the first four (1.2 is out).
    # Slope values 0.8, 0.0, 0.81, 0.79: std 0.35 -> not identified; intercepts 0.1, 0,
    # 0.5, -0.4: std 0.32 -> not identified either.
    assert algorithm1(free, results).tolist() == [False, False]
    cost[5] = 5.0  # now the four within 10% are 0.8, 0.81, 0.79 (and 1.2 drops out)
    assert algorithm1(free, results).tolist() == [True, False]


def test_search_scale_round_trip(tmp_path: Path) -> None:
    model = load_model(Path(__file__).resolve().parents[2] / "models" / "chess_nao.yaml").compile()
    free = FreeParameters.of(model, list(model.estimated_ids))
    z = draw_starts(free, 5, 0)
    assert np.all((z >= free.lower) & (z <= free.upper))
    theta = free.theta(z)
    decay = model.parameter_ids.index("rpk.game_difficulty <- input.n_wrong_attempts : decay")
    assert np.all((theta[:, decay] >= 0.1) & (theta[:, decay] <= 10))
    assert np.allclose(free.search(theta[:, free.index]), z)
