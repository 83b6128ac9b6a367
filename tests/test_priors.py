"""Parameter priors: resolution by id, element and pattern; draws against scipy's truncated
distributions; the cohort draw under `prior` and `uniform`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY_MODEL
from scipy import stats

from mmm_toolkit.api import load_model
from mmm_toolkit.participants import DrawRule, draw_candidates
from mmm_toolkit.priors import ModelPriors, ParameterPrior
from mmm_toolkit.spec.model import Scale
from mmm_toolkit.spec.parameters import Group, ParameterInfo
from mmm_toolkit.spec.priors import Prior, PriorType, prior_of

REPO = Path(__file__).resolve().parents[1]
CHESS = REPO / "models" / "chess_nao.yaml"
VARIANTS = ["simplified", "bias_bored"]


def _info(
    lower: float, upper: float, kind: str, a: float, b: float, scale: str = "lin"
) -> ParameterInfo:
    prior = Prior(type=PriorType(kind), parameters=(a, b))
    return ParameterInfo("p", Group.COGNITION, lower, lower, upper, Scale(scale), True, (), prior)


def _draws(info: ParameterInfo, n: int = 20_000) -> np.ndarray:
    prior = ParameterPrior.of(info)
    assert prior is not None
    return prior.draw(np.random.default_rng(3).random(n), info.lower, info.upper)


def test_an_id_wins_over_its_element_and_the_element_over_a_pattern() -> None:
    normal = Prior(type=PriorType.NORMAL, parameters=(0.0, 1.0))
    laplace = Prior(type=PriorType.LAPLACE, parameters=(0.0, 1.0))
    uniform = Prior(type=PriorType.UNIFORM, parameters=(0.0, 1.0))
    priors = {
        "goal.* <- *": uniform,
        "goal.g <- belief.b": laplace,
        "goal.g <- belief.b [neg]": normal,
    }
    assert prior_of("goal.g <- belief.b [neg]", "goal.g <- belief.b", priors) == (
        "goal.g <- belief.b [neg]",
        normal,
    )
    assert prior_of("goal.g <- belief.b [pos]", "goal.g <- belief.b", priors) == (
        "goal.g <- belief.b",
        laplace,
    )
    assert prior_of("goal.h <- emotion.e", "goal.h <- emotion.e", priors) == (
        "goal.* <- *",
        uniform,
    )
    # Brackets are literal in a pattern, not a character class.
    assert prior_of("goal : self_weight", "goal", {"goal.[a] *": uniform}) is None


def test_truncated_normal_draws_follow_scipy() -> None:
    draws = _draws(_info(0.0, 1.0, "normal", 0.2, 0.3))
    expected = stats.truncnorm((0.0 - 0.2) / 0.3, (1.0 - 0.2) / 0.3, loc=0.2, scale=0.3)
    assert draws.min() >= 0.0 and draws.max() <= 1.0
    assert draws.mean() == pytest.approx(expected.mean(), abs=0.01)
    assert draws.std() == pytest.approx(expected.std(), abs=0.01)


def test_log_normal_draws_are_normal_in_the_logarithm() -> None:
    draws = _draws(_info(0.1, 10.0, "logNormal", 0.5, 0.4))
    low, high = (math.log(0.1) - 0.5) / 0.4, (math.log(10.0) - 0.5) / 0.4
    expected = stats.truncnorm(low, high, loc=0.5, scale=0.4)
    assert np.log(draws).mean() == pytest.approx(expected.mean(), abs=0.01)
    assert np.log(draws).std() == pytest.approx(expected.std(), abs=0.01)


def test_parameter_scale_priors_live_on_the_search_scale() -> None:
    draws = _draws(_info(0.1, 10.0, "parameterScaleUniform", -1.0, 0.0, "log10"))
    assert draws.min() >= 0.1 and draws.max() <= 1.0
    assert np.log10(draws).mean() == pytest.approx(-0.5, abs=0.01)  # uniform in log10
    laplace = _draws(_info(-1.0, 1.0, "laplace", 0.5, 0.1))
    assert np.median(laplace) == pytest.approx(0.5, abs=0.01)
    assert np.mean(np.abs(laplace - 0.5)) == pytest.approx(0.1, abs=0.005)


def test_priors_reach_the_compiled_model_under_variants() -> None:
    model = load_model(CHESS, VARIANTS).compile()
    priors = {model.parameters[i].id: model.parameters[i].prior for i in model.estimated}
    # The variant's own prior (bias_bored adds its linkage with a prior).
    added = priors["bias.game_difficulty <- emotion.bored"]
    assert added is not None and added.parameters[0] < 0
    # A removed goal's priors are gone with it, and validation does not complain.
    assert not any(pid.startswith("goal.get_help") for pid in priors)
    # Perception keeps its uniform draw (no prior there).
    assert priors["rpk.game_difficulty <- input.n_hints : slope"] is None


def test_the_prior_draw_follows_the_theory_and_leaves_the_other_parameters_alone() -> None:
    model = load_model(CHESS, VARIANTS).compile()
    prior = draw_candidates(model, DrawRule(draw="prior"), np.random.default_rng(7), 2000)
    uniform = draw_candidates(model, DrawRule(draw="uniform"), np.random.default_rng(7), 2000)
    with_prior = ModelPriors.of(model).index
    others = np.setdiff1d(model.estimated, with_prior)
    assert np.array_equal(prior[:, others], uniform[:, others])
    bored_when_easy = model.parameter_ids.index("emotion.bored <- belief.game_difficulty [neg]")
    # normal(-0.1, 0.03) truncated to [-0.5, 0.5]: hardly ever positive.
    assert prior[:, bored_when_easy].mean() == pytest.approx(-0.1, abs=0.003)
    assert (prior[:, bored_when_easy] < 0).mean() > 0.99
    # The uniform draw: random signs, within the memory-shrunk box 0.5 * 0.1 ** 0.7.
    assert (uniform[:, bored_when_easy] < 0).mean() == pytest.approx(0.5, abs=0.05)
    assert np.abs(uniform[:, bored_when_easy]).max() <= 0.5 * 0.1**0.7 + 1e-12
    thresholds = model.decision.threshold_param
    assert np.array_equal(prior[:, thresholds], uniform[:, thresholds])


def test_a_model_without_priors_draws_as_before(tmp_path: Path) -> None:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_MODEL)
    model = load_model(path).compile()
    assert len(ModelPriors.of(model)) == 0
    prior = draw_candidates(model, DrawRule(draw="prior"), np.random.default_rng(1), 50)
    uniform = draw_candidates(model, DrawRule(draw="uniform"), np.random.default_rng(1), 50)
    assert np.array_equal(prior, uniform)
