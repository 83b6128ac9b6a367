"""A quadratic Lyapunov certificate for arbitrary switching between modes (an LMI, cvxpy).

Where the mode can switch: every stage reads the values it finds, so the pieces may change
from one stage to the next, not only between steps (e.g. beliefs written in the first
iteration choose the pieces of the second). The per-iteration maps cannot be certified one by
one: under update_order authors the second iteration holds perceived knowledge (an eigenvalue
1 of that map). So the certificate is over the *step maps under stage-wise switching*: every
product S_G(m_G) ... S_1(m_1) of stage matrices, each stage in any of the reachable modes that
its scheduled weights distinguish. One P with A^T P A - P << 0 for all of them, P >> I, is a
common quadratic Lyapunov function of the step: V(z) = z^T P z decreases at every step whatever
the switching, so the linear part is exponentially stable and, the inputs being bounded, so
is the state. When the products are too many (MAX_PRODUCTS), a periodic Lyapunov function is
sought instead: P_1 .. P_G, one per stage of the step, with S_g(m)^T P_{g+1} S_g(m) - P_g << 0
for every stage mode (P_{G+1} = P_1); P_1 is then a common Lyapunov function of all the products
(the inequalities chain along the step), so it certifies the same property, more
conservatively but with one LMI per stage mode instead of one per product.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any, cast

import numpy as np

from mmm_toolkit.compile.model import FloatArray
from mmm_toolkit.control.modes import Mode, StepMaps
from mmm_toolkit.errors import DependencyError

#: Above this many step products, the periodic (per-stage) form is used.
MAX_PRODUCTS = 256
#: Strict decrease demanded by the LMI: A^T P A - P << -MARGIN * I with P >> I.
MARGIN = 1e-4
SOLVERS = ("CLARABEL", "SCS")


@dataclass(frozen=True)
class Transition:
    """One constraint A^T P[after] A - P[before] << 0."""

    matrix: FloatArray
    before: int
    after: int


@dataclass(frozen=True)
class Certificate:
    """The LMI's outcome: P per position (empty when none was found) and the method used."""

    method: str
    constraints: int
    matrices: tuple[FloatArray, ...]

    @property
    def found(self) -> bool:
        return bool(self.matrices)


def stage_mode_matrices(maps: StepMaps, modes: Sequence[Mode]) -> list[list[FloatArray]]:
    """Per stage of the step: its distinct matrices (carried slots) over the given modes."""
    result = []
    for stage in maps.stages:
        used = maps.stage_selectors(stage)
        seen: dict[tuple[int, ...], FloatArray] = {}
        for mode in modes:
            local = tuple(mode[k] for k in used)
            if local not in seen:
                seen[local] = maps.restrict(maps.stage_matrix(stage, mode))
        result.append(list(seen.values()))
    return result


def transitions(per_stage: list[list[FloatArray]]) -> tuple[str, int, list[Transition]]:
    """The constraints: step products when few enough, else the periodic stage form."""
    count = int(np.prod([len(options) for options in per_stage]))
    if count <= MAX_PRODUCTS:
        steps = []
        for sequence in product(*per_stage):
            total = np.eye(sequence[0].shape[0])
            for matrix in sequence:
                total = matrix @ total
            steps.append(Transition(total, 0, 0))
        return "common quadratic Lyapunov function of the step products", 1, steps
    stages = len(per_stage)
    periodic = [
        Transition(matrix, g, (g + 1) % stages)
        for g, options in enumerate(per_stage)
        for matrix in options
    ]
    return "periodic quadratic Lyapunov function over the stages", stages, periodic


def _solve(constraints: list[Transition], positions: int, dim: int) -> list[FloatArray] | None:
    try:
        import cvxpy as cp
    except ImportError:
        raise DependencyError(
            "the Lyapunov certificate needs cvxpy: pip install 'mmm-toolkit[control]'"
        ) from None

    identity = np.eye(dim)
    p: list[Any] = [cp.Variable((dim, dim), symmetric=True) for _ in range(positions)]
    bound = cp.Variable()
    lmis = [q >> identity for q in p] + [q << bound * identity for q in p]
    for c in constraints:
        change = c.matrix.T @ p[c.after] @ c.matrix - p[c.before]
        lmis.append((change + change.T) / 2 << -MARGIN * identity)
    problem = cp.Problem(cp.Minimize(bound), lmis)
    for solver in SOLVERS:
        try:
            # An inaccurate solution is verified in floating point below: no warning needed.
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)
                cast(Any, problem).solve(solver=solver)  # cvxpy's solve is untyped
        except cp.error.SolverError:
            continue
        if problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and all(
            q.value is not None for q in p
        ):
            return [np.asarray(q.value, dtype=np.float64) for q in p]
    return None


def verified(constraints: list[Transition], matrices: Sequence[FloatArray]) -> bool:
    """Check a solver's P in floating point: P >> 0 and every decrease strictly negative."""
    if any(np.linalg.eigvalsh((q + q.T) / 2).min() <= 0 for q in matrices):
        return False
    for c in constraints:
        change = c.matrix.T @ matrices[c.after] @ c.matrix - matrices[c.before]
        if np.linalg.eigvalsh((change + change.T) / 2).max() >= 0:
            return False
    return True


def certificate(method: str, positions: int, constraints: list[Transition]) -> Certificate:
    """Solve the LMI of `constraints` over `positions` matrices P and verify the solution."""
    dim = constraints[0].matrix.shape[0] if constraints else 0
    if dim == 0:
        return Certificate(method, 0, (np.zeros((0, 0)),))
    if any(_unstable(c.matrix) for c in constraints if c.before == c.after):
        return Certificate(method, len(constraints), ())  # no P exists
    solution = _solve(constraints, positions, dim)
    if solution is None or not verified(constraints, solution):
        return Certificate(method, len(constraints), ())
    return Certificate(method, len(constraints), tuple(solution))


def common_lyapunov(maps: StepMaps, modes: Sequence[Mode]) -> Certificate:
    """A certificate for arbitrary switching between `modes`, or one with no matrices."""
    return certificate(*transitions(stage_mode_matrices(maps, modes)))


def _unstable(matrix: FloatArray) -> bool:
    return bool(np.max(np.abs(np.linalg.eigvals(matrix))) >= 1.0)
