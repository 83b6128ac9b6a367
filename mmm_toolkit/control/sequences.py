"""Predictions of candidate sequences from a model state, each shared prefix simulated once.

Sequences that begin alike predict alike until they part. Level k of a look-ahead (the
steps of its decision k) is therefore simulated once per distinct prefix of k + 1
decisions, in one batched kernel call per level; each run continues the run of its prefix
(its slot values, without the biases recomputed, and its held keep_last inputs), so its
steps equal those of the one long run from the state bit for bit. Horizon 3 over 12
candidates simulates 12 + 144 + 1,728 prefixes of one level each instead of 1,728 runs of
all three levels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mmm_toolkit.compile import kernels
from mmm_toolkit.compile.model import CompiledModel, FloatArray, IntArray
from mmm_toolkit.simulate import ModelState, held_after, perceive_after


@dataclass(frozen=True)
class PrefixTree:
    """The distinct prefixes of candidate sequences (N, h), level by level.

    Per level: ``representative``, one sequence of each distinct prefix; ``parent``, each
    prefix's prefix on the level before (level 0: 0, the root); ``prefix``, each sequence's
    prefix.
    """

    representative: tuple[IntArray, ...]
    parent: tuple[IntArray, ...]
    prefix: tuple[IntArray, ...]

    @classmethod
    def of(cls, sequences: IntArray) -> PrefixTree:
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
        return cls(tuple(representative), tuple(parent), tuple(prefix))


def predict(
    model: CompiledModel,
    theta: FloatArray,
    state: ModelState,
    levels: Sequence[FloatArray],
    tree: PrefixTree,
) -> FloatArray:
    """Every slot at the last step of each level (N, h, n_slots), for one parameter set (P,).

    levels: per level k, the raw inputs (P_k, steps, n_inputs) of its distinct prefixes, in
    the order of ``tree.representative[k]``; the sequences continue from `state`.
    """
    batch = theta[None, :]
    scored: list[FloatArray] = []
    last, held = state.x[None, :], state.held[None, :]  # the root
    for k, raw in enumerate(levels):
        parent = tree.parent[k]
        perceived = perceive_after(model, held[parent], raw, state.normalization)
        start = last[parent]
        current = k > 0 or state.bias_current
        last = kernels.free_run(model, batch, perceived, start, bias_current=current)[0, :, -1]
        held = held_after(model, held[parent], raw)
        scored.append(last[tree.prefix[k]])
    return np.stack(scored, axis=1)
