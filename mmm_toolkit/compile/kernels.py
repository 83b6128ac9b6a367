"""The numba kernel that steps a compiled model for a batch of parameter sets and runs.

One call evaluates B parameter sets x R runs x S steps; the (set, run) pairs are independent
and, for large batches, spread over the cores (small ones run on the calling thread, since
waking the thread pool costs milliseconds). Within a run the steps are sequential by nature
(each step starts from the last one's state), which is why this loop is compiled rather than
vectorized: numpy's per-call overhead on arrays of a dozen values would dominate a free run.

Sums follow the order of the model file (self term first, then the linkages as listed), the
order of the authors' code, so results agree with it to the last bit wherever libm does.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from mmm_toolkit.compile.model import (
    FAMILY_AFFINE,
    FAMILY_EXPONENTIAL,
    STAGE_BIAS,
    STAGE_PK,
    STAGE_STATES,
    CompiledModel,
    FloatArray,
)


@numba.njit(cache=True, inline="always")
def _piece(value: float, breakpoints: np.ndarray, start: int, end: int) -> int:
    piece = 0
    for k in range(start, end):
        if value >= breakpoints[k]:
            piece += 1
    return piece


@numba.njit(cache=True, inline="always")
def _stage(x, scratch, theta, stage, cog, links, sbp, tbp):  # type: ignore[no-untyped-def]
    """Synchronous update of one stage: all targets from the current x, then all written.

    cog = (targets, self_param, link_start, stage_bounds); links = (source, target,
    piece_start, piece_param, source_bp_start, target_bp_start).
    """
    targets, self_param, link_start, bounds = cog
    source, target, piece_start, piece_param, sbp_start, tbp_start = links
    first, last = bounds[stage], bounds[stage + 1]
    for g in range(first, last):
        acc = 0.0
        if self_param[g] >= 0:
            acc = theta[self_param[g]] * x[targets[g]]
        for link in range(link_start[g], link_start[g + 1]):
            value = x[source[link]]
            n_target_pieces = tbp_start[link + 1] - tbp_start[link] + 1
            piece = _piece(value, sbp, sbp_start[link], sbp_start[link + 1]) * n_target_pieces
            piece += _piece(x[target[link]], tbp, tbp_start[link], tbp_start[link + 1])
            acc += theta[piece_param[piece_start[link] + piece]] * value
        scratch[g - first] = acc
    for g in range(first, last):
        x[targets[g]] = scratch[g - first]


@numba.njit(cache=True, inline="always")
def _perceive(x, u, theta, perception):  # type: ignore[no-untyped-def]
    """Rational reasoning: every rpk slot as the sum of its terms, in the listed order."""
    rpk_slots, term_target, term_input, term_family, term_params = perception
    for k in range(rpk_slots.shape[0]):
        x[rpk_slots[k]] = 0.0
    for k in range(term_target.shape[0]):
        value = u[term_input[k]]
        p0, p1, p2 = term_params[k, 0], term_params[k, 1], term_params[k, 2]
        family = term_family[k]
        if family == FAMILY_AFFINE:
            term = theta[p0] * value
            if p1 >= 0:
                term += theta[p1]
        elif family == FAMILY_EXPONENTIAL:
            term = theta[p0] * math.exp(-theta[p1] * value)
            if p2 >= 0:
                term += theta[p2]
        else:
            term = theta[p0] if value != 0.0 else theta[p1]
        x[term_target[k]] += term


@numba.njit(cache=True, inline="always")
def _run_jobs(first, last, arguments):  # type: ignore[no-untyped-def]
    """Jobs first..last-1 of the (set, run) pairs, with buffers allocated once.

    arguments: theta (B, P); perceived (R, S, n_inputs), normalized; initial (R, n_slots);
    reset_values (R, S, n_slots), NaN = keep the model's value; reset_mask (R, S);
    bias_current (the initial biases are those of the initial states); iterations;
    pk_each_iteration; the perception, cognition and linkage tables; the source and target
    breakpoints; out (B, R, S, n_slots).
    """
    theta, perceived, initial, reset_values, reset_mask, bias_current = arguments[:6]
    iterations, pk_each_iteration, perception, cog, links, sbp, tbp, out = arguments[6:]
    n_runs, n_steps = perceived.shape[0], perceived.shape[1]
    n_slots = initial.shape[1]
    x = np.empty(n_slots)
    scratch = np.empty(n_slots)
    for job in range(first, last):
        b = job // n_runs
        r = job % n_runs
        th = theta[b]
        x[:] = initial[r]
        # A reset before step 1 recomputes the bias anyway.
        if not bias_current and (n_steps == 0 or not reset_mask[r, 0]):
            _stage(x, scratch, th, STAGE_BIAS, cog, links, sbp, tbp)
        for s in range(n_steps):
            if reset_mask[r, s]:
                for j in range(n_slots):
                    v = reset_values[r, s, j]
                    if not math.isnan(v):
                        x[j] = v
                _stage(x, scratch, th, STAGE_BIAS, cog, links, sbp, tbp)
            _perceive(x, perceived[r, s], th, perception)
            for it in range(iterations):
                if it == 0 or pk_each_iteration:
                    _stage(x, scratch, th, STAGE_PK, cog, links, sbp, tbp)
                _stage(x, scratch, th, STAGE_STATES, cog, links, sbp, tbp)
                _stage(x, scratch, th, STAGE_BIAS, cog, links, sbp, tbp)
            out[b, r, s] = x


@numba.njit(cache=True)
def _serial_kernel(n_jobs, arguments):  # type: ignore[no-untyped-def]
    _run_jobs(0, n_jobs, arguments)


@numba.njit(cache=True, parallel=True)
def _parallel_kernel(n_jobs, arguments):  # type: ignore[no-untyped-def]
    # A parallel loop cannot capture tuples, only arrays and scalars: unpack every table
    # here and pack them again inside the loop.
    theta, perceived, initial, reset_values, reset_mask, bias_current = arguments[:6]
    iterations, pk_each_iteration, perception, cog, links, sbp, tbp, out = arguments[6:]
    p0, p1, p2, p3, p4 = perception
    c0, c1, c2, c3 = cog
    l0, l1, l2, l3, l4, l5 = links
    n_chunks = min(n_jobs, CHUNKS)
    for chunk in numba.prange(n_chunks):
        packed = (
            theta, perceived, initial, reset_values, reset_mask, bias_current, iterations,
            pk_each_iteration,
            (p0, p1, p2, p3, p4), (c0, c1, c2, c3), (l0, l1, l2, l3, l4, l5), sbp, tbp,
            out,
        )  # fmt: skip
        _run_jobs(chunk * n_jobs // n_chunks, (chunk + 1) * n_jobs // n_chunks, packed)


#: Chunks of (set, run) jobs that the parallel kernel spreads over the threads.
CHUNKS = 64
#: Below this many run-steps, waking the thread pool costs more than it saves.
PARALLEL_WORK = 2_000
#: The parallel kernel spreads (set, run) jobs over the threads: one job cannot be spread.
PARALLEL_JOBS = 2


def _kernel_array(array: np.ndarray, dtype: type) -> np.ndarray:
    """C-contiguous and writeable, so every call has the same numba signature (one compile)."""
    return np.require(array, dtype=dtype, requirements=["C", "W"])


def run(
    model: CompiledModel,
    theta: FloatArray,
    perceived: FloatArray,
    initial: FloatArray,
    reset_values: FloatArray,
    reset_mask: np.ndarray,
    *,
    bias_current: bool = False,
) -> FloatArray:
    """Every slot after every step, shape (B, R, S, n_slots).

    bias_current: the initial values are the last step of an earlier run, whose biases are
    already those of its states, so they are not recomputed before step 1 and the run
    continues that one exactly (recomputing a bias that reads a bias would change it).
    """
    per, cog, links = model.perception, model.cognition, model.linkages
    n_sets, (n_runs, n_steps) = theta.shape[0], perceived.shape[:2]
    out = np.empty((n_sets, n_runs, n_steps, len(model.slots)))
    n_jobs = n_sets * n_runs
    parallel = n_jobs >= PARALLEL_JOBS and n_jobs * n_steps >= PARALLEL_WORK
    kernel = _parallel_kernel if parallel else _serial_kernel
    arguments = (
        _kernel_array(theta, np.float64),
        _kernel_array(perceived, np.float64),
        _kernel_array(initial, np.float64),
        _kernel_array(reset_values, np.float64),
        _kernel_array(reset_mask, np.bool_),
        bias_current,
        model.iterations,
        model.pk_each_iteration,
        (per.rpk_slots, per.target, per.input, per.family, per.params),
        (cog.targets, cog.self_param, cog.link_start, cog.stage_bounds),
        (
            links.source,
            links.target,
            links.piece_start,
            links.piece_param,
            links.source_bp_start,
            links.target_bp_start,
        ),
        links.source_bp,
        links.target_bp,
        out,
    )
    kernel(n_jobs, arguments)
    return out


def free_run(
    model: CompiledModel,
    theta: FloatArray,
    perceived: FloatArray,
    initial: FloatArray,
    *,
    bias_current: bool = False,
) -> FloatArray:
    """:func:`run` without resets: every slot after every step, shape (B, R, S, n_slots)."""
    n_runs, n_steps = perceived.shape[:2]
    reset_values = np.full((n_runs, n_steps, len(model.slots)), np.nan)
    reset_mask = np.zeros((n_runs, n_steps), dtype=np.bool_)
    return run(
        model, theta, perceived, initial, reset_values, reset_mask, bias_current=bias_current
    )
