"""Synthetic data from a model file alone: random inputs and answers in their declared ranges.

Structural identifiability asks what *any* data of the declared kind could determine, so the
data are drawn, not measured: every data point gets each input at random in its declared
range (boolean 0/1, integer, continuous) and each measured state a random answer in its
range. The table is a tidy session table, turned into a Dataset by the same
:func:`~mmm_toolkit.identify.dataset.build_dataset` as real data, so hidden states are reset
by their declared ``teacher_forcing`` rule and inputs are normalized as in a fit.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from mmm_toolkit.compile.model import CompiledModel
from mmm_toolkit.identify.dataset import Dataset, build_dataset
from mmm_toolkit.spec.model import ModelSpec, Variable, VariableType

#: Width of the range of an input or answer with an open end (null in the model file); the
#: interval starts at the closed end, or is [0, OPEN_RANGE_WIDTH] when both ends are open.
#: Normalization by the participant's maximum makes normalized inputs relative anyway.
OPEN_RANGE_WIDTH = 10.0

#: The range of a measured state without a declared one: answers are mapped to [-1, 1].
ANSWER_RANGE = (-1.0, 1.0)

SESSIONS = 4
POINTS_PER_SESSION = 30
PARTICIPANT = "synthetic"


def value_range(
    variable: Variable, default: tuple[float, float] = (0.0, OPEN_RANGE_WIDTH)
) -> tuple[float, float]:
    """The closed interval values are drawn from (open ends closed as documented above)."""
    low, high = variable.range if variable.range is not None else (None, None)
    if low is None and high is None:
        return default
    if low is None:
        assert high is not None
        return high - OPEN_RANGE_WIDTH, high
    if high is None:
        return low, low + OPEN_RANGE_WIDTH
    return low, high


def _draw(variable: Variable, rng: np.random.Generator, size: int) -> np.ndarray:
    if variable.type is VariableType.BOOLEAN:
        return rng.integers(0, 2, size).astype(np.float64)
    low, high = value_range(variable)
    if variable.type is VariableType.INTEGER:
        return rng.integers(int(np.ceil(low)), int(np.floor(high)) + 1, size).astype(np.float64)
    return rng.uniform(low, high, size)


def synthetic_table(
    model: CompiledModel,
    spec: ModelSpec,
    seed: int,
    sessions: int = SESSIONS,
    points: int = POINTS_PER_SESSION,
) -> pd.DataFrame:
    """A tidy table of one synthetic participant: `sessions` x `points` data points."""
    rng = np.random.default_rng(seed)
    size = sessions * points
    table = pd.DataFrame(
        {
            "participant": PARTICIPANT,
            "session": np.repeat(np.arange(1, sessions + 1), points),
            "index": np.tile(np.arange(points), sessions),
            "episode": np.tile(np.arange(points), sessions),
            "kind": "end",
            "time": np.tile(np.arange(points, dtype=np.float64), sessions),
        }
    )
    for input_id in model.inputs.ids:
        table[input_id] = _draw(spec.variables[input_id], rng, size)
    for variable_id in model.measured_ids:
        low, high = value_range(spec.variables[variable_id], ANSWER_RANGE)
        table[variable_id] = rng.uniform(low, high, size)
    return table


def synthetic_dataset(model: CompiledModel, spec: ModelSpec, seed: int) -> Dataset:
    """The Dataset of :func:`synthetic_table`, built as real data are."""
    return build_dataset(model, spec, synthetic_table(model, spec, seed))
