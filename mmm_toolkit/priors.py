"""The priors of a compiled model's parameters as distributions: draws and MAP penalty rows.

Each prior (see :mod:`mmm_toolkit.spec.priors`) is a uniform, normal or Laplace distribution
of y, where y is the parameter's natural value x, ln x (logNormal, logLaplace) or its search
scale value (parameterScale*), truncated to the parameter's bounds.

- Draws (:meth:`ModelPriors.draw`): inverse-CDF sampling between the CDF values of the bounds.
- Penalty (:meth:`ModelPriors.rows`): one residual row per estimated parameter with a normal
  or Laplace prior, so that the sum of squared rows is twice its negative log density (up to
  a constant and, for the log types, the Jacobian term ln x): (y - mu) / sigma for a normal;
  for a Laplace (location m, scale b) d * sqrt(2 / (b * sqrt(d^2 + delta^2))) with d = y - m,
  a smooth form of sqrt(2 |d| / b) (delta = LAPLACE_SMOOTHING * b). A uniform adds no row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats

from mmm_toolkit.spec.parameters import ParameterInfo
from mmm_toolkit.spec.priors import FORM_OF_TYPE, LOG, NATURAL, NORMAL, UNIFORM

if TYPE_CHECKING:  # validation reads ParameterPrior without loading the compiler
    from mmm_toolkit.compile.model import CompiledModel, FloatArray, IntArray

#: delta / b of the smoothed Laplace penalty: quadratic within about a tenth of b of m.
LAPLACE_SMOOTHING = 0.1


@dataclass(frozen=True)
class ParameterPrior:
    """One parameter's prior on its own scale y, with the bounds on that scale."""

    family: str  # uniform, normal, laplace
    scale: str  # natural, log or search (see spec.priors.FORM_OF_TYPE)
    log10: bool  # the parameter is searched on log10
    first: float
    second: float

    @classmethod
    def of(cls, info: ParameterInfo) -> ParameterPrior | None:
        prior = info.prior
        if prior is None:
            return None
        family, scale = FORM_OF_TYPE[prior.type]
        log10 = info.scale.value == "log10"
        return cls(family, scale, log10, *prior.parameters)

    def to_y(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.scale == LOG:
                return np.log(x)
            if self.scale == NATURAL or not self.log10:
                return x
            return np.log10(x)

    def from_y(self, y: FloatArray) -> FloatArray:
        if self.scale == LOG:
            return np.exp(y)
        if self.scale == NATURAL or not self.log10:
            return np.asarray(y, dtype=np.float64)
        return np.asarray(10.0**y, dtype=np.float64)

    def dy_dx(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        if self.scale == LOG:
            return 1.0 / x
        if self.scale == NATURAL or not self.log10:
            return np.ones_like(x)
        return 1.0 / (x * math.log(10.0))

    def distribution(self) -> stats.rv_continuous:
        """The untruncated distribution of y (scipy.stats, frozen)."""
        if self.family == UNIFORM:
            return stats.uniform(loc=self.first, scale=self.second - self.first)
        if self.family == NORMAL:
            return stats.norm(loc=self.first, scale=self.second)
        return stats.laplace(loc=self.first, scale=self.second)

    def draw(self, u: FloatArray, lower: float, upper: float) -> FloatArray:
        """Natural values for uniforms `u` in [0, 1), truncated to [lower, upper]."""
        dist = self.distribution()
        low, high = self.to_y(np.array([lower, upper]))
        c_low, c_high = float(dist.cdf(low)), float(dist.cdf(high))
        y = dist.ppf(c_low + u * (c_high - c_low))
        return np.clip(self.from_y(np.asarray(y, dtype=np.float64)), lower, upper)

    def residual_and_slope(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The penalty row at natural values x and its derivative by x (see module doc)."""
        d = self.to_y(x) - self.first
        b = self.second
        if self.family == NORMAL:
            return d / b, self.dy_dx(x) / b
        delta = LAPLACE_SMOOTHING * b
        root = np.sqrt(d * d + delta * delta)
        factor = np.sqrt(2.0 / (b * root))
        # d/dd [d * (2 / b)^(1/2) * root^(-1/2)] = factor * (1 - d^2 / (2 root^2))
        slope = factor * (1.0 - d * d / (2.0 * root * root))
        return d * factor, slope * self.dy_dx(x)


@dataclass(frozen=True)
class ModelPriors:
    """The priors of a compiled model's estimated parameters."""

    model: CompiledModel
    index: IntArray  # theta index of every estimated parameter with a prior
    priors: tuple[ParameterPrior, ...]

    @classmethod
    def of(cls, model: CompiledModel) -> ModelPriors:
        pairs = [
            (int(i), prior)
            for i in model.estimated
            if (prior := ParameterPrior.of(model.parameters[i])) is not None
        ]
        index = np.asarray([i for i, _ in pairs], dtype=np.int64)
        return cls(model, index, tuple(p for _, p in pairs))

    def __len__(self) -> int:
        return len(self.priors)

    def draw(self, theta: FloatArray, rng: np.random.Generator, skip: IntArray) -> None:
        """Replace, in place in the batch theta (B, P), every parameter with a prior by a
        draw from it, except the theta indices in `skip`."""
        skipped = set(skip.tolist())
        for i, prior in zip(self.index.tolist(), self.priors, strict=True):
            if i in skipped:
                continue
            info = self.model.parameters[i]
            theta[:, i] = prior.draw(rng.random((theta.shape[0],)), info.lower, info.upper)

    # -- the MAP penalty ----------------------------------------------------------------------

    def _penalized(self) -> list[tuple[int, ParameterPrior]]:
        pairs = zip(self.index.tolist(), self.priors, strict=True)
        return [(i, p) for i, p in pairs if p.family != UNIFORM]

    @property
    def n_rows(self) -> int:
        return len(self._penalized())

    def rows(self, theta: FloatArray) -> FloatArray:
        """The penalty rows (B, n_rows) of parameter sets theta (B, P)."""
        theta = np.atleast_2d(theta)
        columns = [prior.residual_and_slope(theta[:, i])[0] for i, prior in self._penalized()]
        if not columns:
            return np.zeros((theta.shape[0], 0))
        return np.stack(columns, axis=1)

    def rows_and_jacobian(
        self, theta: FloatArray, free_index: IntArray, natural_slope: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The rows (N, k) and their derivatives (N, k, E) by the search-scale values of the
        free parameters (theta indices `free_index`, d natural / d search `natural_slope`)."""
        theta = np.atleast_2d(theta)
        n, e = theta.shape[0], len(free_index)
        penalized = self._penalized()
        rows = np.zeros((n, len(penalized)))
        jac = np.zeros((n, len(penalized), e))
        column = {int(i): c for c, i in enumerate(free_index.tolist())}
        for k, (i, prior) in enumerate(penalized):
            rows[:, k], slope = prior.residual_and_slope(theta[:, i])
            if i in column:
                c = column[i]
                jac[:, k, c] = slope * natural_slope[:, c]
        return rows, jac
