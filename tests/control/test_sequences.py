"""Candidate sequences predicted level by level equal one simulate() run per sequence."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
from test_controller import FINISHED, NORMALIZATION, training_frame
from test_simulate import TOY, VALUES, _write
from test_state import keep_last_toy  # noqa: F401 -- a fixture

from mmm_toolkit.api import LoadedModel, load_model
from mmm_toolkit.compile import CompiledModel, kernels
from mmm_toolkit.control.controller import Controller, Search
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.sequences import PrefixTree, predict
from mmm_toolkit.participants import DrawRule, draw_candidates
from mmm_toolkit.simulate import ModelState, perceive, simulate


def test_the_tree_of_a_few_sequences() -> None:
    sequences = np.array([[0, 1, 0], [0, 1, 2], [0, 2, 2], [3, 1, 1]])
    tree = PrefixTree.of(sequences)
    # level 0: prefixes (0) (3); level 1: (0,1) (0,2) (3,1); level 2: every sequence
    assert [r.tolist() for r in tree.representative] == [[0, 3], [0, 2, 3], [0, 1, 2, 3]]
    assert [p.tolist() for p in tree.prefix] == [[0, 0, 0, 1], [0, 0, 1, 2], [0, 1, 2, 3]]
    assert [p.tolist() for p in tree.parent] == [[0, 0], [0, 0, 1], [0, 0, 1, 2]]


def _random_state(start: ModelState, rng: np.random.Generator, slots: np.ndarray) -> ModelState:
    x = start.x.copy()
    x[slots] = rng.uniform(-1, 1, len(slots))
    return ModelState(x, start.held, start.normalization)


@pytest.mark.parametrize("horizon", [1, 2, 3])
def test_candidate_costs_equal_those_of_simulate(chess: LoadedModel, horizon: int) -> None:
    model = chess.compile()
    problem = ControlProblem.from_spec(chess.spec, model)
    lookahead = Lookahead.fit(chess.spec, problem, training_frame())
    rng = np.random.default_rng(20261216 + horizon)
    thetas = draw_candidates(model, DrawRule(), rng, 3)
    start = ModelState.start(model, NORMALIZATION)
    for theta in thetas:
        state = _random_state(start, rng, model.state_slots)
        controller = Controller(problem, lookahead, theta, Search(horizon=horizon))
        for finished, reward_allowed in ((FINISHED, True), (None, False)):
            sequences, _ = controller._every_sequence(reward_allowed)
            cost, status = controller.evaluate([state], sequences, finished)
            inputs, scored = lookahead.inputs(sequences, finished)
            result = simulate(model, theta, inputs, from_state=state)
            weights = problem.weights(horizon)
            expected = problem.cost(result.values[0][:, scored], weights)
            assert np.abs(cost - expected).max() <= 1e-12
            assert status.tolist() == problem.status(result.actions[0][:, scored]).tolist()


@pytest.fixture
def bias_chain(tmp_path: Path) -> LoadedModel:
    """The toy with a bias that reads another bias: recomputing it changes it."""
    document = copy.deepcopy(TOY)
    document["variables"]["bias.echo"] = {"concept": "echo of tiredness"}
    linkages = document["cognition"]["linkages"]
    linkages["bias.echo <- emotion.tired"] = 0.7
    linkages["bias.load <- bias.echo"] = 0.5
    return load_model(_write(tmp_path, document))


def test_a_model_state_stepped_equals_one_run(bias_chain: LoadedModel) -> None:
    model = bias_chain.compile()
    theta = model.parameter_vector(VALUES)
    raw = np.random.default_rng(4).uniform(0, 4, (5, len(model.inputs.ids)))
    normalization = {"input.effort": 4.0}
    whole = simulate(model, theta, raw, normalization=normalization).values[0, 0]
    state = ModelState.start(model, normalization)
    for k in range(len(raw)):
        step = simulate(model, theta, raw[k : k + 1], from_state=state).values[0, 0, -1]
        state = state.after(model, raw[k : k + 1], step)
        assert step.tolist() == whole[k].tolist()
    assert state.bias_current
    assert not state.with_values(model, {"emotion.tired": 0.1}).bias_current


def test_a_continued_run_equals_the_long_one(bias_chain: LoadedModel) -> None:
    model = bias_chain.compile()
    theta = model.parameter_vector(VALUES)[None, :]
    rng = np.random.default_rng(3)
    raw = rng.uniform(0, 4, (2, 6, len(model.inputs.ids)))
    perceived = perceive(model, raw, {"input.effort": 4.0})
    start = np.broadcast_to(model.initial_x, (2, len(model.slots)))
    whole = kernels.free_run(model, theta, perceived, start)
    head = kernels.free_run(model, theta, perceived[:, :3], start)
    tail = kernels.free_run(model, theta, perceived[:, 3:], head[0, :, -1], bias_current=True)
    assert tail.tolist() == whole[:, :, 3:].tolist()
    again = kernels.free_run(model, theta, perceived[:, 3:], head[0, :, -1])
    assert not np.array_equal(again, whole[:, :, 3:])  # the recomputed bias differs


def _levels_against_simulate(model: CompiledModel, rows: np.ndarray, state: ModelState) -> None:
    """Sequences of two decisions over three choices, rows (3, 3, steps, n_inputs): per
    first decision and per pair its inputs; the levels' predictions equal simulate()'s."""
    theta = model.parameter_vector(VALUES)
    sequences = np.array([[0, 0], [0, 1], [1, 0], [1, 1], [1, 2]])
    whole = np.concatenate(
        [rows[sequences[:, 0], 0], rows[sequences[:, 0], sequences[:, 1]]], axis=1
    )
    tree = PrefixTree.of(sequences)
    levels = [rows[sequences[tree.representative[0], 0], 0]]
    pairs = sequences[tree.representative[1]]
    levels.append(rows[pairs[:, 0], pairs[:, 1]])
    values = predict(model, theta, state, levels, tree)
    steps = rows.shape[2]
    expected = simulate(model, theta, whole, from_state=state).values[0][:, [steps - 1, -1]]
    assert values.tolist() == expected.tolist()


def test_levels_of_a_model_whose_bias_reads_a_bias(bias_chain: LoadedModel) -> None:
    model = bias_chain.compile()
    rows = np.random.default_rng(5).uniform(0, 4, (3, 3, 2, len(model.inputs.ids)))
    _levels_against_simulate(model, rows, ModelState.start(model, {"input.effort": 4.0}))


def test_levels_hold_the_keep_last_inputs(keep_last_toy: CompiledModel) -> None:  # noqa: F811
    model = keep_last_toy
    rng = np.random.default_rng(6)
    rows = rng.uniform(0, 4, (3, 3, 2, len(model.inputs.ids)))
    ids = model.inputs.ids
    effort, seen = ids.index("input.effort"), ids.index("input.seen")
    rows[..., seen] = rng.random(rows.shape[:-1]) < 0.5
    rows[..., effort][rng.random(rows.shape[:-1]) < 0.3] = np.nan
    rows[1, :, :, seen] = 0.0  # the second choice's level 0 captures nothing: held from before
    state = ModelState.start(model, {"input.effort": 4.0})
    before = np.zeros((1, len(ids)))
    before[0, effort], before[0, seen] = 3.5, 1.0
    state = state.after(model, before, state.x)
    assert state.held[effort] == 3.5
    _levels_against_simulate(model, rows, state)
