"""What the data determine of a group of redundant parameters, as readable combinations.

A group's null directions at the generic draws are matched against two kinds of symmetry,
each verified numerically at every generic draw before it is claimed:

* linear: the same null directions everywhere in natural units (e.g. two constants feeding
  one goal: adding t to one and -t to the other changes nothing), so linear combinations
  orthogonal to them -- sums and differences -- are determined;
* scaling: in one null direction each parameter moves as alpha_i * (theta_i + c_i), a
  rescaling of theta_i + c_i (c_i = 0 for a pure scaling, c_i != 0 where a fixed offset is
  rescaled with it), so products and ratios of the (theta_i + c_i)^e_i with
  sum(e_i * alpha_i) = 0 are determined.

Anything else is reported as local: the linear combinations orthogonal to the null space at
the generic point, which hold near it. Combinations are chosen sparse (fewest parameters
first, in the group's order of preference), so the first parameter of the group, the one a
resolution fixes first, appears in as many as possible.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import StrEnum
from fractions import Fraction
from itertools import combinations

import numpy as np

from mmm_toolkit.compile.model import BoolArray, FloatArray

#: Coefficients within this of a fraction with a small denominator are taken as it.
_ROUNDING = 1e-3
_DENOMINATOR = 12
#: Relative size below which a fitted coefficient counts as zero.
_NEGLIGIBLE = 1e-2
#: Combinations of at most this many parameters are searched; larger ones are completed
#: from an orthonormal basis.
_MAX_SUPPORT = 4


class Symmetry(StrEnum):
    NO_EFFECT = "no_effect"  # one parameter alone: the data do not depend on it
    LINEAR = "linear"
    SCALING = "scaling"
    LOCAL = "local"


@dataclass(frozen=True)
class GroupNull:
    """The null directions of one group at each generic draw, and a way to check others."""

    ids: list[str]
    search: list[FloatArray]  # per generic draw, (n, d) directions on the search scale
    theta: FloatArray  # (D, n) natural values of the group's parameters at those draws
    log_scale: BoolArray  # (n,)
    #: (draw number, search-scale directions (n, k)) -> the largest relative residual
    residual: Callable[[int, FloatArray], float]
    tolerance: float

    @property
    def dimension(self) -> int:
        return int(self.search[0].shape[1])

    def natural(self, draw: int) -> FloatArray:
        factor = np.where(self.log_scale, self.theta[draw] * np.log(10.0), 1.0)
        return self.search[draw] * factor[:, None]

    def holds(self, field: Callable[[int], FloatArray]) -> bool:
        """Whether the natural-scale directions field(draw) are null at every draw."""
        for draw in range(self.theta.shape[0]):
            factor = np.where(self.log_scale, self.theta[draw] * np.log(10.0), 1.0)
            if self.residual(draw, field(draw) / factor[:, None]) > self.tolerance:
                return False
        return True


def describe(group: GroupNull) -> tuple[Symmetry, list[str]]:
    """The group's symmetry and the combinations the data determine."""
    n = len(group.ids)
    if n == 1:
        return Symmetry.NO_EFFECT, []
    if group.dimension == 1:
        found = _affine_symmetry(group)
        if found is not None:
            return found
    else:
        linear = group.natural(0)
        if group.holds(lambda draw: linear):
            return Symmetry.LINEAR, _linear_strings(group.ids, linear)
        logarithmic = linear / group.theta[0][:, None]
        if group.holds(lambda draw: logarithmic * group.theta[draw][:, None]):
            return Symmetry.SCALING, _product_strings(group.ids, logarithmic, np.zeros(n))
    local = _linear_strings(group.ids, group.natural(0))
    return Symmetry.LOCAL, [f"locally: {text}" for text in local]


def _affine_symmetry(group: GroupNull) -> tuple[Symmetry, list[str]] | None:
    """A one-dimensional null direction of the form alpha_i * theta_i + beta_i, verified."""
    fitted = _fit_affine(group)
    if fitted is None:
        return None
    alpha, beta = fitted
    scale = np.sqrt(np.mean(group.theta**2, axis=0))
    size = np.maximum(np.abs(alpha) * scale, np.abs(beta))
    moving = np.abs(alpha) * scale > _NEGLIGIBLE * size.max()
    if not moving.any():
        beta = _rounded(beta / beta[np.argmax(np.abs(beta) > _NEGLIGIBLE * size.max())])
        if group.holds(lambda draw: beta[:, None]):
            return Symmetry.LINEAR, _linear_strings(group.ids, beta[:, None])
        return None
    if not moving.all():
        return None  # a translation mixed with a scaling: described locally
    offset = _rounded(beta / alpha)  # c_i: theta_i + c_i is what is rescaled
    alpha = _rounded(alpha / alpha[0])

    def field(draw: int) -> FloatArray:
        moved: FloatArray = alpha * (group.theta[draw] + offset)
        return moved[:, None]

    if group.holds(field):
        return Symmetry.SCALING, _product_strings(group.ids, alpha[:, None], offset)
    return None


def _fit_affine(group: GroupNull) -> tuple[FloatArray, FloatArray] | None:
    """alpha, beta with lambda_d * v_d = alpha * theta_d + beta at every draw (least squares)."""
    draws, n = group.theta.shape
    if draws * n < draws + 2 * n:
        return None
    vectors = [group.natural(d)[:, 0] for d in range(draws)]
    scale = np.sqrt(np.mean(group.theta**2, axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    system = np.zeros((draws * n, draws + 2 * n))
    for d, vector in enumerate(vectors):
        rows = slice(d * n, (d + 1) * n)
        system[rows, d] = vector / np.linalg.norm(vector)
        system[rows, draws : draws + n] = -np.diag(group.theta[d] / scale)
        system[rows, draws + n :] = -np.eye(n)
    solution = np.linalg.svd(system)[2][-1]
    alpha = solution[draws : draws + n] / scale
    beta = solution[draws + n :]
    return alpha, beta


def _rounded(values: FloatArray) -> FloatArray:
    out = values.astype(np.float64).copy()
    for i, value in enumerate(values):
        near = Fraction(float(value)).limit_denominator(_DENOMINATOR)
        if abs(float(near) - value) <= _ROUNDING * max(1.0, abs(value)):
            out[i] = float(near)
    return out


# --- sparse combinations ------------------------------------------------------------------------


def sparse_complement(generators: FloatArray) -> list[FloatArray]:
    """A sparse basis of the vectors orthogonal to the columns of generators (n, d)."""
    n = generators.shape[0]
    wanted = n - int(np.linalg.matrix_rank(generators, tol=1e-8 * np.abs(generators).max()))
    chosen: list[FloatArray] = []
    for vector in _sparse_candidates(generators):
        if len(chosen) == wanted:
            break
        stacked = np.array([*chosen, vector])
        if np.linalg.matrix_rank(stacked, tol=1e-8) == len(stacked):
            chosen.append(vector)
    return chosen


def _sparse_candidates(generators: FloatArray) -> Iterator[FloatArray]:
    n = generators.shape[0]
    for size in range(1, min(n, _MAX_SUPPORT) + 1):
        for support in combinations(range(n), size):
            vector = _only_combination(generators, list(support))
            if vector is not None:
                yield vector
    _, _, vt = np.linalg.svd(generators.T)
    rank = int(np.linalg.matrix_rank(generators))
    for row in vt[rank:]:
        yield row / row[np.argmax(np.abs(row) > 1e-8)]


def _only_combination(generators: FloatArray, support: list[int]) -> FloatArray | None:
    """The one combination of exactly these parameters orthogonal to the generators."""
    sub = generators[support].T  # (d, |S|)
    _, singular, vt = np.linalg.svd(sub)
    largest = singular[0] if singular.size and singular[0] > 0 else 1.0
    rank = int(np.sum(singular > 1e-8 * largest))
    if len(support) - rank != 1:
        return None
    coefficients = vt[-1]
    if np.any(np.abs(coefficients) < 1e-8 * np.abs(coefficients).max()):
        return None
    vector = np.zeros(generators.shape[0])
    vector[support] = _rounded(coefficients / coefficients[0])
    return vector


# --- formatting ---------------------------------------------------------------------------------


def _number(value: float) -> str:
    return f"{value:.4g}"


def _linear_strings(ids: list[str], generators: FloatArray) -> list[str]:
    texts = []
    for vector in sparse_complement(generators):
        parts: list[str] = []
        for pid, c in zip(ids, vector, strict=True):
            if c == 0:
                continue
            sign = "-" if c < 0 else "+"
            size = "" if abs(c) == 1 else f"{_number(abs(c))} * "
            parts.append(f"{sign} {size}{pid}")
        texts.append(" ".join(parts).removeprefix("+ "))
    return texts


def _product_strings(ids: list[str], alpha: FloatArray, offset: FloatArray) -> list[str]:
    texts = []
    for exponents in sparse_complement(alpha):
        parts: list[str] = []
        for pid, e, c in zip(ids, exponents, offset, strict=True):
            if e == 0:
                continue
            base = pid if c == 0 else f"({pid} {'-' if c < 0 else '+'} {_number(abs(c))})"
            power = "" if abs(e) == 1 else f"^{_number(abs(e))}"
            parts.append(f"{'/' if e < 0 else '*'} {base}{power}")
        texts.append(" ".join(parts).removeprefix("* "))
    return texts
