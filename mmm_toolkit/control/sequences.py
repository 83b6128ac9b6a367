"""Predictions of candidate sequences from a model state, each shared prefix simulated once.

Sequences that begin alike predict alike until they part. Level k of a look-ahead (the
steps of its decision k) is therefore simulated once per distinct prefix of k + 1
decisions, in one batched kernel call per level; each run continues the run of its prefix
without the biases recomputed, so its steps equal those of the one long run bit for bit.
Horizon 3 over 12 candidates simulates 12 + 144 + 1,728 prefixes of one level each instead
of 1,728 runs of all three levels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mmm_toolkit.compile import kernels
from mmm_toolkit.compile.model import CompiledModel, FloatArray, IntArray
from mmm_toolkit.simulate import ModelState


@dataclass(frozen=True)
class PrefixTree:
    """The distinct prefixes of candidate sequences (N, h), level by level.

    Level k spans the steps bounds[k] to bounds[k + 1] - 1 of a sequence's inputs and ends
    at its scored step. Per level: ``representative``, one sequence of each distinct prefix;
    ``parent``, each prefix's prefix on the level before (level 0: 0, the root); ``prefix``,
    each sequence's prefix.
    """

    bounds: IntArray
    representative: tuple[IntArray, ...]
    parent: tuple[IntArray, ...]
    prefix: tuple[IntArray, ...]

    @classmethod
    def of(cls, sequences: IntArray, scored: IntArray) -> PrefixTree:
        """The tree of sequences (N, h) whose level k ends at the step scored[k]."""
        representative: list[IntArray] = []
        parent: list[IntArray] = []
        prefix: list[IntArray] = []
        width = int(sequences.max(initial=0)) + 1
        code = np.zeros(len(sequences), dtype=np.int64)
        for k in range(sequences.shape[1]):
            # A prefix of k + 1 decisions as one number: its prefix's index, then decision k.
            code = code * width + sequences[:, k]
            _, first, inverse = np.unique(code, return_index=True, return_inverse=True)
            parent.append(prefix[-1][first] if prefix else np.zeros(len(first), dtype=np.int64))
            representative.append(first)
            prefix.append(inverse)
            code = inverse.astype(np.int64)
        bounds = np.concatenate([[0], np.asarray(scored) + 1]).astype(np.int64)
        return cls(bounds, tuple(representative), tuple(parent), tuple(prefix))


def predict(
    model: CompiledModel,
    theta: FloatArray,
    state: ModelState,
    inputs: FloatArray,
    tree: PrefixTree,
) -> FloatArray:
    """Every slot at the scored steps (N, h, n_slots) of sequences with raw inputs (N, S, n).

    theta: one parameter set (P,); the sequences continue from `state`.
    """
    # Perceived once over the whole sequences: a keep_last input holds across levels.
    perceived = state.perceive(model, inputs)
    batch = theta[None, :]
    scored: list[FloatArray] = []
    last = state.x[None, :]  # the root: every prefix of level 0 continues the state
    for k, (first, end) in enumerate(zip(tree.bounds[:-1], tree.bounds[1:], strict=True)):
        rows = perceived[tree.representative[k], first:end]
        start = last[tree.parent[k]]
        last = kernels.free_run(model, batch, rows, start, bias_current=k > 0)[0, :, -1]
        scored.append(last[tree.prefix[k]])
    return np.stack(scored, axis=1)
