"""Which estimates the data determine: Gauss-Newton standard errors and two verdicts.

The honest verdict: a parameter is identified when it is structurally identifiable, its
estimate is more than 2 standard errors from 0, and every start that ended within the cost
tolerance of the best agrees with the best to within 2 standard errors.

The authors' Algorithm 1, reported beside it for comparison: among the 5 lowest final costs,
keep those within 10% of the minimum; a parameter is identified when the standard deviation
of its values over those starts is below 0.15. Starts that all stop in the same corner of the
bounds agree, so Algorithm 1 calls structurally unidentifiable parameters identified there.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from mmm_toolkit.compile.model import BoolArray, FloatArray
from mmm_toolkit.identify.optimize import StartResults
from mmm_toolkit.identify.residuals import FreeParameters, Residuals, jacobian

#: Singular values below this share of the largest count as zero.
RANK_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Uncertainty:
    """Standard errors (natural scale) at the best fit and the verdicts per free parameter."""

    ids: tuple[str, ...]
    value: FloatArray
    se: FloatArray  # inf where the data do not determine the parameter locally
    rank: int
    n_residuals: int
    sigma2: float
    identified: BoolArray
    algorithm1: BoolArray

    def as_dict(self) -> dict[str, dict[str, float | bool | None]]:
        return {
            pid: {
                "value": float(v),
                "se": float(s) if np.isfinite(s) else None,
                "identified": bool(ok),
                "algorithm1": bool(a1),
            }
            for pid, v, s, ok, a1 in zip(
                self.ids, self.value, self.se, self.identified, self.algorithm1, strict=True
            )
        }


def standard_errors(
    residuals: Residuals, free: FreeParameters, z: FloatArray, part: str = "train"
) -> tuple[FloatArray, int, float]:
    """SE on the natural scale, the Jacobian's rank and sigma^2 = SSE / (n - rank)."""
    r, jac = jacobian(residuals, free, z, part)
    r, jac = r[0], jac[0]
    _, singular, vt = np.linalg.svd(jac, full_matrices=False)
    keep = singular > RANK_TOLERANCE * (singular[0] if singular.size else 0.0)
    rank = int(keep.sum())
    dof = max(len(r) - rank, 1)
    sigma2 = float(r @ r) / dof
    covariance = (vt[keep].T / singular[keep] ** 2) @ vt[keep] * sigma2
    null = vt[~keep]
    # A parameter with a component in the null space moves without changing the fit.
    free_direction = np.abs(null).max(axis=0) > 1e-6 if null.size else np.zeros(len(z), bool)
    se_search = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    se = np.where(free_direction, np.inf, np.abs(free.natural_slope(z)) * se_search)
    return se, rank, sigma2


def verdicts(
    residuals: Residuals,
    free: FreeParameters,
    results: StartResults,
    structurally_free: Collection[str] = (),
    cost_tolerance: float = 0.01,
    part: str = "train",
) -> Uncertainty:
    """Both verdicts for the best start of `results` (see the module docstring)."""
    best = results.best()
    z = results.z[best]
    value = free.natural(z)
    se, rank, sigma2 = standard_errors(residuals, free, z, part)
    near = results.cost <= results.cost[best] * (1.0 + cost_tolerance) + 1e-12
    spread = np.abs(free.natural(results.z[near]) - value).max(axis=0)
    structural = np.array([pid not in structurally_free for pid in free.ids], dtype=bool)
    identified = structural & np.isfinite(se) & (np.abs(value) > 2 * se) & (spread <= 2 * se)
    return Uncertainty(
        free.ids,
        value,
        se,
        rank,
        residuals.size(part),
        sigma2,
        identified,
        algorithm1(free, results),
    )


def algorithm1(
    free: FreeParameters, results: StartResults, top: int = 5, within: float = 0.10,
    max_std: float = 0.15,
) -> BoolArray:  # fmt: skip
    """The authors' verdict per parameter (natural scale values)."""
    order = results.order()[:top]
    best = results.cost[order[0]]
    kept = order[results.cost[order] <= best * (1.0 + within)]
    values = free.natural(results.z[kept])
    result: BoolArray = values.std(axis=0) < max_std
    return result
