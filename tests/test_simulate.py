"""The compiled model and simulation on small models whose results are computed by hand."""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml

from mmm_toolkit.api import load_model
from mmm_toolkit.compile import CompiledModel, kernels
from mmm_toolkit.errors import DataError, ParameterError
from mmm_toolkit.simulate import (
    decide,
    input_matrix,
    participant_maxima,
    perceive,
    prediction_errors,
    reset_array,
    simulate,
    state_vector,
    teacher_forced,
)

ASK = {"text": "how much?"}
TOY: dict[str, Any] = {
    "mmm": 1,
    "model": {"name": "toy"},
    "variables": {
        "input.effort": {"concept": "effort", "normalize": "participant_max"},
        "input.praise": {"concept": "praise", "type": "boolean"},
        "rpk.load": {"concept": "load"},
        "pk.load": {"concept": "perceived load"},
        "bias.load": {"concept": "bias on load"},
        "belief.load": {"concept": "load is high", "measured": True, "question": ASK},
        "goal.rest": {"concept": "wants rest", "measured": True, "initial": 0.2, "question": ASK},
        "emotion.tired": {"concept": "tired", "measured": True, "initial": -0.1, "question": ASK},
        "constant.stamina": {"concept": "stamina", "value": 1},
        "intention.rest": {"concept": "intends to rest"},
        "intention.push": {"concept": "intends to push on"},
        "action.rest": {"concept": "rests"},
        "action.push": {"concept": "pushes on"},
    },
    "perception": {
        "reasoning": {
            "rpk.load <- input.effort": {
                "family": "exponential",
                "amplitude": {"bounds": [-2, 0]},
                "decay": {"bounds": [0.1, 10], "scale": "log10"},
                "offset": 1,
            },
            "rpk.load <- input.praise": {"family": "boolean", "if_true": -0.5, "if_false": 0.1},
        }
    },
    "cognition": {
        "iterations_per_step": 2,
        "self_weights": {"belief": 0, "goal": 0.9, "emotion.tired": 0.8},
        "default_bounds": {"pk": [0, 1], "bias": [-1, 1], "goal": [-1, 1], "emotion": [-1, 1]},
        "linkages": {
            "pk.load <- rpk.load": "estimate",
            "pk.load <- bias.load": 1,
            "belief.load <- pk.load": 1,
            "bias.load <- emotion.tired": "estimate",
            "goal.rest <- emotion.tired": "estimate",
            "goal.rest <- belief.load": {
                "schedule": {
                    "source_breakpoints": [-0.5, 0.5],
                    "source_labels": ["lo", "mid", "hi"],
                }
            },
            "emotion.tired <- belief.load": {
                "schedule": {"source_breakpoints": [0], "target_breakpoints": [0]}
            },
            "emotion.tired <- constant.stamina": "estimate",
        },
    },
    "decision": {
        "intentions": {
            "intention.rest": {"terms": {"goal.rest": 1}, "threshold": {"bounds": [-1, 1]}},
            "intention.push": {
                "terms": {"goal.rest": -1, "belief.load": 0.5},
                "offset": 0.1,
                "threshold": {"bounds": [-1, 1]},
            },
        },
        "actions": {"action.rest": "intention.rest", "action.push": "intention.push"},
    },
}

VALUES = {
    "rpk.load <- input.effort : amplitude": -0.7,
    "rpk.load <- input.effort : decay": 1.3,
    "pk.load <- rpk.load": 0.6,
    "bias.load <- emotion.tired": 0.4,
    "goal.rest <- emotion.tired": 0.3,
    "goal.rest <- belief.load [lo]": -0.2,
    "goal.rest <- belief.load [mid]": 0.1,
    "goal.rest <- belief.load [hi]": 0.5,
    "emotion.tired <- belief.load [s0, t0]": 0.11,
    "emotion.tired <- belief.load [s0, t1]": 0.12,
    "emotion.tired <- belief.load [s1, t0]": 0.21,
    "emotion.tired <- belief.load [s1, t1]": 0.22,
    "emotion.tired <- constant.stamina": -0.05,
    "intention.rest : threshold": 0.1,
    "intention.push : threshold": 0.0,
}


def _write(tmp_path: Path, document: dict[str, Any]) -> Path:
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


@pytest.fixture
def toy(tmp_path: Path) -> CompiledModel:
    return load_model(_write(tmp_path, TOY)).compile()


def _reference_step(state: dict[str, float], effort: float, praise: bool) -> dict[str, float]:
    """The step rules of reference-semantics.md written out for the toy model."""
    s = dict(state)
    rpk = (-0.7 * math.exp(-1.3 * effort) + 1) + (-0.5 if praise else 0.1)
    pk = 0.6 * rpk + s["bias"]
    for _ in range(2):
        belief = pk
        b, tired, rest = s["belief"], s["tired"], s["rest"]
        rest_w = -0.2 if b < -0.5 else (0.1 if b < 0.5 else 0.5)
        tired_w = {(0, 0): 0.11, (0, 1): 0.12, (1, 0): 0.21, (1, 1): 0.22}[
            (int(b >= 0), int(tired >= 0))
        ]
        s["rest"] = 0.9 * rest + 0.3 * tired + rest_w * b
        s["tired"] = 0.8 * tired + tired_w * b - 0.05
        s["belief"] = belief
        s["bias"] = 0.4 * s["tired"]
    return {**s, "rpk": rpk, "pk": pk}


def test_free_run_matches_hand_computation(toy: CompiledModel) -> None:
    theta = toy.parameter_vector(VALUES)
    raw = np.array([[2.0, 0], [4.0, 1], [0.0, 0], [1.0, 1]])
    result = simulate(toy, theta, raw, normalization={"input.effort": 4.0})
    state = {"belief": 0.0, "rest": 0.2, "tired": -0.1, "bias": 0.4 * -0.1}
    frame = result.frame()
    for step, (effort, praise) in enumerate(raw):
        state = _reference_step(state, effort / 4.0, bool(praise))
        row = frame.iloc[step]
        assert row["rpk.load"] == pytest.approx(state["rpk"], abs=1e-12)
        assert row["pk.load"] == pytest.approx(state["pk"], abs=1e-12)
        assert row["belief.load"] == pytest.approx(state["belief"], abs=1e-12)
        assert row["goal.rest"] == pytest.approx(state["rest"], abs=1e-12)
        assert row["emotion.tired"] == pytest.approx(state["tired"], abs=1e-12)
        assert row["bias.load"] == pytest.approx(state["bias"], abs=1e-12)
        assert row["intention.rest"] == (state["rest"] > 0.1)
        push = -state["rest"] + 0.5 * state["belief"] + 0.1
        assert row["intention.push"] == (push > 0.0)
        assert row["action.push"] == row["intention.push"]
    assert result.normalization == {"input.effort": 4.0}


def test_batches_equal_separate_calls(toy: CompiledModel) -> None:
    rng = np.random.default_rng(3)
    lower, upper = toy.bounds()
    sets = toy.with_estimated(rng.uniform(lower, upper, size=(5, len(lower))))
    runs = rng.random((3, 6, 2)) * [3, 1]
    runs[..., 1] = runs[..., 1] > 0.5
    norm = {"input.effort": 3.0}
    together = simulate(toy, sets, runs, normalization=norm).values
    for b in range(5):
        for r in range(3):
            alone = simulate(toy, sets[b], runs[r], normalization=norm).values[0, 0]
            np.testing.assert_array_equal(together[b, r], alone)


def test_resets_impose_states_and_nan_keeps(toy: CompiledModel) -> None:
    theta = toy.parameter_vector(VALUES)
    raw = np.array([[1.0, 0], [1.0, 0], [1.0, 0]])
    values, mask = reset_array(toy, {1: {"goal.rest": 0.7}}, 3)
    with_reset = simulate(toy, theta, raw, reset_values=values, reset_mask=mask).frame()
    free = simulate(toy, theta, raw).frame()
    assert with_reset.iloc[0]["goal.rest"] == free.iloc[0]["goal.rest"]
    before = {
        "belief": free.iloc[0]["belief.load"],
        "rest": 0.7,
        "tired": free.iloc[0]["emotion.tired"],
        "bias": free.iloc[0]["bias.load"],
    }
    expected = _reference_step(before, 1.0 / 1.0, False)
    assert with_reset.iloc[1]["goal.rest"] == pytest.approx(expected["rest"], abs=1e-12)
    assert with_reset.iloc[1]["emotion.tired"] == pytest.approx(expected["tired"], abs=1e-12)


def test_teacher_forcing_restarts_every_window(toy: CompiledModel) -> None:
    theta = toy.parameter_vector(VALUES)
    rng = np.random.default_rng(5)
    raw = np.column_stack([rng.random(6) * 2, rng.random(6) > 0.5])
    measured = np.full((6, len(toy.slots)), np.nan)
    measured[:, toy.state_slots] = rng.uniform(-1, 1, (6, len(toy.state_slots)))
    norm = participant_maxima(toy, raw)
    predictions = teacher_forced(toy, theta, raw, measured, horizon=2, normalization=norm)
    assert predictions.shape == (1, 4, 2, len(toy.slots))
    for window in range(1, 5):
        values, mask = reset_array(
            toy,
            {0: dict(zip(toy.state_ids, measured[window - 1, toy.state_slots], strict=True))},
            2,
        )
        alone = simulate(
            toy,
            theta,
            raw[window : window + 2],
            reset_values=values,
            reset_mask=mask,
            normalization=norm,
        ).values[0, 0]
        np.testing.assert_allclose(predictions[0, window - 1], alone, atol=1e-14)
    cost = prediction_errors(toy, predictions, measured, weights=[0.75, 0.25])
    slots = toy.measured_slots
    manual = sum(
        w * np.sum((predictions[0, k - 1, h, slots] - measured[k + h, slots]) ** 2)
        for k in range(1, 5)
        for h, w in enumerate([0.75, 0.25])
    )
    assert cost[0] == pytest.approx(manual, rel=1e-12)


def test_keep_last_access_holds_the_last_captured_value(tmp_path: Path) -> None:
    document = copy.deepcopy(TOY)
    document["variables"]["input.effort"].update(
        {"access": "keep_last", "captured_by": "input.seen"}
    )
    document["variables"]["input.seen"] = {
        "concept": "seen",
        "type": "boolean",
        "recorded_only": True,
    }
    model = load_model(_write(tmp_path, document)).compile()
    raw = input_matrix(
        model,
        [
            {"effort": np.nan, "praise": 0, "seen": 1},
            {"effort": 2.0, "praise": 0, "seen": 1},
            {"effort": 9.0, "praise": 0, "seen": 0},
            {"effort": np.nan, "praise": 1, "seen": 1},
            {"effort": 3.0, "praise": 1, "seen": 1},
        ],
    )
    perceived = perceive(model, raw)
    column = model.inputs.ids.index("input.effort")
    assert perceived[:, column].tolist() == [0.0, 2.0, 2.0, 2.0, 3.0]


def test_pk_each_iteration_sees_the_new_bias(tmp_path: Path) -> None:
    document = copy.deepcopy(TOY)
    document["cognition"]["update_order"] = "pk_each_iteration"
    (tmp_path / "each").mkdir()
    model = load_model(_write(tmp_path / "each", document)).compile()
    authors = load_model(_write(tmp_path, TOY)).compile()
    raw = np.array([[1.0, 0.0]])
    new = simulate(model, model.parameter_vector(VALUES), raw).frame().iloc[0]
    old = simulate(authors, authors.parameter_vector(VALUES), raw).frame().iloc[0]
    # Iteration 1 from belief 0, tired -0.1: tired = 0.8 * -0.1 + 0.21 * 0 - 0.05 = -0.13,
    # so the bias that iteration 2's pk sees is 0.4 * -0.13 instead of 0.4 * -0.1.
    assert old["pk.load"] == pytest.approx(0.6 * old["rpk.load"] + 0.4 * -0.1, abs=1e-12)
    assert new["pk.load"] == pytest.approx(0.6 * new["rpk.load"] + 0.4 * -0.13, abs=1e-12)
    assert new["belief.load"] == new["pk.load"]


def _selected(tmp_path: Path, selection: str, threshold: float) -> tuple[np.ndarray, list[bool]]:
    document = copy.deepcopy(TOY)
    document["decision"]["selection"] = selection
    model = load_model(_write(tmp_path, document)).compile()
    values = dict(
        VALUES, **{"intention.rest : threshold": threshold, "intention.push : threshold": threshold}
    )
    initial = state_vector(model, {"goal.rest": -0.5, "belief.load": 0.9})
    result = simulate(
        model, model.parameter_vector(values), np.array([[0.0, 1.0]]), initial=initial
    )
    margins = result.intention_values[0, 0, 0] - threshold
    return margins, result.actions[0, 0, 0].tolist()


@pytest.mark.parametrize("selection", ["one_to_one", "at_most_one", "exactly_one"])
def test_action_selection_when_both_intentions_are_active(tmp_path: Path, selection: str) -> None:
    margins, actions = _selected(tmp_path, selection, -0.9)
    assert (margins > 0).all()
    best = [i == int(np.argmax(margins)) for i in range(2)]
    assert actions == ([True, True] if selection == "one_to_one" else best)


@pytest.mark.parametrize("selection", ["one_to_one", "at_most_one", "exactly_one"])
def test_action_selection_when_no_intention_is_active(tmp_path: Path, selection: str) -> None:
    margins, actions = _selected(tmp_path, selection, 0.99)
    assert (margins < 0).all()
    best = [i == int(np.argmax(margins)) for i in range(2)]
    assert actions == (best if selection == "exactly_one" else [False, False])


def test_parameter_vector_errors(toy: CompiledModel) -> None:
    with pytest.raises(ParameterError, match="unknown parameter"):
        toy.parameter_vector({**VALUES, "goal.rest <- nothing": 1.0})
    partial = dict(VALUES)
    del partial["pk.load <- rpk.load"]
    with pytest.raises(ParameterError, match=re.escape("pk.load <- rpk.load")):
        toy.parameter_vector(partial)
    assert toy.parameter_vector(partial, require_all=False).shape == (len(toy.parameters),)


def test_search_scale_round_trip(toy: CompiledModel) -> None:
    lower, upper = toy.bounds()
    middle = (lower + upper) / 2
    np.testing.assert_allclose(toy.from_search_scale(toy.to_search_scale(middle)), middle)
    decay = toy.estimated_ids.index("rpk.load <- input.effort : decay")
    assert toy.to_search_scale(middle)[decay] == pytest.approx(math.log10(middle[decay]))


def test_inputs_must_be_complete(toy: CompiledModel) -> None:
    with pytest.raises(DataError, match=re.escape("input.praise")):
        input_matrix(toy, [{"effort": 1.0}])
    with pytest.raises(
        DataError, match=re.escape("input 'input.effort' is missing or not a number at row 1")
    ):
        perceive(toy, np.array([[np.nan, 0.0]]))
    with pytest.raises(DataError, match="positive"):
        perceive(toy, np.array([[1.0, 0.0]]), {"input.effort": 0.0})


def test_study_normalization_replaces_zero_by_one(toy: CompiledModel) -> None:
    assert participant_maxima(toy, np.array([[0.0, 1.0], [0.0, 0.0]])) == {"input.effort": 1.0}
    assert participant_maxima(toy, np.array([[2.5, 1.0], [4.0, 0.0]])) == {"input.effort": 4.0}


def test_horizon_weights_must_match_the_horizon(toy: CompiledModel) -> None:
    theta = toy.parameter_vector(VALUES)
    raw = np.array([[1.0, 0.0]] * 4)
    measured = np.zeros((4, len(toy.slots)))
    predictions = teacher_forced(toy, theta, raw, measured, horizon=2)
    with pytest.raises(DataError, match="3 horizon weights for a horizon of 2"):
        prediction_errors(toy, predictions, measured, weights=[0.5, 0.3, 0.2])


def test_unmeasured_points_do_not_score(toy: CompiledModel) -> None:
    theta = toy.parameter_vector(VALUES)
    raw = np.array([[1.0, 0.0]] * 3)
    measured = np.full((3, len(toy.slots)), np.nan)
    measured[:, toy.state_slots] = 0.0
    full = prediction_errors(toy, teacher_forced(toy, theta, raw, measured), measured)[0]
    measured[2, toy.slot("goal.rest")] = np.nan
    predictions = teacher_forced(toy, theta, raw, measured)
    partial = prediction_errors(toy, predictions, measured)[0]
    assert partial == pytest.approx(full - predictions[0, 1, 0, toy.slot("goal.rest")] ** 2)


def _chains(n: int) -> dict[str, Any]:
    """n independent chains input -> rpk -> pk -> belief -> goal -> intention -> action."""
    variables: dict[str, Any] = {}
    document: dict[str, Any] = {
        "mmm": 1,
        "model": {"name": f"chains{n}"},
        "variables": variables,
        "perception": {"reasoning": {}},
        "cognition": {"self_weights": {"belief": 0.5, "goal": 0.5}, "linkages": {}},
        "decision": {"intentions": {}, "actions": {}},
    }
    for i in range(n):
        for kind in ("input", "rpk", "pk", "belief", "goal", "intention", "action"):
            variables[f"{kind}.c{i}"] = {"concept": f"{kind} {i}"}
        document["perception"]["reasoning"][f"rpk.c{i} <- input.c{i}"] = {
            "family": "affine",
            "slope": 1,
        }
        links = document["cognition"]["linkages"]
        links.update({f"pk.c{i} <- rpk.c{i}": 1, f"belief.c{i} <- pk.c{i}": 1})
        links[f"goal.c{i} <- belief.c{i}"] = 1
        document["decision"]["intentions"][f"intention.c{i}"] = {
            "terms": {f"goal.c{i}": (i + 1) / n, f"belief.c{i}": -1},
            "offset": 0.25,
            "threshold": 0.1 * (i % 3),
        }
        document["decision"]["actions"][f"action.c{i}"] = f"intention.c{i}"
    return document


def test_decisions_of_a_model_with_many_variables(tmp_path: Path) -> None:
    n = 60  # 420 variables, 60 intentions of two terms each
    model = load_model(_write(tmp_path, _chains(n))).compile()
    rng = np.random.default_rng(7)
    values = rng.normal(size=(2, 3, 4, len(model.slots)))
    theta = np.stack([model.nominal, model.nominal])
    theta[1] *= 2  # a second set: every weight, offset and threshold doubled
    intention_values, intentions, actions = decide(model, theta, values)
    for i in range(n):
        goal, belief = (
            values[..., model.slot(f"goal.c{i}")],
            values[..., model.slot(f"belief.c{i}")],
        )
        scale = np.array([1.0, 2.0])[:, None, None]
        expected = scale * ((i + 1) / n * goal - belief + 0.25)
        column = model.decision.intention_ids.index(f"intention.c{i}")
        np.testing.assert_allclose(intention_values[..., column], expected, rtol=1e-12)
        assert (intentions[..., column] == (expected > scale * 0.1 * (i % 3))).all()
    assert (actions == intentions).all()  # one_to_one


def test_one_long_run_uses_the_serial_kernel(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The parallel kernel spreads (set, run) jobs over threads; one job cannot be spread."""
    model = load_model(_write(tmp_path, TOY)).compile()
    calls: list[int] = []
    parallel = kernels._parallel_kernel

    def spy(n_jobs: int, arguments: Any) -> None:
        calls.append(n_jobs)
        parallel(n_jobs, arguments)

    monkeypatch.setattr(kernels, "_parallel_kernel", spy)
    theta = model.nominal
    long_run = np.ones((kernels.PARALLEL_WORK * 4, len(model.inputs.ids)))
    simulate(model, theta, long_run)
    assert calls == []
    two_runs = np.ones((2, kernels.PARALLEL_WORK, len(model.inputs.ids)))
    both = simulate(model, theta, two_runs)
    assert calls == [2]
    one = simulate(model, theta, two_runs[0])
    np.testing.assert_array_equal(both.values[:, :1], one.values)


def test_inputs_from_text_booleans_numbers_and_gaps(tmp_path: Path) -> None:
    model = load_model(_write(tmp_path, TOY)).compile()
    frame = pd.DataFrame(
        {
            "effort": pd.Series([" 2.5", "x", None, "3"], dtype=object),
            "praise": pd.Series(["TRUE", " false ", True, 0], dtype=object),
        }
    )
    raw = input_matrix(model, frame)
    effort, praise = (model.inputs.ids.index(f"input.{n}") for n in ("effort", "praise"))
    np.testing.assert_array_equal(raw[:, effort], [2.5, np.nan, np.nan, 3.0])
    np.testing.assert_array_equal(raw[:, praise], [1.0, 0.0, 1.0, 0.0])


def test_a_model_without_intentions_decides_nothing(tmp_path: Path) -> None:
    document = copy.deepcopy(TOY)
    document["decision"] = {}
    for variable_id in [
        v for v in document["variables"] if v.split(".")[0] in ("intention", "action")
    ]:
        del document["variables"][variable_id]
    model = load_model(_write(tmp_path, document)).compile()
    result = simulate(model, model.nominal, np.ones((3, len(model.inputs.ids))))
    assert result.intention_values.shape == (1, 1, 3, 0)
    assert result.actions.shape == (1, 1, 3, 0)
