"""The estimation layer on hand-checkable data and on the authors' golden cost."""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel
from mmm_toolkit.errors import DataError
from mmm_toolkit.identify.dataset import build_dataset
from mmm_toolkit.identify.residuals import (
    CostSpec,
    FreeParameters,
    Residuals,
    jacobian,
    sensitivity_jacobian,
)
from mmm_toolkit.simulate import simulate, state_vector

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
GOLDEN = Path(os.environ.get("MMM_GOLDEN_DIR", REPO.parent / "shared" / "golden"))


def _golden(name: str) -> dict[str, Any]:
    path = GOLDEN / "chess_nao" / f"{name}.json"
    if not path.is_file():
        pytest.skip(f"{path} is not there (shared/ beside the checkout)")
    data: dict[str, Any] = json.loads(path.read_text())
    return data


def _tidy(model: CompiledModel, case: dict[str, Any]) -> pd.DataFrame:
    """Golden step k's reset as the answers of data point k-1 (its inputs: step k-1's)."""
    steps = case["steps"]
    rows = []
    for k, step in enumerate(steps):
        inputs = steps[max(k - 1, 0)]["inputs"]
        row: dict[str, Any] = {
            "participant": "p",
            "session": 1,
            "index": k,
            "episode": 0,
            "kind": "end",
            "time": float(k),
        }
        row.update({f"input.{name}": float(value) for name, value in inputs.items()})
        row.update({v: step["reset"][v] for v in model.measured_ids})
        rows.append(row)
    return pd.DataFrame(rows)


def test_one_step_cost_matches_the_authors() -> None:
    case = _golden("p03")
    loaded = load_model(MODEL)
    model = loaded.compile()
    dataset = build_dataset(model, loaded.spec, _tidy(model, case), case["normalization"])
    hidden = model.slot("belief.nao_offering_rewards")
    expected_hidden = [step["reset"]["belief.nao_offering_rewards"] for step in case["steps"]]
    # The declared rule gives the authors' hidden resets (point 0 has no previous reward).
    assert dataset.reset[1:, hidden].tolist() == expected_hidden[1:]
    theta = model.parameter_vector({**case["parameters"], **case["thresholds"]})
    cost = Residuals(dataset, CostSpec()).sse(theta)
    assert cost[0] == pytest.approx(case["one_step_sse"]["value"], abs=1e-9)


def test_one_step_cost_with_the_cases_own_resets() -> None:
    """p05 resets the hidden state to arbitrary values: the cost still matches."""
    case = _golden("p05")
    variants = ("simplified", "bias_bored")
    loaded = load_model(MODEL, variants)
    model = loaded.compile()
    dataset = build_dataset(model, loaded.spec, _tidy(model, case), case["normalization"])
    reset = dataset.reset.copy()
    for k, step in enumerate(case["steps"]):
        for variable_id, value in step["reset"].items():
            reset[k, model.slot(variable_id)] = value
    theta = model.parameter_vector({**case["parameters"], **case["thresholds"]})
    cost = Residuals(replace(dataset, reset=reset), CostSpec()).sse(theta)
    assert cost[0] == pytest.approx(case["one_step_sse"]["value"], abs=1e-9)


TOY = """\
mmm: 1
model: {name: toy}
variables:
  input.u: {concept: u, normalize: participant_max}
  input.flag: {concept: flag, type: boolean}
  rpk.u: {concept: reasoned u}
  pk.u: {concept: perceived u}
  belief.u: {concept: believed u, measured: true, question: {text: "u?"}}
  belief.h: {concept: hidden, teacher_forcing: {input: input.flag, if_true: 1, if_false: -1}}
  goal.g: {concept: a goal, measured: true, question: {text: "g?"}}
  intention.g: {concept: intends g}
  action.g: {concept: does g}
perception:
  reasoning:
    rpk.u <- input.u: {family: affine, slope: {bounds: [0, 2]}}
cognition:
  iterations_per_step: 1
  self_weights: {goal: 0.5}
  linkages:
    pk.u <- rpk.u: 1
    belief.u <- pk.u: 1
    goal.g <- belief.u: {bounds: [-1, 1]}
    goal.g <- belief.h: {bounds: [-1, 1]}
    belief.h <- pk.u: 0
decision:
  intentions:
    intention.g: {terms: {goal.g: 1}, threshold: {bounds: [-2, 2], initial: 0.5}}
  actions: {action.g: intention.g}
"""


@pytest.fixture
def toy(tmp_path: Path) -> Any:
    path = tmp_path / "toy.yaml"
    path.write_text(TOY)
    loaded = load_model(path)
    return loaded.spec, loaded.compile()


def _toy_table() -> pd.DataFrame:
    # Two sessions; session 2 lists its rows out of order and has a help row between.
    rows = [
        (1, 0, "mid", 2.0, 0, 0.2, 0.0),
        (1, 1, "end", 4.0, 1, 0.6, 0.5),
        (1, 2, "end", 1.0, 0, -0.4, np.nan),
        (2, 1, "help", np.nan, np.nan, np.nan, np.nan),
        (2, 2, "end", 3.0, 0, 0.8, 0.1),
        (2, 0, "mid", 2.0, 1, 0.0, -0.2),
    ]
    frame = pd.DataFrame(
        rows, columns=["session", "index", "kind", "input.u", "input.flag", "belief.u", "goal.g"]
    )
    frame.insert(0, "participant", "p")
    frame["episode"] = 0
    frame["time"] = frame["index"].astype(float)
    return frame


def test_points_sessions_and_hidden_resets(toy: Any) -> None:
    spec, model = toy
    data = build_dataset(model, spec, _toy_table())
    assert data.n_points == 5  # the help row is not a data point
    assert data.session_start.tolist() == [0, 3, 5]
    assert data.origin.index.tolist() == [0, 1, 2, 0, 2]  # sorted within session 2
    assert data.normalization == {"input.u": 4.0}  # the maximum over every row with inputs
    assert data.reset[:, model.slot("belief.h")].tolist() == [-1, 1, -1, 1, -1]
    assert data.targets().tolist() == [False, True, True, False, True]


def test_one_step_residuals_by_hand(toy: Any) -> None:
    spec, model = toy
    data = build_dataset(model, spec, _toy_table())
    theta = model.parameter_vector(
        {
            "rpk.u <- input.u : slope": 1.5,
            "goal.g <- belief.u": 0.4,
            "goal.g <- belief.h": -0.3,
            "intention.g : threshold": 0.5,
        }
    )
    residuals = Residuals(data, CostSpec())(theta)[0]
    # Window from point k-1, one synchronous iteration: goal = 0.5 * goal[k-1]
    # + 0.4 * belief_u[k-1] - 0.3 * h[k-1]; belief_u = 1.5 * u[k] / 4 (normalized by max 4).
    # Point 2's goal is unanswered: it is not scored.
    windows = [  # u[k], (belief_u, goal, h) at k-1, targets (belief_u, goal) at k
        (4.0, (0.2, 0.0, -1), (0.6, 0.5)),
        (1.0, (0.6, 0.5, 1), (-0.4, None)),
        (3.0, (0.0, -0.2, 1), (0.8, 0.1)),
    ]
    expected = []
    for u, (belief_prev, goal_prev, h_prev), (target_belief, target_goal) in windows:
        expected.append(1.5 * u / 4 - target_belief)
        if target_goal is not None:
            expected.append(0.5 * goal_prev + 0.4 * belief_prev - 0.3 * h_prev - target_goal)
    assert residuals.tolist() == pytest.approx(expected, abs=1e-12)


def test_free_run_cost_equals_a_simulation(toy: Any) -> None:
    spec, model = toy
    data = build_dataset(model, spec, _toy_table())
    theta = model.parameter_vector(
        {"rpk.u <- input.u : slope": 0.7, "goal.g <- belief.u": 0.2, "goal.g <- belief.h": 0.1},
        require_all=False,
    )
    got = Residuals(data, CostSpec(free_run=True)).sse(theta)[0]
    expected = 0.0
    for first, end in [(0, 3), (3, 5)]:
        start = state_vector(model, {"belief.u": data.measured[first, model.slot("belief.u")]})
        start[model.slot("goal.g")] = data.measured[first, model.slot("goal.g")]
        start[model.slot("belief.h")] = data.reset[first, model.slot("belief.h")]
        run = simulate(
            model, theta, data.raw_inputs[first + 1 : end], initial=start,
            normalization=data.normalization,
        )  # fmt: skip
        predicted = run.values[0, 0][:, model.measured_slots]
        errors = predicted - data.measured[first + 1 : end][:, model.measured_slots]
        expected += float(np.nansum(errors**2))
    assert got == pytest.approx(expected, abs=1e-12)


def test_parts_split_the_entries_by_point(toy: Any) -> None:
    spec, model = toy
    data = build_dataset(model, spec, _toy_table())
    train = np.array([False, True, False, False, True])
    residuals = Residuals(data, CostSpec(), {"train": train, "test": ~train})
    theta = model.nominal
    assert residuals.size("train") + residuals.size("test") == residuals.size("all") == 5
    total = residuals.sse(theta, "train") + residuals.sse(theta, "test")
    assert total == pytest.approx(residuals.sse(theta))


def test_jacobian_against_central_differences(toy: Any) -> None:
    spec, model = toy
    data = build_dataset(model, spec, _toy_table())
    residuals = Residuals(data, CostSpec(horizon=2, step_weights=(0.75, 0.25)))
    free = FreeParameters.of(model, [p for p in model.estimated_ids if "threshold" not in p])
    z = np.array([[1.2, 0.3, -0.6], [2.0, -1.0, 0.9]])  # the second at the slope's bound
    _matches_central_differences(residuals, free, z, residuals.size(), 1e-6)


def _matches_central_differences(
    residuals: Residuals, free: FreeParameters, z: np.ndarray, rows: int, tolerance: float
) -> None:
    base, jac = jacobian(residuals, free, z)
    assert jac.shape == (len(z), rows, z.shape[1])
    for n in range(len(z)):
        assert base[n] == pytest.approx(residuals(free.theta(z[n]))[0])
        for i in range(z.shape[1]):
            h = np.zeros(z.shape[1])
            h[i] = 1e-6
            numeric = (residuals(free.theta(z[n] + h)) - residuals(free.theta(z[n] - h)))[0] / 2e-6
            assert jac[n, :, i] == pytest.approx(numeric, abs=tolerance)


def test_errors_name_the_row(toy: Any) -> None:
    spec, model = toy
    table = _toy_table()
    table.loc[4, "input.u"] = np.nan
    table["_source"] = "p.csv"
    with pytest.raises(DataError, match=r"p\.csv:6: input 'input.u'"):
        build_dataset(model, spec, table)
    two = _toy_table()
    two.loc[0, "participant"] = "q"
    with pytest.raises(DataError, match="one participant"):
        build_dataset(model, spec, two)


def test_a_constant_or_empty_measured_variable_is_an_error(toy: Any) -> None:
    spec, model = toy
    table = _toy_table()
    table["goal.g"] = 0.3
    with pytest.raises(DataError, match=r"'goal.g' has the same answer \(0.3\)"):
        build_dataset(model, spec, table)
    table["goal.g"] = np.nan
    with pytest.raises(DataError, match=r"'goal.g' has no answer"):
        build_dataset(model, spec, table)


@pytest.mark.parametrize(
    "cost", [CostSpec(horizon=2, step_weights=(0.75, 0.25)), CostSpec(free_run=True)]
)
def test_sensitivity_jacobian_matches_central_differences(toy: Any, cost: CostSpec) -> None:
    spec, model = toy
    data = build_dataset(model, spec, _toy_table())
    fd = Residuals(data, cost, jacobian_method="finite_differences")
    exact = Residuals(data, cost, jacobian_method="sensitivities")
    free = FreeParameters.of(model, [p for p in model.estimated_ids if "threshold" not in p])
    z = np.array([[1.2, 0.3, -0.6], [2.0, -1.0, 0.9]])
    base, jac = jacobian(exact, free, z)
    assert np.array_equal(base, jacobian(fd, free, z)[0])
    assert np.array_equal((base, jac)[1], sensitivity_jacobian(fd, free, z)[1])
    for n in range(2):
        for i in range(3):
            h = np.zeros(3)
            h[i] = 1e-6
            numeric = (fd(free.theta(z[n] + h)) - fd(free.theta(z[n] - h)))[0] / 2e-6
            assert jac[n, :, i] == pytest.approx(numeric, abs=1e-6)


TOY_PRIORS = """\
priors:
  "rpk.u <- input.u : slope": {type: logNormal, parameters: [0, 0.5]}
  goal.g <- belief.u: {type: normal, parameters: [0.2, 0.1]}
  goal.g <- belief.h: {type: laplace, parameters: [-0.1, 0.2]}
  "* : threshold": {type: uniform, parameters: [0, 1]}
"""


@pytest.fixture
def toy_with_priors(tmp_path: Path) -> Any:
    path = tmp_path / "toy.yaml"
    # A log prior needs a positive lower bound.
    path.write_text(TOY.replace("bounds: [0, 2]", "bounds: [0.1, 2]") + TOY_PRIORS)
    loaded = load_model(path)
    model = loaded.compile()
    return model, build_dataset(model, loaded.spec, _toy_table())


def test_prior_penalty_rows_by_hand(toy_with_priors: Any) -> None:
    model, data = toy_with_priors
    theta = model.parameter_vector(
        {
            "rpk.u <- input.u : slope": 1.5,
            "goal.g <- belief.u": 0.4,
            "goal.g <- belief.h": -0.3,
            "intention.g : threshold": 0.5,
        }
    )
    plain = Residuals(data, CostSpec())
    penalized = Residuals(data, CostSpec(prior_penalty=True))
    # logNormal: (ln x - mu) / sigma; normal: (x - mu) / sigma; Laplace: d^2 * 2 / (b *
    # sqrt(d^2 + (b / 10)^2)) squared; the uniform adds no row.
    d, b = -0.3 - (-0.1), 0.2
    rows = [math.log(1.5) / 0.5, (0.4 - 0.2) / 0.1]
    laplace_square = 2 * d * d / (b * math.sqrt(d * d + (b / 10) ** 2))
    assert penalized(theta)[0, -3:-1].tolist() == pytest.approx(rows, abs=1e-12)
    assert penalized(theta)[0, -1] ** 2 == pytest.approx(laplace_square, rel=1e-12)
    assert penalized(theta).shape[1] == plain(theta).shape[1] + 3
    assert penalized.data_sse(theta)[0] == pytest.approx(plain.sse(theta)[0], abs=1e-15)
    expected = plain.sse(theta)[0] + sum(r * r for r in rows) + laplace_square
    assert penalized.sse(theta)[0] == pytest.approx(expected, rel=1e-12)
    # Far from its location a Laplace row squared is 2 |d| / b (the density's -2 log).
    far = theta.copy()
    far[model.parameter_ids.index("goal.g <- belief.h")] = 0.9
    assert penalized(far)[0, -1] ** 2 == pytest.approx(2 * 1.0 / b, rel=2e-3)


@pytest.mark.parametrize("method", ["sensitivities", "finite_differences"])
def test_prior_penalty_jacobian_against_central_differences(
    toy_with_priors: Any, method: Any
) -> None:
    model, data = toy_with_priors
    residuals = Residuals(data, CostSpec(prior_penalty=True), jacobian_method=method)
    free = FreeParameters.of(model, [p for p in model.estimated_ids if "threshold" not in p])
    z = np.array([[1.2, 0.3, -0.6], [0.4, -0.2, -0.1]])  # the second at the Laplace's location
    _matches_central_differences(residuals, free, z, residuals.size() + 3, 1e-5)
