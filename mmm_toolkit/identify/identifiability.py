"""Structural identifiability before any data: the generic rank of the residual Jacobian.

On synthetic data drawn from the model file (:mod:`mmm_toolkit.identify.synthetic`), the
Jacobian of the declared cost's residuals is computed at several random parameter points
inside the bounds (search scale). Its columns are scaled to unit norm (a parameter's units
do not matter) and its rank is the number of singular values above ``tolerance`` times the
largest; the *generic* rank is the maximum over the draws, and the null space is taken at a
draw that reaches it. Parameters with a component in the null space are redundant; they are
grouped by the connected components of the projector onto the null space, and each group is
described by the combinations the data do determine (:mod:`mmm_toolkit.identify.symmetry`).

The decision-making parameters (thresholds) never touch the state residuals, so their
columns are zero: they are identified separately, from the observed actions, and are left
out of the rank.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse.csgraph import connected_components
from threadpoolctl import threadpool_limits

from mmm_toolkit.api import LoadedModel
from mmm_toolkit.compile.model import CompiledModel, FloatArray
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals, jacobian
from mmm_toolkit.identify.symmetry import GroupNull, Symmetry, describe
from mmm_toolkit.identify.synthetic import synthetic_dataset
from mmm_toolkit.spec.model import Kind, ModelSpec
from mmm_toolkit.spec.parameters import Group, kind_of

#: Singular values below this fraction of the largest count as zero. Forward differences
#: leave true null directions at about 1e-8 of the largest on the shipped model, its weakest
#: identifiable direction at about 1e-4: the tolerance sits between, in the log middle.
DEFAULT_TOLERANCE = 1e-6
DEFAULT_DRAWS = 5
#: Draws stay in the central part of each bound interval (search scale): the outer
#: INTERIOR_MARGIN at each end is left out, so no draw sits on a bound.
INTERIOR_MARGIN = 0.05
#: A parameter belongs to a redundancy when its diagonal entry of the null-space projector
#: (unit-norm columns) exceeds MEMBERSHIP; two are tied when the cosine of their projector
#: rows exceeds TIE. Both sit far above the noise the finite differences leave.
MEMBERSHIP = 1e-6
TIE = 0.05


def declared_cost(spec: ModelSpec) -> CostSpec:
    """The cost of the model's `identification` section (one-step by default)."""
    settings = spec.identification
    weights = settings.horizon_weights
    return CostSpec(
        horizon=settings.horizon, step_weights=tuple(weights) if weights is not None else None
    )


def rank_parameters(model: CompiledModel) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Estimated parameters that touch the state residuals, and the decision-making ones."""
    estimated = [model.parameters[i] for i in model.estimated]
    used = tuple(p.id for p in estimated if p.group is not Group.DECISION)
    decision = tuple(p.id for p in estimated if p.group is Group.DECISION)
    return used, decision


@dataclass(frozen=True)
class Spectrum:
    """The rank of one Jacobian with unit-norm columns, and its null space."""

    rank: int
    singular_values: FloatArray  # relative to the largest, descending
    null_scaled: FloatArray  # (E, E - rank) orthonormal, in unit-norm-column coordinates
    column_norm: FloatArray  # (E,) the scaling (1 for a zero column)
    scaled: FloatArray  # (m, E) the Jacobian with unit-norm columns
    largest: float  # its largest singular value

    @property
    def null_search(self) -> FloatArray:
        """The null directions on the search scale (not orthonormal)."""
        null: FloatArray = self.null_scaled / self.column_norm[:, None]
        return null

    def residual(self, directions: FloatArray) -> float:
        """How far search-scale directions (E, k) are from null, relative to the largest."""
        scaled = directions * self.column_norm[:, None]
        scaled = scaled / np.linalg.norm(scaled, axis=0)
        return float(np.linalg.norm(self.scaled @ scaled, axis=0).max() / self.largest)


def spectrum(jac: FloatArray, tolerance: float) -> Spectrum:
    norm = np.linalg.norm(jac, axis=0)
    norm = np.where(norm > 0, norm, 1.0)
    scaled = jac / norm
    # Zero rows up to square keep every right singular vector in the thin SVD (m < E).
    padding = np.zeros((max(0, jac.shape[1] - jac.shape[0]), jac.shape[1]))
    _, singular, vt = np.linalg.svd(np.vstack([scaled, padding]), full_matrices=False)
    largest = float(singular[0]) if singular.size and singular[0] > 0 else 1.0
    relative = singular / largest
    rank = int(np.sum(relative > tolerance))
    return Spectrum(rank, relative, vt[rank:].T.copy(), norm, scaled, largest)


@dataclass(frozen=True)
class RankProbe:
    """The Jacobian rank machinery of one model on synthetic data, at fixed random draws."""

    residuals: Residuals
    draws: FloatArray  # (D, E) search-scale points of the free parameters below
    free: FreeParameters
    tolerance: float

    def spectra(self, free: FreeParameters | None = None) -> list[Spectrum]:
        """One spectrum per draw, for these free parameters (default: all analysed)."""
        free = self.free if free is None else free
        columns = [self.free.ids.index(pid) for pid in free.ids]
        _, jac = jacobian(self.residuals, free, self.draws[:, columns])
        # Small SVDs: threaded BLAS only adds contention (seconds instead of milliseconds).
        with threadpool_limits(limits=1, user_api="blas"):
            return [spectrum(j, self.tolerance) for j in jac]

    def generic_rank(self, free: FreeParameters | None = None) -> int:
        return max(s.rank for s in self.spectra(free))

    def fixed(self, fixes: dict[str, float]) -> FreeParameters:
        """The analysed parameters without the fixed ones, which take their fixed value."""
        base = self.free.base.copy()
        positions = {pid: i for i, pid in enumerate(self.residuals.model.parameter_ids)}
        for pid, value in fixes.items():
            base[positions[pid]] = value
        remaining = [pid for pid in self.free.ids if pid not in fixes]
        return FreeParameters.of(self.residuals.model, remaining, base)


def make_probe(
    loaded: LoadedModel,
    seed: int,
    draws: int = DEFAULT_DRAWS,
    tolerance: float = DEFAULT_TOLERANCE,
) -> RankProbe:
    """Synthetic data and random draws, both from `seed` (one seed sequence)."""
    data_seed, draw_seed = np.random.SeedSequence(seed).spawn(2)
    model = loaded.compile()
    dataset = synthetic_dataset(model, loaded.spec, int(data_seed.generate_state(1)[0]))
    residuals = Residuals(dataset, declared_cost(loaded.spec))
    free = FreeParameters.of(model, rank_parameters(model)[0])
    rng = np.random.default_rng(draw_seed)
    share = rng.uniform(INTERIOR_MARGIN, 1 - INTERIOR_MARGIN, (draws, len(free)))
    return RankProbe(residuals, free.lower + share * (free.upper - free.lower), free, tolerance)


# --- redundancies ------------------------------------------------------------------------------


def redundant_groups(null_scaled: FloatArray) -> list[list[int]]:
    """Parameters tied by the null space: components of its projector's significant entries."""
    projector = null_scaled @ null_scaled.T
    diagonal = np.diag(projector).copy()
    members = np.flatnonzero(diagonal > MEMBERSHIP)
    if members.size == 0:
        return []
    block = projector[np.ix_(members, members)]
    scale = np.sqrt(diagonal[members])
    cosine = np.abs(block) / np.outer(scale, scale)
    _, labels = connected_components(cosine > TIE, directed=False)
    groups: dict[int, list[int]] = {}
    for member, label in zip(members.tolist(), labels.tolist(), strict=True):
        groups.setdefault(label, []).append(member)
    return sorted(groups.values())


@dataclass(frozen=True)
class Redundancy:
    """Parameters tied by the null space, and what the data determine of them."""

    parameters: tuple[str, ...]
    null_dimension: int
    symmetry: Symmetry
    combinations: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "parameters": list(self.parameters),
            "null_dimension": self.null_dimension,
            "symmetry": self.symmetry.value,
            "combinations": list(self.combinations),
        }


@dataclass(frozen=True)
class Identifiability:
    """The structural identifiability of one model (with its variants)."""

    parameters: tuple[str, ...]  # analysed, in the model's order
    excluded: tuple[str, ...]  # decision making: identified from the actions
    rank: int
    ranks: tuple[int, ...]  # per draw
    singular_values: FloatArray  # at the generic draw, relative
    null_space: FloatArray  # (E, E - rank) search scale, at the generic draw
    redundancies: tuple[Redundancy, ...]
    seed: int
    tolerance: float

    @property
    def n_parameters(self) -> int:
        return len(self.parameters)

    @property
    def deficiency(self) -> int:
        return self.n_parameters - self.rank

    def as_dict(self) -> dict[str, Any]:
        return {
            "n_parameters": self.n_parameters,
            "rank": self.rank,
            "deficiency": self.deficiency,
            "redundancies": [r.as_dict() for r in self.redundancies],
            "seed": self.seed,
            "tolerance": self.tolerance,
            "ranks_per_draw": list(self.ranks),
            "smallest_singular_values": self.singular_values[-(self.deficiency + 3) :].tolist(),
            "parameters": list(self.parameters),
            "excluded": list(self.excluded),
            "excluded_reason": "decision-making parameters do not touch the state residuals; "
            "they are identified from the observed actions",
        }


def analyse(probe: RankProbe, spec: ModelSpec, seed: int) -> Identifiability:
    """Generic rank, null space and redundancy groups of the probe's model."""
    spectra = probe.spectra()
    ranks = tuple(s.rank for s in spectra)
    rank = max(ranks)
    generic = [d for d, s in enumerate(spectra) if s.rank == rank]
    # Of the generic draws, the one with the clearest gap gives the null space.
    best = max(generic, key=lambda d: _gap(spectra[d]))
    ids = probe.free.ids
    redundancies = []
    for group in redundant_groups(spectra[best].null_scaled):
        order = preference_order([ids[i] for i in group], spec)
        redundancies.append(_redundancy(probe, order, spectra, generic, best))
    decision = rank_parameters(probe.residuals.model)[1]
    return Identifiability(
        parameters=ids,
        excluded=decision,
        rank=rank,
        ranks=ranks,
        singular_values=spectra[best].singular_values,
        null_space=spectra[best].null_search,
        redundancies=tuple(redundancies),
        seed=seed,
        tolerance=probe.tolerance,
    )


def _redundancy(
    probe: RankProbe, order: list[str], spectra: list[Spectrum], generic: list[int], best: int
) -> Redundancy:
    """Describe one group from its null directions at every generic draw."""
    columns = [probe.free.ids.index(pid) for pid in order]
    null = spectra[best].null_scaled[columns]
    dimension = round(float(np.sum(null**2)))  # the trace of the group's projector block
    draws = [best] + [d for d in generic if d != best]
    search = []
    for d in draws:
        basis = np.linalg.svd(spectra[d].null_scaled[columns], full_matrices=False)[0]
        search.append(basis[:, :dimension] / spectra[d].column_norm[columns][:, None])

    def residual(k: int, directions: FloatArray) -> float:
        full = np.zeros((len(probe.free), directions.shape[1]))
        full[columns] = directions
        return spectra[draws[k]].residual(full)

    theta = probe.free.natural(probe.draws[draws])[:, columns]
    group = GroupNull(
        order, search, theta, probe.free.log_scale[columns], residual, probe.tolerance
    )
    symmetry, combinations = describe(group)
    return Redundancy(tuple(order), dimension, symmetry, tuple(combinations))


def _gap(s: Spectrum) -> float:
    if s.rank == 0 or s.rank == s.singular_values.shape[0]:
        return np.inf
    return float(s.singular_values[s.rank - 1] / max(s.singular_values[s.rank], 1e-300))


def check_identifiability(
    loaded: LoadedModel,
    seed: int = 0,
    draws: int = DEFAULT_DRAWS,
    tolerance: float = DEFAULT_TOLERANCE,
) -> tuple[Identifiability, list[Fix]]:
    """Structural identifiability of a loaded model (its variants applied), and the fixes
    that resolve its redundancies (:func:`resolve_redundancies`)."""
    probe = make_probe(loaded, seed, draws, tolerance)
    result = analyse(probe, loaded.spec, seed)
    return result, resolve_redundancies(probe, result, loaded.spec)


# --- resolution ----------------------------------------------------------------------------


def scalar_linkage(pid: str, spec: ModelSpec) -> bool:
    linkage = spec.cognition.linkages.get(pid)
    return linkage is not None and linkage.schedule is None


def preference_order(ids: list[str], spec: ModelSpec) -> list[str]:
    """Whom to fix first: weights from constants, other scalar linkage weights, the rest."""

    def rank(pid: str) -> int:
        if not scalar_linkage(pid, spec):
            return 2
        return 0 if kind_of(pid.partition(" <- ")[2]) is Kind.CONSTANT else 1

    return sorted(ids, key=rank)  # stable: the model's order within each class


@dataclass(frozen=True)
class Fix:
    """Fix a parameter at a value, and why."""

    parameter: str
    value: float
    reason: str

    def as_dict(self) -> dict[str, Any]:
        return {"parameter": self.parameter, "value": self.value, "reason": self.reason}


def candidate_values(pid: str, model: CompiledModel, spec: ModelSpec) -> list[tuple[float, str]]:
    """0 if within the bounds, then the bound of largest magnitude, then the nominal value."""
    position = model.parameter_ids.index(pid)
    info = model.parameters[position]
    values: list[tuple[float, str]] = []
    if info.lower <= 0 <= info.upper:
        values.append((0.0, "0 removes the linkage" if scalar_linkage(pid, spec) else "0"))
    largest = info.upper if abs(info.upper) >= abs(info.lower) else info.lower
    values.append((float(largest), "its bound of largest magnitude"))
    values.append((float(model.nominal[position]), "its nominal value"))
    unique: dict[float, str] = {}
    for value, why in values:
        unique.setdefault(value, why)
    return list(unique.items())


def resolve_redundancies(probe: RankProbe, result: Identifiability, spec: ModelSpec) -> list[Fix]:
    """Fixes after which the remaining parameters have full generic rank.

    Per group, candidates in :func:`preference_order`, values by :func:`candidate_values`;
    a fix is accepted when the generic rank stays the same with one parameter fewer (it
    removes one null direction and no identified one), checked numerically at the probe's
    draws. A group that no single fix resolves is left as it is (fewer fixes than the
    deficiency: the caller sees it in the rank).
    """
    fixes: dict[str, float] = {}
    accepted: list[Fix] = []
    for group in result.redundancies:
        for _ in range(group.null_dimension):
            fix = _first_fix(probe, result.rank, fixes, group, spec)
            if fix is None:
                break
            fixes[fix.parameter] = fix.value
            accepted.append(fix)
    return accepted


def _first_fix(
    probe: RankProbe, rank: int, fixes: dict[str, float], group: Redundancy, spec: ModelSpec
) -> Fix | None:
    rejected: list[str] = []
    for pid in group.parameters:
        if pid in fixes:
            continue
        for value, why in candidate_values(pid, probe.residuals.model, spec):
            if probe.generic_rank(probe.fixed({**fixes, pid: value})) != rank:
                rejected.append(f"{value:g}")
                continue
            tried = f"; at {' or '.join(rejected)} it loses rank" if rejected else ""
            reason = (
                f"one of {len(group.parameters)} parameters tied by a "
                f"{group.symmetry.value.replace('_', ' ')} redundancy; fixed at {value:g} "
                f"({why}){tried}"
            )
            return Fix(pid, value, reason)
        rejected = []
    return None
