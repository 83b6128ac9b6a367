"""ModelState: a run continued step by step is the one long run, keep_last inputs included."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from test_simulate import TOY, VALUES, _write

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.simulate import ModelState, input_matrix, simulate


@pytest.fixture
def keep_last_toy(tmp_path: Path) -> CompiledModel:
    document = copy.deepcopy(TOY)
    document["variables"]["input.effort"].update(
        {"access": "keep_last", "captured_by": "input.seen"}
    )
    document["variables"]["input.seen"] = {
        "concept": "seen",
        "type": "boolean",
        "recorded_only": True,
    }
    return load_model(_write(tmp_path, document)).compile()


ROWS = [
    {"effort": np.nan, "praise": 0, "seen": 1},
    {"effort": 2.0, "praise": 0, "seen": 1},
    {"effort": 9.0, "praise": 1, "seen": 0},  # not captured: 2.0 is held
    {"effort": np.nan, "praise": 1, "seen": 1},
    {"effort": 3.0, "praise": 0, "seen": 1},
    {"effort": 5.0, "praise": 1, "seen": 0},
]


def test_stepping_the_state_equals_one_run(keep_last_toy: CompiledModel) -> None:
    model = keep_last_toy
    theta = model.parameter_vector(VALUES)
    raw = input_matrix(model, ROWS)
    normalization = {"input.effort": 4.0}
    whole = simulate(model, theta, raw, normalization=normalization).values[0, 0]
    state = ModelState.start(model, normalization)
    for k in range(len(raw)):
        step = simulate(model, theta, raw[k : k + 1], from_state=state)
        state = state.after(model, raw[k : k + 1], step.values[0, 0, -1])
        # bit for bit: the same operations in the same order
        assert step.values[0, 0, -1].tolist() == whole[k].tolist()
    column = model.inputs.ids.index("input.effort")
    assert state.held[column] == 3.0  # 5.0 came without a capture


def test_a_batch_of_continuations_from_one_state(keep_last_toy: CompiledModel) -> None:
    model = keep_last_toy
    theta = model.parameter_vector(VALUES)
    raw = input_matrix(model, ROWS)
    state = ModelState.start(model, {"input.effort": 4.0})
    first = simulate(model, theta, raw[:3], from_state=state)
    state = state.after(model, raw[:3], first.values[0, 0, -1])
    tails = np.stack([raw[3:], raw[3:][::-1]])
    batch = simulate(model, theta, tails, from_state=state).values[0]
    for r, tail in enumerate(tails):
        alone = simulate(
            model, theta, np.concatenate([raw[:3], tail]), normalization={"input.effort": 4.0}
        )
        assert batch[r].tolist() == alone.values[0, 0, 3:].tolist()


def test_a_reset_sets_states_and_nan_keeps_them(keep_last_toy: CompiledModel) -> None:
    model = keep_last_toy
    state = ModelState.start(model, {})
    reset = state.with_values(model, {"emotion.tired": 0.4, "goal.rest": float("nan")})
    assert reset.x[model.slot("emotion.tired")] == 0.4
    assert reset.x[model.slot("goal.rest")] == state.x[model.slot("goal.rest")]


def test_from_state_excludes_initial(keep_last_toy: CompiledModel) -> None:
    model = keep_last_toy
    theta = model.parameter_vector(VALUES)
    state = ModelState.start(model, {})
    raw = input_matrix(model, ROWS)
    with pytest.raises(ParameterError, match="from_state"):
        simulate(model, theta, raw, from_state=state, initial=state.x)
