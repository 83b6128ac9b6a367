"""Per-mode step maps against the kernel, hand-computed spectral radii, reachability, LMI."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from stability_models import GENERAL_MODEL, LOOP_MODEL

from mmm_toolkit.api import LoadedModel, load_model
from mmm_toolkit.compile import CompiledModel
from mmm_toolkit.control.lyapunov import Transition, certificate
from mmm_toolkit.control.modes import StepMaps, spectral_radius
from mmm_toolkit.control.stability import STABLE, UNSTABLE, analyse
from mmm_toolkit.simulate import simulate

SHIPPED = Path(__file__).resolve().parents[2] / "models" / "chess_nao.yaml"


def _load(tmp_path: Path, text: str) -> LoadedModel:
    path = tmp_path / "model.yaml"
    path.write_text(text, encoding="utf-8")
    return load_model(path)


def _random_sets(model: CompiledModel, rng: np.random.Generator, count: int) -> np.ndarray:
    lower, upper = model.bounds()
    z = rng.uniform(model.to_search_scale(lower), model.to_search_scale(upper), (count, len(lower)))
    return model.with_estimated(model.from_search_scale(z))


def _kernel_steps(
    model: CompiledModel, theta: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Two kernel steps from a random state: (the slots after step 1, after step 2)."""
    raw = rng.uniform(0, 1, (2, len(model.inputs.ids)))
    raw[:, model.inputs.boolean] = rng.integers(0, 2, (2, int(model.inputs.boolean.sum())))
    start = model.initial_x.copy()
    start[model.state_slots] = rng.uniform(-1.5, 1.5, len(model.state_slots))
    values = simulate(model, theta, raw, initial=start, normalization={}).values[0, 0]
    return values[0], values[1]


def _agree_with_kernel(model: CompiledModel, seed: int, sets: int) -> int:
    """Asserts the maps against kernel steps; returns how many steps stayed in one mode."""
    rng = np.random.default_rng(seed)
    single = 0
    for theta in _random_sets(model, rng, sets):
        before, after = _kernel_steps(model, theta, rng)
        maps = StepMaps(model, theta)
        start = before.copy()
        rpk = model.perception.rpk_slots
        start[rpk] = after[rpk]  # rational reasoning of step 2 (the map's input)
        modes, stepped = maps.stage_modes(start)
        np.testing.assert_allclose(stepped, after, rtol=1e-12, atol=1e-12)
        if len(set(modes)) == 1:
            single += 1
            np.testing.assert_allclose(
                maps.step_matrix(modes[0]) @ start, after, rtol=1e-12, atol=1e-12
            )
            carried = maps.carried
            affine = maps.step_matrix(modes[0])[carried] @ np.where(
                np.isin(np.arange(len(start)), carried), 0.0, start
            )
            np.testing.assert_allclose(
                maps.step(modes[0]) @ start[carried] + affine,
                after[carried],
                rtol=1e-12,
                atol=1e-12,
            )
    return single


@pytest.mark.parametrize("variants", [(), ("all_scheduled_weights",), ("bias_bored", "slow")])
def test_one_affine_step_is_one_kernel_step_on_the_shipped_model(variants: tuple[str, ...]) -> None:
    model = load_model(SHIPPED, variants).compile()
    assert _agree_with_kernel(model, seed=len(variants), sets=60) >= 10


def test_one_affine_step_is_one_kernel_step_with_every_feature(tmp_path: Path) -> None:
    model = _load(tmp_path, GENERAL_MODEL).compile()
    assert model.pk_each_iteration and model.iterations == 3
    assert _agree_with_kernel(model, seed=7, sets=80) >= 10


def _loop_theta(model: CompiledModel, bias: float, neg: float, pos: float) -> np.ndarray:
    return model.parameter_vector(
        {"bias.x <- emotion.e": bias, "emotion.e <- belief.x [neg]": neg,
         "emotion.e <- belief.x [pos]": pos}
    )  # fmt: skip


def test_spectral_radii_by_hand(tmp_path: Path) -> None:
    model = _load(tmp_path, LOOP_MODEL).compile()
    maps = StepMaps(model, _loop_theta(model, bias=1.0, neg=-0.2, pos=1.0))
    by_cell = dict(zip([m[0] for m in maps.modes], maps.modes, strict=True))
    # [[0, 1], [1, 0.5]]: l^2 - 0.5 l - 1 = 0; [[0, 1], [-0.2, 0.5]]: |l|^2 = 0.2
    assert spectral_radius(maps.step(by_cell[1])) == pytest.approx((0.5 + math.sqrt(4.25)) / 2)
    assert spectral_radius(maps.step(by_cell[0])) == pytest.approx(math.sqrt(0.2))
    # The paper's W misses the loop through the bias: only the self weight 0.5 is left.
    assert spectral_radius(maps.paper_w(by_cell[1])) == pytest.approx(0.5)


def test_the_paper_w_of_the_chess_model_is_its_self_weight() -> None:
    loaded = load_model(SHIPPED)
    model = loaded.compile()
    for theta in _random_sets(model, np.random.default_rng(3), 5):
        maps = StepMaps(model, theta)
        for mode in maps.modes:
            assert spectral_radius(maps.paper_w(mode)) == pytest.approx(0.9)


def test_a_mode_no_input_reaches_does_not_make_the_verdict(tmp_path: Path) -> None:
    loaded = _load(tmp_path, LOOP_MODEL)
    model = loaded.compile()
    # belief = x + 0.1 e with x in [0, 1] and e >= 0: never negative; [neg] is unstable.
    theta = _loop_theta(model, bias=0.1, neg=8.0, pos=0.2)
    report = analyse(loaded.spec, model, theta)
    by_mode = {m.mode: m for m in report.modes}
    negative, positive = by_mode["belief.x < 0"], by_mode["belief.x >= 0"]
    assert negative.spectral_radius > 1 and not negative.reachable
    assert positive.spectral_radius < 1 and positive.reachable
    assert report.verdict == STABLE and report.certified
    assert report.selector_bounds["belief.x"][0] == pytest.approx(0.0)
    # Inputs down to -1 reach it, and it holds the trajectory: x = -1 puts the mode's
    # equilibrium at belief = -x / 0.6 > 0, outside the cell, so every state in it escapes.
    wider = analyse(loaded.spec, model, theta, input_ranges={"input.x": (-1.0, 1.0)})
    assert wider.verdict == UNSTABLE
    assert {m.mode: m.persistent for m in wider.modes}["belief.x < 0"]
    values = simulate(model, theta, np.full((40, 1), -1.0), normalization={}).values
    assert abs(values[0, 0, -1, model.slot("belief.x")]) > 1e3  # and the free run diverges


def test_a_common_lyapunov_function_is_found_and_verified() -> None:
    rotation = 0.9 * np.array([[math.cos(1.0), -math.sin(1.0)], [math.sin(1.0), math.cos(1.0)]])
    found = certificate(
        "test", 1, [Transition(rotation, 0, 0), Transition(np.diag([0.5, -0.7]), 0, 0)]
    )
    assert found.found
    p = found.matrices[0]
    for a in (rotation, np.diag([0.5, -0.7])):
        assert np.linalg.eigvalsh(a.T @ p @ a - p).max() < 0
    assert np.linalg.eigvalsh(p).min() >= 1 - 1e-6


def test_no_common_lyapunov_function_when_switching_diverges() -> None:
    # Each map is nilpotent (spectral radius 0), but their product has spectral radius 4.
    up, down = np.array([[0.0, 2.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [2.0, 0.0]])
    assert spectral_radius(up @ down) == pytest.approx(4.0)
    none = certificate("test", 1, [Transition(up, 0, 0), Transition(down, 0, 0)])
    assert not none.found


def test_periodic_form_certifies_stage_maps_whose_step_is_stable() -> None:
    # Stage 1 doubles, stage 2 shrinks by 4: no P for stage 1 alone, but the step halves.
    grow, shrink = np.diag([2.0, 2.0]), np.diag([0.25, 0.25])
    periodic = certificate("periodic", 2, [Transition(grow, 0, 1), Transition(shrink, 1, 0)])
    assert periodic.found
