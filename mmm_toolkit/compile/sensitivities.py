"""Forward sensitivities: the model stepped together with its tangents dx/dtheta_j.

The kernel steps the same (set, run, step) jobs as :mod:`mmm_toolkit.compile.kernels` and
carries, beside every slot value, its derivative with respect to E chosen parameters. The
model is linear in x within a piece of every scheduled weight, and the piece is constant in
the value that chooses it, so the tangent of a weighted sum is the weights times the
sources' tangents plus, for the weight actually used, the source's value. A reset replaces a
value by data and so zeroes its tangent. The values are computed by the same operations in
the same order as the kernels', so they equal kernels.run to the last bit.

One Jacobian costs one pass over the jobs with E-wide vector updates instead of E + 1
passes of finite differences. A slot whose tangent is still all zero (a constant, a state
just reset) is skipped, which in one-step windows is most of the first iteration.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from mmm_toolkit.compile.kernels import CHUNKS, PARALLEL_WORK, _kernel_array, _piece
from mmm_toolkit.compile.model import (
    FAMILY_AFFINE,
    FAMILY_EXPONENTIAL,
    STAGE_BIAS,
    STAGE_PK,
    STAGE_STATES,
    CompiledModel,
    FloatArray,
    IntArray,
)
from mmm_toolkit.errors import ParameterError

# Hot loops write their arrays inline and call only helpers of scalars, of read-only
# arrays, or without branches: numba keeps the reference counts of the arrays passed to an
# inlined function with branches that writes them, an atomic operation per call that costs
# many times the arithmetic here. Rows are addressed by 2-d index, never as views or by slice
# assignment (which copies its source to a fresh array first).


@numba.njit(cache=True, inline="always")
def _copy_row(destination, i, source, j):  # type: ignore[no-untyped-def]
    for k in range(destination.shape[1]):
        destination[i, k] = source[j, k]


@numba.njit(cache=True, inline="always")
def _clear_row(array, i):  # type: ignore[no-untyped-def]
    for k in range(array.shape[1]):
        array[i, k] = 0.0


@numba.njit(cache=True, inline="always")
def _chosen_piece(link, value, target_value, links, sbp, tbp):  # type: ignore[no-untyped-def]
    """The theta index of the piece of the link's weight that the current values select."""
    piece_start, piece_param, sbp_start, tbp_start = links[2:]
    n_target_pieces = tbp_start[link + 1] - tbp_start[link] + 1
    piece = _piece(value, sbp, sbp_start[link], sbp_start[link + 1]) * n_target_pieces
    piece += _piece(target_value, tbp, tbp_start[link], tbp_start[link + 1])
    return piece_param[piece_start[link] + piece]


@numba.njit(cache=True, inline="always")
def _tangent_stage(state, theta, column, stage, cog, links, sbp, tbp):  # type: ignore[no-untyped-def]
    """One synchronous stage on x and its tangents: all targets computed, then all written.

    Term -1 of a target is its self weight (if any), terms 0.. its linkages, in the order
    (and so with the sums) of kernels._stage.
    """
    x, dx, live, scratch, dscratch, scratch_live = state
    targets, self_param, link_start, bounds = cog
    source, target = links[0], links[1]
    first, last = bounds[stage], bounds[stage + 1]
    for g in range(first, last):
        row = g - first
        _clear_row(dscratch, row)
        scratch_live[row] = False
        acc = 0.0
        for term in range(-1 if self_param[g] >= 0 else 0, link_start[g + 1] - link_start[g]):
            if term < 0:
                slot, p = targets[g], self_param[g]
            else:
                link = link_start[g] + term
                slot = source[link]
                p = _chosen_piece(link, x[slot], x[target[link]], links, sbp, tbp)
            weight, value = theta[p], x[slot]
            acc = weight * value if term < 0 else acc + weight * value
            if live[slot]:
                scratch_live[row] = True
                for k in range(dscratch.shape[1]):
                    dscratch[row, k] += weight * dx[slot, k]
            if column[p] >= 0:
                scratch_live[row] = True
                dscratch[row, column[p]] += value
        scratch[row] = acc
    for g in range(first, last):
        row = g - first
        x[targets[g]] = scratch[row]
        live[targets[g]] = scratch_live[row]
        if scratch_live[row]:
            _copy_row(dx, targets[g], dscratch, row)


@numba.njit(cache=True, inline="always")
def _term(family, value, a, b, c):  # type: ignore[no-untyped-def]
    """A perception term of parameters (a, b, c) and its derivatives by each of them.

    An absent parameter is 0, which adds nothing: the same sum as kernels._perceive.
    """
    if family == FAMILY_AFFINE:
        return a * value + b, value, 1.0, 0.0
    if family == FAMILY_EXPONENTIAL:
        decay = math.exp(-b * value)
        return a * decay + c, decay, -a * value * decay, 1.0
    if value != 0.0:
        return a, 1.0, 0.0, 0.0
    return b, 0.0, 1.0, 0.0


@numba.njit(cache=True, inline="always")
def _tangent_perceive(state, u, theta, column, perception):  # type: ignore[no-untyped-def]
    """Rational reasoning and the derivatives of each term with respect to its parameters."""
    x, dx, live = state[0], state[1], state[2]
    rpk_slots, term_target, term_input, term_family, term_params = perception
    for k in range(rpk_slots.shape[0]):
        x[rpk_slots[k]] = 0.0
        _clear_row(dx, rpk_slots[k])
        live[rpk_slots[k]] = False
    for k in range(term_target.shape[0]):
        slot = term_target[k]
        p0, p1, p2 = term_params[k, 0], term_params[k, 1], term_params[k, 2]
        term, d0, d1, d2 = _term(
            term_family[k], u[term_input[k]], theta[p0], theta[p1] if p1 >= 0 else 0.0,
            theta[p2] if p2 >= 0 else 0.0,
        )  # fmt: skip
        x[slot] += term
        for p, slope in ((p0, d0), (p1, d1), (p2, d2)):
            if p >= 0 and column[p] >= 0:
                dx[slot, column[p]] += slope
                live[slot] = True


@numba.njit(cache=True, inline="always")
def _write_step(out, tangents, b, r, s, x, dx, live):  # type: ignore[no-untyped-def]
    for j in range(x.shape[0]):
        out[b, r, s, j] = x[j]
        for k in range(dx.shape[1]):
            tangents[b, r, s, j, k] = dx[j, k] if live[j] else 0.0


@numba.njit(cache=True)
def _tangent_jobs(first, last, arguments):  # type: ignore[no-untyped-def]
    """Jobs first..last-1 of the (set, run) pairs; the argument layout of `run_with_tangents`."""
    theta, column, perceived, initial, reset_values, reset_mask = arguments[:6]
    iterations, pk_each_iteration, perception, cog, links, sbp, tbp = arguments[6:13]
    out, tangents = arguments[13], arguments[14]
    n_runs, n_steps = perceived.shape[0], perceived.shape[1]
    n_slots, n_wrt = initial.shape[1], tangents.shape[4]
    x = np.empty(n_slots)
    dx = np.zeros((n_slots, n_wrt))
    live = np.zeros(n_slots, dtype=np.bool_)
    state = (x, dx, live, np.empty(n_slots), np.empty((n_slots, n_wrt)), live.copy())
    for job in range(first, last):
        b = job // n_runs
        r = job % n_runs
        th = theta[b]
        for j in range(n_slots):
            x[j] = initial[r, j]
            live[j] = False
        if n_steps == 0 or not reset_mask[r, 0]:
            _tangent_stage(state, th, column, STAGE_BIAS, cog, links, sbp, tbp)
        for s in range(n_steps):
            if reset_mask[r, s]:
                for j in range(n_slots):
                    v = reset_values[r, s, j]
                    if not math.isnan(v):
                        x[j] = v
                        live[j] = False
                _tangent_stage(state, th, column, STAGE_BIAS, cog, links, sbp, tbp)
            _tangent_perceive(state, perceived[r, s], th, column, perception)
            for it in range(iterations):
                if it == 0 or pk_each_iteration:
                    _tangent_stage(state, th, column, STAGE_PK, cog, links, sbp, tbp)
                _tangent_stage(state, th, column, STAGE_STATES, cog, links, sbp, tbp)
                _tangent_stage(state, th, column, STAGE_BIAS, cog, links, sbp, tbp)
            _write_step(out, tangents, b, r, s, x, dx, live)


@numba.njit(cache=True)
def _serial_tangents(n_jobs, arguments):  # type: ignore[no-untyped-def]
    _tangent_jobs(0, n_jobs, arguments)


@numba.njit(cache=True, parallel=True)
def _parallel_tangents(n_jobs, jobs, tables, outputs):  # type: ignore[no-untyped-def]
    # The parallel loop captures arrays and scalars only, never a tuple: unpack every
    # argument here and repack it inside the loop.
    theta, column, perceived, initial, reset_values, reset_mask = jobs
    iterations, pk_each_iteration, perception, cog, links, sbp, tbp = tables
    out, tangents = outputs
    q0, q1, q2, q3, q4 = perception
    g0, g1, g2, g3 = cog
    k0, k1, k2, k3, k4, k5 = links
    n_chunks = min(n_jobs, CHUNKS)
    for chunk in numba.prange(n_chunks):
        arguments = (
            theta, column, perceived, initial, reset_values, reset_mask, iterations,
            pk_each_iteration, (q0, q1, q2, q3, q4), (g0, g1, g2, g3),
            (k0, k1, k2, k3, k4, k5), sbp, tbp, out, tangents,
        )  # fmt: skip
        _tangent_jobs(chunk * n_jobs // n_chunks, (chunk + 1) * n_jobs // n_chunks, arguments)


def _arrays(table: Any, names: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """The named array fields of a table, in the order the kernel unpacks them."""
    return tuple(getattr(table, name) for name in names)


def parameter_columns(model: CompiledModel, wrt: IntArray) -> IntArray:
    """For every theta index, its column among the tangents, -1 where it is not tracked."""
    wrt = np.asarray(wrt, dtype=np.int64).reshape(-1)
    n_parameters = len(model.parameters)
    if wrt.size and (wrt.min() < 0 or wrt.max() >= n_parameters):
        raise ParameterError(f"parameter indices must lie in 0..{n_parameters - 1}")
    if np.unique(wrt).size != wrt.size:
        raise ParameterError("each parameter may be differentiated against only once")
    column = np.full(n_parameters, -1, dtype=np.int64)
    column[wrt] = np.arange(wrt.size)
    return column


def run_with_tangents(
    model: CompiledModel,
    theta: FloatArray,
    wrt: IntArray,
    perceived: FloatArray,
    initial: FloatArray,
    reset_values: FloatArray,
    reset_mask: np.ndarray,
) -> tuple[FloatArray, FloatArray]:
    """Every slot after every step (B, R, S, n_slots), as kernels.run, and its derivatives
    with respect to theta[wrt] (B, R, S, n_slots, E), for the same arguments.
    """
    n_sets, (n_runs, n_steps) = theta.shape[0], perceived.shape[:2]
    n_slots, n_wrt = len(model.slots), int(np.size(wrt))
    out = np.empty((n_sets, n_runs, n_steps, n_slots))
    tangents = np.empty((n_sets, n_runs, n_steps, n_slots, n_wrt))
    jobs = (
        _kernel_array(theta, np.float64),
        parameter_columns(model, wrt),
        _kernel_array(perceived, np.float64),
        _kernel_array(initial, np.float64),
        _kernel_array(reset_values, np.float64),
        _kernel_array(reset_mask, np.bool_),
    )
    tables = (
        model.iterations,
        model.pk_each_iteration,
        _arrays(model.perception, ("rpk_slots", "target", "input", "family", "params")),
        _arrays(model.cognition, ("targets", "self_param", "link_start", "stage_bounds")),
        _arrays(
            model.linkages,
            (
                "source",
                "target",
                "piece_start",
                "piece_param",
                "source_bp_start",
                "target_bp_start",
            ),
        ),
        model.linkages.source_bp,
        model.linkages.target_bp,
    )
    n_jobs = n_sets * n_runs
    if n_jobs * n_steps * (n_wrt + 1) >= PARALLEL_WORK:
        _parallel_tangents(n_jobs, jobs, tables, (out, tangents))
    else:
        _serial_tangents(n_jobs, (*jobs, *tables, out, tangents))
    return out, tangents
