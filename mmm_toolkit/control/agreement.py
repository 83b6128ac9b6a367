"""How often `mmm check`'s verdict agrees with free runs, on parameter sets of known behaviour.

Parameter sets are drawn uniformly within the bounds of the estimated parameters (on their
search scale). Each runs freely over the given sessions' inputs for `steps` steps from the
model's initial state; with g the largest |state| over the last quarter of the steps divided by
the largest over the second quarter, a set is *diverging* when g >= DIVERGING_GROWTH (or a
value is not finite) and *bounded* when g <= BOUNDED_GROWTH. Sets in between (slow growth or
slow settling) have no known behaviour within the horizon and are not drawn. Half of the sample
is diverging, half bounded, the first of each in the seeded stream.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mmm_toolkit.compile.model import CompiledModel, FloatArray
from mmm_toolkit.control.stability import UNSTABLE, analyse
from mmm_toolkit.simulate import simulate
from mmm_toolkit.spec.model import ModelSpec

DIVERGING_GROWTH = 4.0
BOUNDED_GROWTH = 1.5
_BATCH = 256
_MAX_BATCHES = 64


@dataclass(frozen=True)
class Agreement:
    seed: int
    steps: int
    diverging: tuple[bool, ...]  # the free runs' truth per set
    verdicts: tuple[str, ...]
    paper_w: tuple[float, ...]
    certified: tuple[bool, ...]

    @property
    def agree(self) -> int:
        return sum((v == UNSTABLE) == d for v, d in zip(self.verdicts, self.diverging, strict=True))

    @property
    def paper_agree(self) -> int:
        return sum((w >= 1.0) == d for w, d in zip(self.paper_w, self.diverging, strict=True))

    def as_dict(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "steps": self.steps,
            "sets": len(self.verdicts),
            "diverging": sum(self.diverging),
            "agree": self.agree,
            "paper_w_agree": self.paper_agree,
            "certified": sum(self.certified),
            "missed_divergence": sum(
                d and v != UNSTABLE for v, d in zip(self.verdicts, self.diverging, strict=True)
            ),
            "false_alarms": sum(
                not d and v == UNSTABLE for v, d in zip(self.verdicts, self.diverging, strict=True)
            ),
            "rule": {
                "draw": "uniform within the bounds on the search scale",
                "diverging_growth": DIVERGING_GROWTH,
                "bounded_growth": BOUNDED_GROWTH,
            },
        }


def growth(model: CompiledModel, values: FloatArray) -> FloatArray:
    """g per parameter set of a free run's values (B, R, S, n_slots); inf when not finite."""
    states = np.abs(values[..., model.state_slots])
    quarter = values.shape[2] // 4
    with np.errstate(invalid="ignore", over="ignore"):
        late = states[:, :, -quarter:].max(axis=(1, 2, 3))
        middle = states[:, :, quarter : 2 * quarter].max(axis=(1, 2, 3))
        ratio = late / np.maximum(middle, 1e-300)
    return np.where(np.isfinite(states).all(axis=(1, 2, 3)), ratio, np.inf)


def known_sets(
    model: CompiledModel,
    inputs: FloatArray,
    normalization: Mapping[str, float],
    *,
    count: int,
    steps: int,
    seed: int,
) -> tuple[FloatArray, list[bool]]:
    """`count` parameter sets (count, P), half diverging, and their truth."""
    rng = np.random.default_rng(seed)
    lower, upper = model.bounds()
    low, high = model.to_search_scale(lower), model.to_search_scale(upper)
    wanted = {True: count // 2, False: count - count // 2}
    chosen: dict[bool, list[FloatArray]] = {True: [], False: []}
    for _ in range(_MAX_BATCHES):
        free = model.from_search_scale(rng.uniform(low, high, size=(_BATCH, len(lower))))
        theta = model.with_estimated(free)
        result = simulate(model, theta, inputs[:, :steps], normalization=normalization)
        for t, g in zip(theta, growth(model, result.values), strict=True):
            kind = (
                bool(g >= DIVERGING_GROWTH)
                if g >= DIVERGING_GROWTH or g <= BOUNDED_GROWTH
                else None
            )
            if kind is not None and len(chosen[kind]) < wanted[kind]:
                chosen[kind].append(t)
        if all(len(chosen[k]) == wanted[k] for k in wanted):
            break
    sets = chosen[True] + chosen[False]
    truth = [True] * len(chosen[True]) + [False] * len(chosen[False])
    return np.array(sets).reshape(len(sets), len(model.parameters)), truth


def agreement(
    spec: ModelSpec,
    model: CompiledModel,
    inputs: FloatArray,
    normalization: Mapping[str, float],
    *,
    count: int = 24,
    steps: int = 40,
    seed: int = 0,
    certify: bool = True,
) -> Agreement:
    """The verdicts of `count` known sets against their free runs (inputs: (R, S, n_inputs))."""
    sets, truth = known_sets(model, inputs, normalization, count=count, steps=steps, seed=seed)
    reports = [
        analyse(spec, model, theta, normalization=normalization, certify=certify) for theta in sets
    ]
    return Agreement(
        seed,
        steps,
        tuple(truth),
        tuple(r.verdict for r in reports),
        tuple(r.paper_w_spectral_radius for r in reports),
        tuple(r.certified for r in reports),
    )
