"""The shipped chess/Nao model against the authors' trajectories (../shared/golden, 1e-9)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel, compile_model
from mmm_toolkit.simulate import (
    input_matrix,
    prediction_errors,
    reset_array,
    simulate,
    state_vector,
    teacher_forced,
)

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / "models" / "chess_nao.yaml"
GOLDEN_DIR = Path(os.environ.get("MMM_GOLDEN_DIR", REPO.parent / "shared" / "golden"))
TOLERANCE = 1e-9

#: The authors' configurations as variants of the shipped model (golden/README.md).
CONFIG_VARIANTS: dict[str, tuple[str, ...]] = {
    "DEFAULT": (),
    "SIMPLEST": ("simplified",),
    "DEFAULT_BIAS": ("bias_bored",),
    "SIMPLEST_W_BIAS": ("simplified", "bias_bored"),
    "NO_SW_BIAS": ("bias_bored", "no_scheduled_weights"),
    "SIMPLEST_NO_SW_BIAS": ("simplified", "bias_bored", "no_scheduled_weights"),
    "SIMPLEST_W_BIAS_SLOW": ("simplified", "bias_bored", "slow"),
    "SIMPLEST_NO_SW_BIAS_SLOW": ("simplified", "bias_bored", "no_scheduled_weights", "slow"),
    "COG_SW": ("all_scheduled_weights",),
    "COG_NO_SW": ("no_scheduled_weights",),
    "PER_LIN": ("linear_perception",),
}


def _case_files() -> list[Any]:
    directory = GOLDEN_DIR / "chess_nao" if (GOLDEN_DIR / "chess_nao").is_dir() else GOLDEN_DIR
    files = sorted(directory.glob("*.json")) if directory.is_dir() else []
    if not files:
        reason = f"no golden cases in {GOLDEN_DIR} (set MMM_GOLDEN_DIR or put shared/ beside)"
        return [pytest.param(None, id="no-golden-cases", marks=pytest.mark.skip(reason=reason))]
    cases = [json.loads(path.read_text()) for path in files]
    return [pytest.param(case, id=str(case["id"])) for case in cases]


_COMPILED: dict[tuple[str, ...], CompiledModel] = {}


def _compiled(config: str) -> CompiledModel:
    variants = CONFIG_VARIANTS[config]
    if variants not in _COMPILED:
        loaded = load_model(MODEL, variants)
        _COMPILED[variants] = compile_model(loaded.spec, loaded.diagram(), variants)
    return _COMPILED[variants]


def _check_self_weight(model: CompiledModel, case: dict[str, Any]) -> None:
    goal = model.parameter_ids.index("goal : self_weight")
    emotion = model.parameter_ids.index("emotion : self_weight")
    assert model.nominal[goal] == model.nominal[emotion] == case["self_weight"]
    assert model.iterations == case["cognition_iterations_per_step"]


def _compare(expected: dict[str, Any], row: dict[str, Any], step: int) -> list[str]:
    errors = []
    for variable_id, value in expected.items():
        got = row[variable_id]
        if isinstance(value, bool):
            if bool(got) is not value:
                errors.append(f"step {step} {variable_id}: {got} != {value}")
        elif not abs(float(got) - float(value)) <= TOLERANCE:
            errors.append(f"step {step} {variable_id}: {got!r} != {value!r}")
    return errors


@pytest.mark.parametrize("case", _case_files())
def test_golden_case(case: dict[str, Any]) -> None:
    model = _compiled(case["config"])
    _check_self_weight(model, case)
    theta = model.parameter_vector({**case["parameters"], **case["thresholds"]})
    steps = case["steps"]
    assert set(case["parameters"]) == set(model.estimated_ids) - set(case["thresholds"])
    inputs = input_matrix(model, [step["inputs"] for step in steps])
    resets = {i: step["reset"] for i, step in enumerate(steps) if step["reset"]}
    reset_values, reset_mask = reset_array(model, resets, len(steps))
    result = simulate(
        model,
        theta,
        inputs,
        initial=state_vector(model, case["initial_state"]),
        reset_values=reset_values,
        reset_mask=reset_mask,
        normalization=case["normalization"],
    )
    rows = [{str(k): v for k, v in row.items()} for row in result.frame().to_dict("records")]
    errors = [e for i, step in enumerate(steps) for e in _compare(step["expected"], rows[i], i + 1)]
    assert not errors, "\n".join(errors[:20])
    if "one_step_sse" in case:
        _check_one_step_sse(model, theta, inputs, case)


def _check_one_step_sse(
    model: CompiledModel, theta: np.ndarray, inputs: np.ndarray, case: dict[str, Any]
) -> None:
    """Data point k is the reset before golden step k+1; its inputs are those of step k."""
    steps = case["steps"]
    measured = np.full((len(steps), len(model.slots)), np.nan)
    for k, step in enumerate(steps):
        for variable_id, value in step["reset"].items():
            measured[k, model.slot(variable_id)] = value
    point_inputs = np.vstack([inputs[:1], inputs[:-1]])
    predictions = teacher_forced(
        model, theta, point_inputs, measured, normalization=case["normalization"]
    )
    expected = case["one_step_sse"]
    assert list(model.measured_ids) == expected["measured_variables"]
    cost = prediction_errors(model, predictions, measured)
    assert cost.shape == (1,)
    assert abs(cost[0] - expected["value"]) <= TOLERANCE
