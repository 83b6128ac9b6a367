"""Forward sensitivities against central finite differences and the value kernel."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel, kernels
from mmm_toolkit.compile.sensitivities import run_with_tangents
from mmm_toolkit.errors import ParameterError

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
VARIANTS = [(), ("simplified", "bias_bored"), ("all_scheduled_weights",), ("linear_perception",)]


def _case(model: CompiledModel, seed: int, n_steps: int) -> tuple[np.ndarray, ...]:
    """Random sets in the bounds, random inputs, states reset at step 0 and at random steps."""
    rng = np.random.default_rng(seed)
    lower, upper = model.bounds()
    theta = model.with_estimated(lower + rng.random((3, lower.size)) * (upper - lower))
    n_runs, n_slots = 4, len(model.slots)
    perceived = rng.random((n_runs, n_steps, len(model.inputs.ids)))
    perceived[..., model.inputs.boolean] = rng.random((n_runs, n_steps)).round()[..., None]
    initial = np.broadcast_to(model.initial_x, (n_runs, n_slots)).copy()
    reset_values = np.full((n_runs, n_steps, n_slots), np.nan)
    mask = rng.random((n_runs, n_steps)) < 0.3
    mask[:2, 0] = True  # teacher-forced windows; runs 2-3 may start free
    states = model.state_slots
    reset_values[:, :, states] = rng.uniform(-1, 1, (n_runs, n_steps, states.size))
    reset_values[~mask] = np.nan
    reset_values[mask, states[0]] = np.nan  # a reset that keeps one state's value
    return theta, perceived, initial, reset_values, mask


def _central(model: CompiledModel, case: tuple[np.ndarray, ...], p: int) -> np.ndarray:
    theta, *rest = case
    h = 1e-6
    up, down = theta.copy(), theta.copy()
    up[:, p] += h
    down[:, p] -= h
    result: np.ndarray = (kernels.run(model, up, *rest) - kernels.run(model, down, *rest)) / (2 * h)
    return result


def _check(model: CompiledModel, seed: int, n_steps: int) -> None:
    case = _case(model, seed, n_steps)
    wrt = model.estimated
    values, tangents = run_with_tangents(model, case[0], wrt, *case[1:])
    assert np.array_equal(values, kernels.run(model, *case))
    assert tangents.shape == (*values.shape, wrt.size)
    for column, p in enumerate(wrt):
        np.testing.assert_allclose(tangents[..., column], _central(model, case, p), atol=1e-6)


@pytest.mark.parametrize("variants", VARIANTS, ids=lambda v: "+".join(v) or "complete")
def test_tangents_match_central_differences_on_the_shipped_model(variants: tuple[str, ...]) -> None:
    model = load_model(MODEL, variants).compile()
    _check(model, seed=len(variants), n_steps=1)  # one-step teacher-forced windows
    _check(model, seed=10 + len(variants), n_steps=6)  # multi-step runs with resets


TOY = """\
mmm: 1
model: {name: toy}
variables:
  input.u: {concept: u}
  input.v: {concept: v}
  input.flag: {concept: flag, type: boolean}
  rpk.u: {concept: reasoned u}
  pk.u: {concept: perceived u}
  bias.u: {concept: bias}
  belief.u: {concept: believed u, measured: true, question: {text: "u?"}}
  goal.g: {concept: a goal, measured: true, question: {text: "g?"}}
  emotion.e: {concept: an emotion, measured: true, question: {text: "e?"}}
  intention.g: {concept: intends g}
  action.g: {concept: does g}
perception:
  reasoning:
    rpk.u <- input.u: {family: affine, slope: {bounds: [0, 2]}, intercept: {bounds: [-1, 1]}}
    rpk.u <- input.v:
      family: exponential
      amplitude: {bounds: [-2, 0]}
      decay: {bounds: [0.1, 10], scale: log10}
      offset: {bounds: [-1, 1]}
    rpk.u <- input.flag: {family: boolean, if_true: {bounds: [0, 1]}, if_false: {bounds: [-1, 0]}}
cognition:
  iterations_per_step: 3
  update_order: pk_each_iteration
  self_weights: {goal: {bounds: [0, 1]}, emotion: 0.5}
  default_bounds: {emotion: [-0.5, 0.5]}
  linkages:
    pk.u <- rpk.u: {bounds: [0, 1]}
    pk.u <- bias.u: 1
    bias.u <- emotion.e: {bounds: [-1, 1]}
    belief.u <- pk.u: 1
    emotion.e <- belief.u: {schedule: sign}
    goal.g <- belief.u: {bounds: [-1, 1]}
    goal.g <- emotion.e: {bounds: [-1, 1]}
decision:
  intentions:
    intention.g: {terms: {goal.g: 1}, threshold: {bounds: [-2, 2], initial: 0.5}}
  actions: {action.g: intention.g}
"""


def test_tangents_with_pk_each_iteration_and_every_term_family(tmp_path: Path) -> None:
    path = tmp_path / "toy.yaml"
    path.write_text(TOY)
    model = load_model(path).compile()
    assert model.pk_each_iteration
    _check(model, seed=1, n_steps=1)
    _check(model, seed=2, n_steps=5)


def test_only_the_chosen_parameters_are_differentiated() -> None:
    model = load_model(MODEL).compile()
    case = _case(model, seed=3, n_steps=2)
    wrt = model.estimated[[4, 0]]
    _, tangents = run_with_tangents(model, case[0], wrt, *case[1:])
    for column, p in enumerate(wrt):
        np.testing.assert_allclose(tangents[..., column], _central(model, case, p), atol=1e-6)
    with pytest.raises(ParameterError, match="only once"):
        run_with_tangents(model, case[0], wrt[[0, 0]], *case[1:])
