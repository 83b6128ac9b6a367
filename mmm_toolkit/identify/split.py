"""Training and test points: the authors' blocked random split and a chronological one.

Only target points are split (the first point of a session is never a target). Test points
never select parameters, a start or a simplification step; they are only reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from mmm_toolkit.compile.model import BoolArray
from mmm_toolkit.errors import DataError
from mmm_toolkit.identify.dataset import Dataset

SplitMethod = Literal["authors", "chronological"]


@dataclass(frozen=True)
class Split:
    """Point masks over a Dataset's points; a point is in at most one of them."""

    train: BoolArray
    test: BoolArray
    method: str
    seed: int

    def pairs(self, dataset: Dataset, part: Literal["train", "test"]) -> list[list[int]]:
        """[[session, index], ...] of the part's points, the tidy file's keys."""
        mask = self.train if part == "train" else self.test
        origin = dataset.origin
        return [[int(origin.session[i]), int(origin.index[i])] for i in np.flatnonzero(mask)]


def blocked_train_mask(
    n: int, block: int, train_per_block: int, rng: np.random.Generator
) -> BoolArray:
    """The authors' rule over n targets in time order.

    Blocks of `block` points, `train_per_block` of each drawn for training; the points of an
    incomplete last block go to training until round(n * train_per_block / block) are.
    """
    if not 0 < train_per_block <= block:
        raise DataError(f"cannot draw {train_per_block} training points from blocks of {block}")
    train = np.zeros(n, dtype=bool)
    full = n // block
    for b in range(full):
        chosen = rng.choice(block, size=train_per_block, replace=False)
        train[b * block + chosen] = True
    wanted = round(n * train_per_block / block)
    for i in range(full * block, n):
        if train.sum() < wanted:
            train[i] = True
    return train


def split_dataset(
    dataset: Dataset,
    method: SplitMethod = "authors",
    *,
    seed: int = 0,
    block: int = 3,
    train_per_block: int = 2,
) -> Split:
    """Split the target points of `dataset` (see the module docstring)."""
    targets = np.flatnonzero(dataset.targets())
    n = len(targets)
    if n < 2:
        raise DataError(
            f"{dataset.origin.source[0]}: {n} target point(s); a fit needs at least 2 points "
            "after the first of each session"
        )
    if method == "authors":
        chosen = blocked_train_mask(n, block, train_per_block, np.random.default_rng(seed))
    elif method == "chronological":
        chosen = np.arange(n) < round(n * train_per_block / block)
    else:
        raise DataError(f"unknown split '{method}' (use authors or chronological)")
    train = np.zeros(dataset.n_points, dtype=bool)
    test = np.zeros(dataset.n_points, dtype=bool)
    train[targets[chosen]] = True
    test[targets[~chosen]] = True
    return Split(train, test, method, seed)
