"""Bounded least squares from many starts at once, and scipy's optimizers as options.

The default, :func:`levenberg_marquardt`, runs every start in lockstep: one kernel call
evaluates the finite-difference Jacobians of all active starts (N x (E + 1) parameter
sets), the damped normal equations of all starts are solved in one numpy call, and one more
kernel call scores every trial step. A parameter at a bound whose gradient pushes outward is
held there for that iteration (a projected step); converged starts leave the batch. Each
start's path depends only on its own start point, never on the batch it runs in, so the
result of a start is the same however the starts are split over workers.

``trf`` (scipy.optimize.least_squares), ``lbfgsb`` (scipy.optimize.minimize) and ``de``
(scipy.optimize.differential_evolution, vectorized) use the same residuals and Jacobian.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import optimize as scipy_optimize
from scipy.stats import qmc

from mmm_toolkit.compile.model import BoolArray, FloatArray, IntArray
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.identify.residuals import FreeParameters, Residuals, jacobian

Optimizer = Literal["lm", "trf", "lbfgsb", "de"]
StartDesign = Literal["lhs", "uniform"]
OPTIMIZERS: tuple[Optimizer, ...] = ("lm", "trf", "lbfgsb", "de")


@dataclass(frozen=True)
class Settings:
    """Stopping rules shared by the optimizers."""

    max_iterations: int = 120
    ftol: float = 1e-9  # relative decrease of the cost below which a start has converged
    xtol: float = 1e-9  # relative step length below which a start has converged
    part: str = "train"


@dataclass(frozen=True)
class StartResults:
    """Every start of one multi-start run, in start order."""

    start: FloatArray  # (N, E) search scale
    z: FloatArray  # (N, E) final point, search scale
    cost: FloatArray  # (N,) sum of squared residuals at z
    iterations: IntArray  # (N,)
    evaluations: IntArray  # (N,) parameter sets evaluated per start

    def __len__(self) -> int:
        return int(self.cost.shape[0])

    def order(self) -> IntArray:
        """Start indices by final cost, best first (stable: ties keep start order)."""
        result: IntArray = np.argsort(self.cost, kind="stable")
        return result

    def best(self) -> int:
        return int(self.order()[0])

    @staticmethod
    def concatenate(parts: list[StartResults]) -> StartResults:
        return StartResults(
            np.concatenate([p.start for p in parts]),
            np.concatenate([p.z for p in parts]),
            np.concatenate([p.cost for p in parts]),
            np.concatenate([p.iterations for p in parts]),
            np.concatenate([p.evaluations for p in parts]),
        )


def draw_starts(
    free: FreeParameters, count: int, seed: int, design: StartDesign = "lhs"
) -> FloatArray:
    """`count` start points in the bounds on the search scale, from `seed` alone."""
    if count < 1:
        raise ParameterError("the number of starts must be at least 1")
    rng = np.random.default_rng(seed)
    if design == "lhs":
        unit = qmc.LatinHypercube(d=len(free), seed=rng).random(count)
    elif design == "uniform":
        unit = rng.random((count, len(free)))
    else:
        raise ParameterError(f"unknown start design '{design}' (use lhs or uniform)")
    starts: FloatArray = free.lower + unit * (free.upper - free.lower)
    return starts


def minimize(
    residuals: Residuals,
    free: FreeParameters,
    starts: FloatArray,
    optimizer: Optimizer = "lm",
    settings: Settings | None = None,
) -> StartResults:
    """Run `optimizer` from every start (N, E) on the search scale."""
    settings = settings or Settings()
    run = _RUNNERS.get(optimizer)
    if run is None:
        raise ParameterError(f"unknown optimizer '{optimizer}' (use {', '.join(OPTIMIZERS)})")
    starts = np.atleast_2d(np.asarray(starts, dtype=np.float64))
    if starts.shape[1] != len(free):
        raise ParameterError(f"starts have {starts.shape[1]} values, expected {len(free)}")
    return run(residuals, free, np.clip(starts, free.lower, free.upper), settings)


# --- Levenberg-Marquardt in lockstep ------------------------------------------------------


def levenberg_marquardt(
    residuals: Residuals, free: FreeParameters, starts: FloatArray, settings: Settings
) -> StartResults:
    n, e = starts.shape
    z = starts.copy()
    r, jac = jacobian(residuals, free, z, settings.part)
    cost = np.einsum("nm,nm->n", r, r)
    damping = np.full(n, 1e-3)
    iterations = np.zeros(n, dtype=np.int64)
    evaluations = np.full(n, e + 1, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    while active.any():
        idx = np.flatnonzero(active)
        step = _damped_steps(jac[idx], r[idx], z[idx], free, damping[idx])
        trial = np.clip(z[idx] + step, free.lower, free.upper)
        trial_cost = residuals.sse(free.theta(trial), settings.part)
        iterations[idx] += 1
        evaluations[idx] += 1
        better = trial_cost < cost[idx]
        moved = idx[better]
        decrease = cost[moved] - trial_cost[better]
        small_step = np.linalg.norm(trial - z[idx], axis=1) <= settings.xtol * (
            settings.xtol + np.linalg.norm(z[idx], axis=1)
        )
        if moved.size:
            z[moved] = trial[better]
            r[moved], jac[moved] = jacobian(residuals, free, z[moved], settings.part)
            cost[moved] = trial_cost[better]
            evaluations[moved] += e + 1
        damping[moved] = np.maximum(damping[moved] / 3.0, 1e-12)
        damping[idx[~better]] *= 4.0
        converged = np.zeros(n, dtype=bool)
        converged[moved] = decrease <= settings.ftol * np.maximum(cost[moved], 1e-300)
        converged[idx[small_step]] = True
        converged |= damping > 1e12
        active &= ~converged & (iterations < settings.max_iterations)
    return StartResults(starts, z, cost, iterations, evaluations)


def _damped_steps(
    jac: FloatArray, r: FloatArray, z: FloatArray, free: FreeParameters, damping: FloatArray
) -> FloatArray:
    """Solve (J'J + lambda diag(J'J)) d = -J'r for every start, bounds held where pushed."""
    transposed = np.swapaxes(jac, 1, 2)
    gradient = (transposed @ r[:, :, None])[:, :, 0]
    normal = transposed @ jac
    held = _held(z, gradient, free)
    diagonal = np.maximum(np.einsum("nee->ne", normal), 1e-12)
    system = normal + damping[:, None, None] * diagonal[:, :, None] * np.eye(z.shape[1])
    system = np.where(held[:, :, None] | held[:, None, :], 0.0, system)
    system[held] = np.eye(z.shape[1])[np.nonzero(held)[1]]  # identity rows for held ones
    rhs = np.where(held, 0.0, -gradient)
    step: FloatArray = np.linalg.solve(system, rhs[:, :, None])[:, :, 0]
    return step


def _held(z: FloatArray, gradient: FloatArray, free: FreeParameters) -> BoolArray:
    """At a bound with the descent direction (-gradient) pointing out of the box."""
    span = np.maximum(free.upper - free.lower, 1e-300)
    at_lower = z <= free.lower + 1e-12 * span
    at_upper = z >= free.upper - 1e-12 * span
    held: BoolArray = (at_lower & (gradient > 0)) | (at_upper & (gradient < 0))
    return held


# --- scipy ------------------------------------------------------------------------------


def _per_start(
    solve: Callable[[int, FloatArray], tuple[FloatArray, int, int]],
    starts: FloatArray,
    residuals: Residuals,
    free: FreeParameters,
    part: str,
) -> StartResults:
    finals, iterations, evaluations = [], [], []
    for number, start in enumerate(starts):
        z, n_iter, n_eval = solve(number, start)
        finals.append(np.clip(z, free.lower, free.upper))
        iterations.append(n_iter)
        evaluations.append(n_eval)
    z_all = np.asarray(finals)
    return StartResults(
        starts,
        z_all,
        residuals.sse(free.theta(z_all), part),
        np.asarray(iterations, dtype=np.int64),
        np.asarray(evaluations, dtype=np.int64),
    )


def trust_region(
    residuals: Residuals, free: FreeParameters, starts: FloatArray, settings: Settings
) -> StartResults:
    part = settings.part

    def solve(_: int, start: FloatArray) -> tuple[FloatArray, int, int]:
        result = scipy_optimize.least_squares(
            lambda z: residuals(free.theta(z), part)[0],
            start,
            jac=lambda z: jacobian(residuals, free, z, part)[1][0],
            bounds=(free.lower, free.upper),
            method="trf",
            ftol=settings.ftol,
            xtol=settings.xtol,
            max_nfev=settings.max_iterations,
        )
        return result.x, int(result.nfev), int(result.nfev + result.njev * (len(free) + 1))

    return _per_start(solve, starts, residuals, free, part)


def quasi_newton(
    residuals: Residuals, free: FreeParameters, starts: FloatArray, settings: Settings
) -> StartResults:
    part = settings.part

    def cost_and_gradient(z: FloatArray) -> tuple[float, FloatArray]:
        r, jac = jacobian(residuals, free, z, part)
        return float(r[0] @ r[0]), 2.0 * jac[0].T @ r[0]

    def solve(_: int, start: FloatArray) -> tuple[FloatArray, int, int]:
        result = scipy_optimize.minimize(
            cost_and_gradient,
            start,
            jac=True,
            method="L-BFGS-B",
            bounds=list(zip(free.lower, free.upper, strict=True)),
            options={"maxiter": settings.max_iterations, "ftol": settings.ftol},
        )
        return result.x, int(result.nit), int(result.nfev * (len(free) + 1))

    return _per_start(solve, starts, residuals, free, part)


def evolution(
    residuals: Residuals, free: FreeParameters, starts: FloatArray, settings: Settings
) -> StartResults:
    """Differential evolution, one run per start point (its seed: the start's index)."""
    part = settings.part

    def population_cost(z: FloatArray) -> FloatArray:  # z: (E, S), scipy's vectorized form
        return residuals.sse(free.theta(np.asarray(z).T), part)

    def solve(number: int, start: FloatArray) -> tuple[FloatArray, int, int]:
        result = scipy_optimize.differential_evolution(
            population_cost,
            list(zip(free.lower, free.upper, strict=True)),
            x0=start,
            maxiter=settings.max_iterations,
            tol=settings.ftol,
            seed=number,
            vectorized=True,
            updating="deferred",
            polish=False,
        )
        return result.x, int(result.nit), int(result.nfev)

    return _per_start(solve, starts, residuals, free, part)


_RUNNERS: dict[str, Callable[[Residuals, FreeParameters, FloatArray, Settings], StartResults]] = {
    "lm": levenberg_marquardt,
    "trf": trust_region,
    "lbfgsb": quasi_newton,
    "de": evolution,
}
