"""Stability of a compiled model's one-step map: per mode, reachability, switching certificate.

Per mode (mmm_toolkit.control.modes) the step is affine, z_{k+1} = A z_k + b(u_k); its
spectral radius says whether the mode alone is stable. The paper's check (eigenvalues of W,
the self and cross weights between states) is reported beside it: it leaves out the loop
through the bias and perceived knowledge and the iterations per step.

Verdict:

- *unstable* when a reachable mode with spectral radius >= 1 is persistent: it can hold a
  trajectory that grows. A mode is transient instead when every eigenvalue of modulus >= 1 is
  real and above 1, its eigenvector moves some selector, and for every input in range the
  mode's own equilibrium z* = (I - A)^-1 b(u) lies inside the mode's cells on each selector so
  moved. The equilibrium is then a saddle inside the cell: the trajectory grows along the
  eigenvector only on the far side of it, while a trajectory that enters across the cell's
  boundary starts on the near side and is pushed back out into the neighbouring modes. This
  is a judgement, not a proof (an input pushing the state far into the cell can still make it
  escape); a reachable unstable mode that is not transient is always counted.
- *stable* otherwise. With a common Lyapunov function for switching between the reachable
  modes (mmm_toolkit.control.lyapunov) it is certified; without one (none found, or a
  reachable transient unstable mode, which no common Lyapunov function can cover) it means
  only that no reachable mode holds a growing trajectory, not that switching cannot.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmm_toolkit.compile.model import CompiledModel, FloatArray
from mmm_toolkit.control.lyapunov import Certificate, common_lyapunov
from mmm_toolkit.control.modes import (
    Mode,
    StepMaps,
    constant_slots,
    describe,
    spectral_radius,
)
from mmm_toolkit.control.reachability import (
    Box,
    Range,
    declared_ranges,
    initial_box,
    perceived_box,
    reachable_box,
    reachable_modes,
    rpk_box,
)
from mmm_toolkit.spec.model import ModelSpec

STABLE, UNSTABLE = "stable", "unstable"
_EIGEN_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ModeReport:
    mode: str
    cells: Mode
    pieces: tuple[str, ...]  # ids of the scheduled-weight pieces in force
    spectral_radius: float
    paper_w_spectral_radius: float
    reachable: bool
    persistent: bool  # an unstable mode that can hold a growing trajectory

    def as_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "spectral_radius": self.spectral_radius,
            "paper_w_spectral_radius": self.paper_w_spectral_radius,
            "reachable": self.reachable,
            "persistent": self.persistent,
            "pieces": list(self.pieces),
        }


@dataclass(frozen=True)
class StabilityReport:
    verdict: str
    certified: bool
    modes: tuple[ModeReport, ...]
    paper_w_spectral_radius: float
    certificate: Certificate
    box_converged: bool
    selector_bounds: dict[str, tuple[float, float]]

    @property
    def explanation(self) -> str:
        if self.verdict == UNSTABLE:
            return "a reachable mode has spectral radius >= 1 and can hold a growing trajectory"
        if self.certified:
            return "a common quadratic Lyapunov function certifies every switching between modes"
        return (
            "no reachable mode holds a growing trajectory, but no common Lyapunov function "
            "was found: stability under switching between the modes is not certified"
        )

    def as_dict(self) -> dict[str, Any]:
        return {
            "verdict": self.verdict,
            "certified": self.certified,
            "explanation": self.explanation,
            "modes": [m.as_dict() for m in self.modes],
            "paper_w_spectral_radius": self.paper_w_spectral_radius,
            "paper_w_verdict": STABLE if self.paper_w_spectral_radius < 1 else UNSTABLE,
            "common_lyapunov": "found" if self.certificate.found else "none found",
            "lyapunov_method": self.certificate.method,
            "lyapunov_constraints": self.certificate.constraints,
            "reachability_converged": self.box_converged,
            "selector_bounds": {k: list(v) for k, v in self.selector_bounds.items()},
        }


def _pieces(maps: StepMaps, mode: Mode) -> tuple[str, ...]:
    """Ids of the pieces the mode takes, for every scheduled weight."""
    links, parameters = maps.model.linkages, maps.model.parameters
    return tuple(
        parameters[maps.weight_index(link, mode)].id
        for link in range(len(links.keys))
        if links.piece_start[link + 1] - links.piece_start[link] > 1
    )


def _equilibrium(maps: StepMaps, mode: Mode) -> dict[int, tuple[float, FloatArray]]:
    """Per selector on a carried slot: its value at the mode's equilibrium, base + gain @ rpk."""
    full = maps.step_matrix(mode)
    carried = maps.carried
    rpk = maps.model.perception.rpk_slots
    constant = constant_slots(maps.model)
    inverse = np.linalg.inv(np.eye(len(carried)) - full[np.ix_(carried, carried)])
    gain = inverse @ full[np.ix_(carried, rpk)]
    base = inverse @ (full[np.ix_(carried, constant)] @ maps.model.initial_x[constant])
    position = {int(s): k for k, s in enumerate(carried)}
    return {
        k: (float(base[position[s.slot]]), gain[position[s.slot]])
        for k, s in enumerate(maps.selectors)
        if s.slot in position
    }


def equilibrium_range(
    maps: StepMaps, mode: Mode, reasoning: Box, moved: set[int]
) -> dict[int, Range] | None:
    """Per moved selector, the range of its equilibrium value over the rational reasoning
    values (rpk box) that keep every other selector's equilibrium in the mode's cell (a
    linear program); None when no such value exists or the range is unbounded."""
    from scipy.optimize import linprog

    values = _equilibrium(maps, mode)
    rpk = maps.model.perception.rpk_slots
    bounds = [(_finite(reasoning.low[s]), _finite(reasoning.high[s])) for s in rpk]
    rows, limits = [], []
    for j, (base, gain) in values.items():
        if j in moved:
            continue
        low, high = maps.selectors[j].edges(mode[j])
        if math.isfinite(high):
            rows.append(gain)
            limits.append(high - base)
        if math.isfinite(low):
            rows.append(-gain)
            limits.append(base - low)
    result = {}
    for k in moved:
        if k not in values:
            return None
        base, gain = values[k]
        ends = []
        for sign in (1.0, -1.0):
            if not len(rpk):
                ends.append(base)
                continue
            solution = linprog(
                sign * gain,
                A_ub=np.array(rows) if rows else None,
                b_ub=np.array(limits) if rows else None,
                bounds=bounds,
            )
            if solution.status != 0:
                return None
            ends.append(base + float(gain @ solution.x))
        result[k] = (min(ends), max(ends))
    return result


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def persistent(maps: StepMaps, mode: Mode, a: FloatArray, reasoning: Box) -> bool:
    """Whether an unstable mode can hold a growing trajectory (see the module docstring)."""
    values, vectors = np.linalg.eig(a)
    unstable = np.abs(values) >= 1.0
    if np.any(np.abs(values[unstable].imag) > _EIGEN_TOLERANCE) or np.any(
        values[unstable].real <= 1.0 + _EIGEN_TOLERANCE
    ):
        return True
    position = {int(s): k for k, s in enumerate(maps.carried)}
    moved = set()
    for k, selector in enumerate(maps.selectors):
        row = position.get(selector.slot)
        if row is None:
            continue
        scale = np.max(np.abs(vectors[:, unstable]), axis=0)
        if np.any(np.abs(vectors[row, unstable].real) > 1e-6 * scale):
            moved.add(k)
    if not moved:
        return True  # growth that never changes the mode
    bounds = equilibrium_range(maps, mode, reasoning, moved)
    if bounds is None:
        return True
    for k in moved:
        low, high = maps.selectors[k].edges(mode[k])
        if not (low <= bounds[k][0] and bounds[k][1] < high):
            return True
    return False


def analyse(
    spec: ModelSpec,
    model: CompiledModel,
    theta: FloatArray,
    *,
    normalization: Mapping[str, float] | None = None,
    input_ranges: Mapping[str, Range] | None = None,
    certify: bool = True,
) -> StabilityReport:
    """The stability report of one parameter vector (all parameters, natural scale).

    certify=False skips the LMI (the verdict does not depend on it, only `certified`).
    """
    maps = StepMaps(model, theta)
    inputs = perceived_box(model, declared_ranges(spec, input_ranges or {}), normalization)
    reasoning = rpk_box(model, maps.theta, inputs)
    box, converged = reachable_box(maps, initial_box(spec, model), reasoning)
    reachable = reachable_modes(maps, box)
    reports = []
    for mode in maps.modes:
        a = maps.step(mode)
        rho = spectral_radius(a)
        holds = mode in reachable and rho >= 1.0 and persistent(maps, mode, a, reasoning)
        reports.append(
            ModeReport(
                describe(maps.selectors, mode),
                mode,
                _pieces(maps, mode),
                rho,
                spectral_radius(maps.paper_w(mode)),
                mode in reachable,
                holds,
            )
        )
    unstable = any(r.persistent for r in reports)
    certificate = (
        common_lyapunov(maps, sorted(reachable))
        if certify and not unstable
        else Certificate("not sought", 0, ())
    )
    return StabilityReport(
        verdict=UNSTABLE if unstable else STABLE,
        certified=not unstable and certificate.found,
        modes=tuple(reports),
        paper_w_spectral_radius=max(r.paper_w_spectral_radius for r in reports),
        certificate=certificate,
        box_converged=converged,
        selector_bounds={
            s.variable_id: (float(box.low[s.slot]), float(box.high[s.slot])) for s in maps.selectors
        },
    )
