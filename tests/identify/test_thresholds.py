"""Decision thresholds: hand-computed cases, the exact minimum as a property, a simulated truth."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmm_toolkit.api import load_model
from mmm_toolkit.compile.model import CompiledModel
from mmm_toolkit.contexts.chess.simulation import ChessEnvironment, default_protocol
from mmm_toolkit.errors import DataError, ParameterError
from mmm_toolkit.identify.thresholds import (
    CASE_MIXED,
    CASE_NEVER_ACTIVE,
    CASE_NEVER_INACTIVE,
    ThresholdFit,
    _exact_minimum,
    fit_decision_thresholds,
    fit_thresholds,
    misclassified,
)
from mmm_toolkit.participants import (
    answer_scales,
    draw_ground_truth,
    participant_seed,
    simulate_participant,
)

MODEL = Path(__file__).resolve().parents[2] / "models" / "chess_nao.yaml"


def _fit(
    values: Sequence[float],
    observed: Sequence[float],
    sign: float = 1.0,
    bounds: tuple[float, float] = (-2.0, 2.0),
) -> ThresholdFit:
    return fit_thresholds(
        np.array(values)[:, None],
        np.array(observed)[:, None],
        np.array([sign]),
        np.array([bounds[0]]),
        np.array([bounds[1]]),
    )


# --- hand-computed cases ---------------------------------------------------------------------


def test_separable_data_land_in_the_gap_with_no_error() -> None:
    # Inactive at -0.5, -0.1, 0.2; active at 0.6, 0.9: every t in [0.2, 0.6) is exact.
    fit = _fit([-0.5, 0.6, -0.1, 0.9, 0.2], [0, 1, 0, 1, 0])
    assert 0.2 <= fit.threshold[0] < 0.6
    assert fit.threshold[0] == pytest.approx(0.4)  # the gap's midpoint
    assert fit.errors[0] == 0
    # The hinge surrogate separates too: it lies at least the margin inside the gap.
    assert 0.2 <= fit.surrogate[0] < 0.6
    assert fit.surrogate_errors[0] == 0
    assert (fit.points[0], fit.active[0], fit.cases[0]) == (5, 2, CASE_MIXED)


def test_one_overlapping_point_costs_exactly_one_error() -> None:
    # An active point at 0.1 amid the inactive ones: no threshold gets everything right.
    values = [-0.8, -0.4, 0.1, 0.3, 0.5, 0.7, 0.9]
    observed = [0, 0, 1, 0, 1, 1, 1]
    fit = _fit(values, observed)
    assert fit.errors[0] == 1
    # By hand: t in [0.3, 0.5) misclassifies only the active 0.1, t in [-0.4, 0.1) only the
    # inactive 0.3, t in [0.1, 0.3) both; every other piece more.
    assert 0.3 <= fit.threshold[0] < 0.5 or -0.4 <= fit.threshold[0] < 0.1
    assert fit.surrogate_errors[0] >= fit.errors[0]


def test_ties_go_to_the_piece_nearest_the_surrogate() -> None:
    # By hand: t in [0.0, 0.3) misclassifies only the inactive 0.4, t in [0.4, 0.9) only the
    # active 0.3; the hinge is flat between them, so the reference decides.
    values, labels = np.array([0.0, 0.3, 0.4, 0.9, 1.0]), np.array([0.0, 1, 0, 1, 1])
    assert _exact_minimum(values, labels, -2.0, 2.0, reference=0.1) == pytest.approx(0.15)
    assert _exact_minimum(values, labels, -2.0, 2.0, reference=0.8) == pytest.approx(0.65)
    assert _exact_minimum(values, labels, -2.0, 2.0, reference=0.36) == pytest.approx(0.65)


def test_less_than_comparison_is_active_below_the_threshold() -> None:
    # '<': active iff value < t. Active at -0.9, -0.6; inactive at -0.2, 0.4.
    fit = _fit([-0.9, -0.2, -0.6, 0.4], [1, 0, 1, 0], sign=-1.0)
    assert -0.6 < fit.threshold[0] <= -0.2
    assert fit.threshold[0] == pytest.approx(-0.4)
    assert fit.errors[0] == 0


def test_never_observed_active_takes_the_authors_rule() -> None:
    values = [-0.3, 0.25, 0.1, -0.7]
    fit = _fit(values, [0, 0, 0, 0])
    assert fit.threshold[0] == pytest.approx((0.25 + 1) / 2)
    assert (fit.errors[0], fit.cases[0]) == (0, CASE_NEVER_ACTIVE)
    less = _fit(values, [0, 0, 0, 0], sign=-1.0)
    assert less.threshold[0] == pytest.approx((-0.7 - 1) / 2)
    assert less.errors[0] == 0


def test_never_observed_inactive_takes_the_symmetric_rule() -> None:
    values = [-0.3, 0.25, 0.1, -0.7]
    fit = _fit(values, [1, 1, 1, 1])
    assert fit.threshold[0] == pytest.approx((-0.7 - 1) / 2)
    assert (fit.errors[0], fit.cases[0]) == (0, CASE_NEVER_INACTIVE)
    less = _fit(values, [1, 1, 1, 1], sign=-1.0)
    assert less.threshold[0] == pytest.approx((0.25 + 1) / 2)


def test_bounds_are_respected_even_when_they_cost_errors() -> None:
    # The perfect threshold lies in [0.6, 0.8); the bounds allow at most 0.5.
    values = [0.2, 0.4, 0.6, 0.8, 0.9]
    observed = [0, 0, 0, 1, 1]
    fit = _fit(values, observed, bounds=(-0.5, 0.5))
    assert -0.5 <= fit.threshold[0] <= 0.5
    assert -0.5 <= fit.surrogate[0] <= 0.5
    # Best within the bounds: t in [0.4, 0.5] misclassifies only the inactive 0.6.
    assert 0.4 <= fit.threshold[0] <= 0.5
    assert fit.errors[0] == 1
    # The authors' rule is clipped too: (0.9 + 1) / 2 is beyond 0.5.
    never = _fit(values, [0, 0, 0, 0, 0], bounds=(-0.5, 0.5))
    assert never.threshold[0] <= 0.5
    assert never.errors[0] == 3  # 0.6, 0.8 and 0.9 lie above every allowed threshold


def test_a_fixed_threshold_is_kept() -> None:
    fit = _fit([0.1, 0.3], [0, 1], bounds=(0.7, 0.7))
    assert fit.threshold[0] == 0.7
    assert fit.errors[0] == 1


def test_unobserved_points_are_left_out() -> None:
    # NaN marks an unobserved action; the wildly placed value must not matter.
    fit = _fit([0.1, 0.5, 5.0, 0.9], [0, 1, np.nan, 1])
    assert 0.1 <= fit.threshold[0] < 0.5
    assert fit.points[0] == 3


def test_intentions_are_fitted_independently_in_one_call() -> None:
    values = np.array([[0.1, 0.1], [0.5, 0.5], [0.9, 0.9]])
    observed = np.array([[0, 1], [1, 1], [1, 0]])
    fit = fit_thresholds(values, observed, np.array([1.0, -1.0]), -2 * np.ones(2), 2 * np.ones(2))
    assert fit.threshold[0] == pytest.approx(0.3)
    assert fit.threshold[1] == pytest.approx(0.7)
    assert fit.errors.tolist() == [0, 0]


def test_bad_input_is_a_typed_error() -> None:
    with pytest.raises(DataError, match="0, 1 or NaN"):
        _fit([0.1, 0.2], [0, 2])
    with pytest.raises(DataError, match="no observed action"):
        _fit([0.1, 0.2], [np.nan, np.nan])
    with pytest.raises(ParameterError, match="lower <= upper"):
        _fit([0.1, 0.2], [0, 1], bounds=(1.0, -1.0))


# --- the exact minimum, as a property ----------------------------------------------------------

points = st.lists(
    st.tuples(
        st.floats(-1, 1, allow_nan=False).map(lambda v: round(v, 2)), st.sampled_from([0.0, 1.0])
    ),
    min_size=1,
    max_size=25,
)


@settings(max_examples=60, deadline=None)
@given(
    points,
    st.sampled_from([1.0, -1.0]),
    st.floats(-1.5, 0.5).map(lambda v: round(v, 2)),
    st.floats(0.0, 1.0).map(lambda v: round(v, 2)),
)
def test_no_threshold_on_a_grid_beats_the_fit(
    data: list[tuple[float, float]], sign: float, lower: float, width: float
) -> None:
    values = np.array([[v] for v, _ in data])
    observed = np.array([[a] for _, a in data])
    upper = lower + width
    fit = fit_thresholds(values, observed, np.array([sign]), np.array([lower]), np.array([upper]))
    assert lower <= fit.threshold[0] <= upper
    assert fit.errors[0] <= fit.surrogate_errors[0]
    # Values sit on a 0.01 grid: a 0.005 grid (with the bounds) visits every piece.
    grid = np.unique(np.clip(np.r_[np.arange(-2, 2.0001, 0.005), lower, upper], lower, upper))
    counts = [misclassified(values, observed, np.array([sign]), np.array([t]))[0] for t in grid]
    assert fit.errors[0] <= min(counts)
    assert fit.errors[0] == misclassified(values, observed, np.array([sign]), fit.threshold)[0]


# --- the compiled model ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def simplified() -> CompiledModel:
    return load_model(MODEL, ("simplified", "bias_bored")).compile()


def _states(model: CompiledModel, goals: dict[str, list[float]]) -> np.ndarray:
    n = len(next(iter(goals.values())))
    states = np.full((n, len(model.slots)), np.nan)
    for variable_id, column in goals.items():
        states[:, model.slot(variable_id)] = column
    return states


def test_thresholds_by_parameter_id_from_states_and_actions(simplified: CompiledModel) -> None:
    table = simplified.decision
    assert table.action_ids == ("action.quit_game", "action.skip_puzzle")
    states = _states(
        simplified,
        {
            "goal.quit_game": [0.1, 0.8, np.nan, 0.3, -0.2],
            "goal.skip_puzzle": [0.5, -0.5, 0.2, 0.0, 0.9],
        },
    )
    # quit: active at 0.8 only (the NaN state leaves point 3 out); skip: never active, and
    # point 5's action unobserved.
    actions = np.array([[0, 0], [1, 0], [1, 0], [0, 0], [0, np.nan]], dtype=float)
    fit = fit_decision_thresholds(simplified, states, actions)
    thresholds = fit.thresholds()
    assert set(thresholds) == {
        "intention.quit_game : threshold",
        "intention.skip_puzzle : threshold",
    }
    assert thresholds["intention.quit_game : threshold"] == pytest.approx((0.3 + 0.8) / 2)
    assert thresholds["intention.skip_puzzle : threshold"] == pytest.approx((0.5 + 1) / 2)
    report = fit.as_dict()
    assert report["intention.quit_game : threshold"]["points"] == 4
    assert report["intention.skip_puzzle : threshold"]["points"] == 4
    assert report["intention.skip_puzzle : threshold"]["case"] == CASE_NEVER_ACTIVE


def test_an_action_never_observed_where_measured_is_an_error(simplified: CompiledModel) -> None:
    states = _states(simplified, {"goal.quit_game": [0.1, 0.2], "goal.skip_puzzle": [0.1, 0.2]})
    actions = np.array([[0, np.nan], [1, np.nan]])
    with pytest.raises(DataError, match=r"action\.skip_puzzle"):
        fit_decision_thresholds(simplified, states, actions)


def test_estimated_intention_weights_are_refused(write_yaml_model: Path) -> None:
    model = load_model(write_yaml_model).compile()
    states = np.zeros((3, len(model.slots)))
    with pytest.raises(ParameterError, match=r"intention\.g <- goal\.g"):
        fit_decision_thresholds(model, states, np.array([[0.0], [1.0], [0.0]]))


@pytest.fixture
def write_yaml_model(tmp_path: Path, tiny_model_text: str) -> Path:
    path = tmp_path / "weights.yaml"
    path.write_text(
        tiny_model_text.replace("terms: {goal.g: 1}", "terms: {goal.g: {bounds: [0, 2]}}")
    )
    return path


# --- a simulated participant with known truth --------------------------------------------------


@pytest.mark.parametrize("number", [2, 3])
def test_fit_classifies_a_simulated_participant_as_well_as_its_truth(number: int) -> None:
    loaded = load_model(MODEL, ("simplified", "bias_bored"))
    model = loaded.compile()
    protocol, environment = default_protocol(), ChessEnvironment()
    seed = participant_seed(2024, number)
    truth, _ = draw_ground_truth(model, protocol, environment, seed)
    participant = simulate_participant(
        truth, protocol, environment, answer_scales(loaded.spec, model), participant="p", seed=seed
    )
    true_states = participant.true_states
    action_ids = list(model.decision.action_ids)
    fit = fit_decision_thresholds(
        model,
        true_states[list(model.slots)].to_numpy(float),
        true_states[action_ids].to_numpy(float),
    )
    fitted, true = fit.thresholds(), truth.thresholds()
    assert set(fitted) == set(true)
    # The model file: each intention is its goal with weight 1, compared by '>'.
    for intention_id, action_id in zip(model.decision.intention_ids, action_ids, strict=True):
        goal = true_states[intention_id.replace("intention.", "goal.")].to_numpy(float)[:, None]
        acted = true_states[action_id].to_numpy(float)[:, None]
        parameter = f"{intention_id} : threshold"
        at = {
            name: np.array([value[parameter]]) for name, value in (("fit", fitted), ("true", true))
        }
        errors = {name: misclassified(goal, acted, np.ones(1), t)[0] for name, t in at.items()}
        assert errors["fit"] <= errors["true"] == 0
        info = model.parameters[model.parameter_ids.index(parameter)]
        assert info.lower <= fitted[parameter] <= info.upper
        # Both thresholds lie in the gap between the inactive and the active goals.
        inactive, active = goal[acted == 0], goal[acted == 1]
        gap_low = inactive.max()
        gap_high = active.min() if active.size else np.inf
        assert gap_low <= fitted[parameter] < gap_high
        assert gap_low <= true[parameter] < gap_high
        if not active.size:
            assert info.lower <= (gap_low + 1) / 2 <= info.upper
            assert fitted[parameter] == pytest.approx((gap_low + 1) / 2)


def test_a_model_without_estimated_thresholds_fits_none(
    tmp_path: Path, tiny_model_text: str
) -> None:
    fixed = "threshold: 0.5"
    path = tmp_path / "fixed.yaml"
    path.write_text(tiny_model_text.replace("threshold: {bounds: [-2, 2], initial: 0.5}", fixed))
    model = load_model(path).compile()
    fit = fit_decision_thresholds(model, np.zeros((2, len(model.slots))), np.array([[0.0], [1.0]]))
    assert fit.thresholds() == {}
