"""Tests at the boundaries: >= against >, equal bounds, halves, precedence, one problem once.

Expectations are derived by hand from the documented rules (model-format.md, the docstrings of
Schedule, Intention and AnswerModel), with values exact in binary floating point, so that a
mutation of a comparison (>= to >, < to <=) or of a lookup order changes a result.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY_MODEL, TINY_PARAMETERS

from mmm_toolkit.api import load_model
from mmm_toolkit.compile.model import CompiledModel
from mmm_toolkit.data.sessions import Scale, validate_sessions
from mmm_toolkit.errors import DataError, ParameterError, Problem, Severity
from mmm_toolkit.files import parameter_theta, read_parameters
from mmm_toolkit.participants import AnswerModel
from mmm_toolkit.simulate import (
    input_matrix,
    perceive,
    reset_array,
    simulate,
    state_vector,
    teacher_forced,
)
from mmm_toolkit.spec.loader import parse_document
from mmm_toolkit.validate import validate_document

# One step, one iteration: each state after step 1 is computed from the values before it.
EDGES = """\
mmm: 1
model: {name: edges}
variables:
  input.u: {concept: u}
  rpk.u: {concept: u}
  pk.u: {concept: u}
  belief.b: {concept: b, measured: true, question: {text: b}}
  goal.g: {concept: g, measured: true, question: {text: g}}
  emotion.e: {concept: e, measured: true, question: {text: e}}
  emotion.f: {concept: f, measured: true, question: {text: f}}
  intention.up: {concept: above}
  intention.down: {concept: below}
  action.up: {concept: acts above}
  action.down: {concept: acts below}
perception:
  reasoning:
    rpk.u <- input.u: {family: affine, slope: 1}
cognition:
  iterations_per_step: 1
  self_weights: {emotion: 0.5, emotion.e: 0.25}
  linkages:
    pk.u <- rpk.u: 1
    belief.b <- pk.u: 1
    emotion.e <- belief.b:
      schedule: {source_breakpoints: [0.5], source_labels: [lo, hi]}
      pieces: {lo: 1, hi: 3}
    goal.g <- belief.b:
      schedule: {target_breakpoints: [0.25], target_labels: [lo, hi]}
      pieces: {"s0, lo": 1, "s0, hi": 3}
    emotion.f <- belief.b: 1
decision:
  intentions:
    intention.up: {terms: {belief.b: 1}, threshold: 0.5}
    intention.down: {terms: {belief.b: 1}, comparison: "<", threshold: 0.5}
  actions: {action.up: intention.up, action.down: intention.down}
"""


@pytest.fixture(scope="module")
def edges(tmp_path_factory: pytest.TempPathFactory) -> CompiledModel:
    path = tmp_path_factory.mktemp("edges") / "edges.yaml"
    path.write_text(EDGES, encoding="utf-8")
    return load_model(path).compile()


def _step(model: CompiledModel, u: float, **before: float) -> dict[str, float]:
    """Every variable after one step from the states `before` (belief_b=..., ...)."""
    state = {name.replace("_", ".", 1): value for name, value in before.items()}
    result = simulate(
        model,
        model.nominal,
        np.array([[u]]),
        initial=state_vector(model, state),
        normalization={},
    )
    return {str(k): float(v) for k, v in result.frame().iloc[0].items()}


# --- scheduled weights: a value at a breakpoint takes the piece above -----------------------


def test_a_source_exactly_at_its_breakpoint_takes_the_piece_above(edges: CompiledModel) -> None:
    # emotion.e = 0.25 * e + w(b) * b with b = 0.5 at the breakpoint: w = hi = 3.
    assert _step(edges, 0.0, belief_b=0.5)["emotion.e"] == 1.5
    assert _step(edges, 0.0, belief_b=0.375)["emotion.e"] == 0.375  # below: lo = 1


def test_a_target_exactly_at_its_breakpoint_takes_the_piece_above(edges: CompiledModel) -> None:
    # goal.g = w(g) * b, g = 0.25 at the target breakpoint: w = hi = 3, b = 0.5.
    assert _step(edges, 0.0, belief_b=0.5, goal_g=0.25)["goal.g"] == 1.5
    assert _step(edges, 0.0, belief_b=0.5, goal_g=0.125)["goal.g"] == 0.5


# --- self weights: the variable's own entry before its kind's ---------------------------------


def test_a_self_weight_by_variable_id_wins_over_the_kind(edges: CompiledModel) -> None:
    after = _step(edges, 0.0, belief_b=0.0, emotion_e=1.0, emotion_f=1.0)
    assert after["emotion.e"] == 0.25  # emotion.e: 0.25, not emotion: 0.5
    assert after["emotion.f"] == 0.5  # no entry of its own: the kind's


def test_a_self_weight_that_is_the_first_parameter_counts(tmp_path: Path) -> None:
    # Parameter index 0 is a real index (-1 marks "no self weight"): no reasoning terms, so
    # the self weight of goal.g comes first in the parameter table.
    path = tmp_path / "first.yaml"
    path.write_text(
        "mmm: 1\nmodel: {name: first}\nvariables:\n"
        "  goal.g: {concept: g, initial: 1}\n  constant.c: {concept: c, value: 1}\n"
        "cognition:\n  iterations_per_step: 1\n  self_weights: {goal.g: 0.5}\n"
        "  linkages: {goal.g <- constant.c: 0.25}\n",
        encoding="utf-8",
    )
    model = load_model(path).compile()
    assert model.parameter_ids[0] == "goal.g : self_weight"
    result = simulate(model, model.nominal, np.zeros((1, 0)))
    assert result.frame()["goal.g"].tolist() == [0.5 * 1 + 0.25 * 1]


# --- inputs: the first column is a column, text booleans, the horizon ----------------------

HELD = """\
mmm: 1
model: {name: held}
variables:
  input.seen: {concept: captured now, type: boolean}
  input.u: {concept: u, access: keep_last, captured_by: input.seen}
  rpk.u: {concept: u}
perception:
  reasoning:
    rpk.u <- input.u: {family: affine, slope: 1}
"""


@pytest.fixture(scope="module")
def held(tmp_path_factory: pytest.TempPathFactory) -> CompiledModel:
    path = tmp_path_factory.mktemp("held") / "held.yaml"
    path.write_text(HELD, encoding="utf-8")
    return load_model(path).compile()


def test_a_capture_flag_in_the_first_column_holds_values(held: CompiledModel) -> None:
    assert held.inputs.ids.index("input.seen") == 0  # index 0 is a flag, -1 is none
    raw = input_matrix(held, [{"seen": 1, "u": 2.0}, {"seen": 0, "u": 9.0}, {"seen": 1, "u": 3.0}])
    assert perceive(held, raw, {})[:, 1].tolist() == [2.0, 2.0, 3.0]


def test_text_booleans_are_one_and_zero(held: CompiledModel) -> None:
    rows = pd.DataFrame({"seen": ["true", " FALSE ", "True"], "u": [1.0, 2.0, 3.0]})
    assert input_matrix(held, rows)[:, 0].tolist() == [1.0, 0.0, 1.0]


def test_teacher_forcing_needs_more_points_than_the_horizon(held: CompiledModel) -> None:
    inputs = np.array([[1.0, 1.0], [1.0, 2.0]])
    measured = np.full((2, len(held.slots)), np.nan)
    with pytest.raises(DataError, match="horizon 2 needs more than 2 data points"):
        teacher_forced(held, held.nominal, inputs, measured, horizon=2, normalization={})
    one = teacher_forced(held, held.nominal, inputs, measured, horizon=1, normalization={})
    assert one.shape == (1, 1, 1, len(held.slots))


def test_a_reset_after_the_last_step_is_refused(edges: CompiledModel) -> None:
    values, mask = reset_array(edges, {1: {"belief.b": 0.5}}, 2)  # index 1: step 2 of 2
    assert mask.tolist() == [False, True] and values[1, edges.slot("belief.b")] == 0.5
    with pytest.raises(DataError, match=r"step 3, outside 1\.\.2"):
        reset_array(edges, {2: {"belief.b": 0.5}}, 2)


def test_reset_values_without_a_mask_reset_where_they_have_a_value(edges: CompiledModel) -> None:
    values, mask = reset_array(edges, {0: {"belief.b": 0.5}}, 1)
    given = simulate(edges, edges.nominal, np.zeros((1, 1)), reset_values=values, normalization={})
    implied = simulate(
        edges, edges.nominal, np.zeros((1, 1)), reset_values=values, reset_mask=mask,
        normalization={},
    )  # fmt: skip
    assert given.frame()["emotion.e"].tolist() == implied.frame()["emotion.e"].tolist() == [1.5]


# --- intentions: strictly above (or below) the threshold --------------------------------------


@pytest.mark.parametrize(
    ("u", "up", "down"),
    [(0.5, False, False), (0.625, True, False), (0.375, False, True)],
)
def test_an_intention_exactly_at_its_threshold_is_inactive(
    edges: CompiledModel, u: float, up: bool, down: bool
) -> None:
    # belief.b after the step is pk.u = rpk.u = u; both thresholds are 0.5.
    after = _step(edges, u)
    assert after["belief.b"] == u
    assert (after["intention.up"], after["intention.down"]) == (up, down)
    assert (after["action.up"], after["action.down"]) == (up, down)


# --- answers: halves round up, the ends are clipped -------------------------------------------


@pytest.mark.parametrize(
    ("x", "raw"),
    # Scale 0..4: answer (x + 1) / 2 * 4, exact for these x; x.5 goes up, also from even x.
    [(-0.75, 1.0), (-0.25, 2.0), (0.25, 3.0), (0.75, 4.0), (-1.0, 0.0), (1.0, 4.0), (1.25, 4.0)],
)
def test_half_way_answers_round_up(x: float, raw: float) -> None:
    mapped, answer = AnswerModel(noise_sd=0.0).answer(x, Scale(0, 4), np.random.default_rng(0))
    assert answer == raw
    assert mapped == (raw - 0) / 4 * 2 - 1


# --- validation at equal values ---------------------------------------------------------------


def _problems(text: str, variants: tuple[str, ...] = ()) -> list[Problem]:
    return list(validate_document(parse_document(text, "tiny.yaml"), variants).problems)


def _checks(text: str) -> list[tuple[str, Severity]]:
    return [(p.check, p.severity) for p in _problems(text)]


SLOPE = "      slope: {bounds: [0, 2]}\n"
LINKS = "    goal.g <- constant.c: estimate\n"


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (SLOPE, "      slope: {bounds: [1, 1]}\n", [("bounds", Severity.ERROR)]),
        (SLOPE, "      slope: {bounds: [0, 2], initial: 2}\n", []),
        (SLOPE, "      slope: {bounds: [0, 2], initial: 0}\n", []),
        (SLOPE, "      slope: {bounds: [0, 2], scale: log10}\n", [("log-scale", Severity.ERROR)]),
        ("    goal: 0.9\n", "    goal: 1\n", [("self-weight", Severity.WARNING)]),
        ("    goal: 0.9\n", "    goal: -1\n", [("self-weight", Severity.WARNING)]),
        ("    goal: 0.9\n", "    goal: 0.999\n", []),
        ("    range: [-1, 1]\n    measured: true\n    question: {text: how sure of x}\n",
         "    range: [1, 1]\n    initial: 1\n    measured: true\n    question: {text: x}\n", []),
        ("    question: {text: how sure of x}\n", "    question: {text: x, scale: [5, 5]}\n",
         [("answer-scale", Severity.ERROR)]),
        (LINKS, LINKS + "    goal.g <- belief.x: {schedule: {source_breakpoints: [0, 0]}}\n",
         [("breakpoints", Severity.ERROR)]),
    ],
)  # fmt: skip
def test_equal_values_at_the_edges_of_rules(
    old: str, new: str, expected: list[tuple[str, Severity]]
) -> None:
    assert TINY_MODEL.count(old) == 1
    assert _checks(TINY_MODEL.replace(old, new)) == expected


@pytest.mark.parametrize(("initial", "outside"), [(-1, False), (-1.5, True), (1.5, True)])
def test_an_initial_value_below_or_above_its_range(initial: float, outside: bool) -> None:
    text = TINY_MODEL.replace("    range: [-1, 1]\n    measured: true\n    question: {text: how",
                              f"    range: [-1, 1]\n    initial: {initial}\n    measured: true\n"
                              "    question: {text: how", 1)  # fmt: skip
    expected = [("initial-outside-range", Severity.ERROR)] if outside else []
    assert _checks(text) == expected


def test_an_input_recorded_only_is_not_reported_unused() -> None:
    spare = "  input.spare:\n    concept: kept for the record\n"
    text = TINY_MODEL.replace("  rpk.x:\n", spare + "    recorded_only: true\n  rpk.x:\n")
    assert _checks(text) == []
    assert _checks(TINY_MODEL.replace("  rpk.x:\n", spare + "  rpk.x:\n")) == [
        ("unused-variable", Severity.WARNING)
    ]


@pytest.mark.parametrize(("low", "warns"), [(0, False), (-0.5, True)])
def test_a_decay_that_can_be_zero_does_not_warn(low: float, warns: bool) -> None:
    exponential = "      family: exponential\n      amplitude: 1\n"
    text = TINY_MODEL.replace(
        "      family: affine\n" + SLOPE, exponential + f"      decay: {{bounds: [{low}, 1]}}\n"
    )
    assert _checks(text) == ([("decay", Severity.WARNING)] if warns else [])


def test_a_boolean_input_as_capture_flag_is_valid() -> None:
    keep = "  input.x:\n    concept: an input\n    access: keep_last\n    captured_by: input.flag\n"
    assert _checks(TINY_MODEL.replace("  input.x:\n    concept: an input\n", keep)) == []


def test_a_self_weight_of_exactly_one_in_bounds_warns() -> None:
    text = TINY_MODEL.replace("    goal: 0.9\n", "    goal: {bounds: [0, 1]}\n")
    assert _checks(text) == [("self-weight", Severity.WARNING)]


# --- one problem, named once ------------------------------------------------------------------


def test_a_schema_problem_of_the_base_is_named_once_with_a_variant() -> None:
    variant = "variants:\n  v:\n    replace:\n      cognition:\n        iterations_per_step: 3\n"
    text = TINY_MODEL.replace("  input.x:\n    concept: an input\n", "  input.x:\n    units: s\n")
    problems = _problems(text + variant, ("v",))
    assert [p.check for p in problems] == ["schema"]


def test_a_set_aside_state_leaves_no_knock_on_warning() -> None:
    belief = "    range: [-1, 1]\n    measured: true\n    question: {text: how sure of x}\n"
    text = TINY_MODEL.replace(belief, "    range: [-1, 1]\n    initial: .nan\n")
    assert [p.check for p in _problems(text)] == ["schema"]


def test_an_infinite_time_is_one_problem_not_also_an_order_problem() -> None:
    frame = pd.DataFrame(
        {
            "participant": ["p"] * 3,
            "session": [1, 1, 1],
            "index": [0, 1, 2],
            "episode": [0, 0, 0],
            "kind": ["mid", "end", "mid"],
            "time": [0.0, np.inf, 2.0],
        }
    )
    assert [p.check for p in validate_sessions(frame, "t.csv")] == ["data.not-finite"]
    # At the start of the session (0) and equal to the row before: both fine; below 0 is not.
    frame["time"] = [0.0, 0.0, 2.0]
    assert validate_sessions(frame, "t.csv") == []
    frame["time"] = [-0.5, 0.0, 2.0]
    assert [p.check for p in validate_sessions(frame, "t.csv")] == ["data.negative-time"]
    frame["time"] = [0.0, 1.0, 2.0]
    frame["index"] = [0, 1, 1]  # an index is strictly increasing
    assert [p.check for p in validate_sessions(frame, "t.csv")] == ["data.index-order"]


# --- parameter files: values at the bounds are inside ---------------------------------------


@pytest.mark.parametrize(
    ("slope", "threshold", "inside"),
    [(0, -2, True), (2, 2, True), (2.0001, 0, False), (1, -2.0001, False)],
)
def test_a_parameter_value_at_its_bound_is_inside(
    tmp_path: Path, slope: float, threshold: float, inside: bool
) -> None:
    model_path = tmp_path / "tiny.yaml"
    model_path.write_text(TINY_MODEL, encoding="utf-8")
    model = load_model(model_path).compile()
    path = tmp_path / "p.yaml"
    text = TINY_PARAMETERS.replace('slope": 1', f'slope": {slope}')
    path.write_text(text.replace('threshold": 0.5', f'threshold": {threshold}'), encoding="utf-8")
    if inside:
        theta = parameter_theta(model, read_parameters(path))
        assert theta[model.parameter_ids.index("intention.g : threshold")] == threshold
    else:
        with pytest.raises(ParameterError, match="lies outside its bounds"):
            parameter_theta(model, read_parameters(path))
