"""Draws of declared distributions by inverse transform (``scipy.stats`` quantiles).

Each draw takes one uniform number: for a fixed uniform, a count or value moves monotonically
with its parameters, so a change of the participant's state changes a draw only where it must.
"""

from __future__ import annotations

from collections.abc import Mapping

from scipy import stats

from mmm_toolkit.environment.spec import (
    Bernoulli,
    Constant,
    Distribution,
    LogNormal,
    Normal,
    Poisson,
    Uniform,
    evaluate,
)
from mmm_toolkit.errors import ContextError

#: Uniforms are kept off 0 and 1, where quantiles are infinite.
_EDGE = 1e-12


def draw(distribution: Distribution, u: float, x: Mapping[str, float]) -> float:
    """The value of `distribution` at cumulative probability `u`, its parameters at `x`."""
    q = min(max(u, _EDGE), 1.0 - _EDGE)
    if isinstance(distribution, Constant):
        return evaluate(distribution.value, x)
    if isinstance(distribution, Poisson):
        mean = evaluate(distribution.mean, x)
        return 0.0 if mean <= 0 else float(stats.poisson.ppf(q, mean))
    if isinstance(distribution, Bernoulli):
        p = min(max(evaluate(distribution.p, x), 0.0), 1.0)
        return float(stats.bernoulli.ppf(q, p))
    if isinstance(distribution, Uniform):
        low, high = evaluate(distribution.low, x), evaluate(distribution.high, x)
        return low + (high - low) * q
    if isinstance(distribution, Normal):
        sd = _positive(evaluate(distribution.sd, x), "normal", "sd")
        return float(stats.norm.ppf(q, loc=evaluate(distribution.mean, x), scale=sd))
    assert isinstance(distribution, LogNormal)
    median = _positive(evaluate(distribution.median, x), "lognormal", "median")
    sigma = _positive(evaluate(distribution.sigma, x), "lognormal", "sigma")
    return float(stats.lognorm.ppf(q, sigma, scale=median))


def _positive(value: float, name: str, parameter: str) -> float:
    if not value > 0:
        raise ContextError(
            f"the {name} distribution's {parameter} is {value:g} here; it must be > 0 "
            "(an exp form keeps it positive)"
        )
    return value
