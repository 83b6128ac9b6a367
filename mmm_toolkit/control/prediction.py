"""How candidates become the inputs of a look-ahead: the person's predicted inputs.

A look-ahead over decisions c_1..c_h from the current state takes the steps: the finished
episode's end inputs with c_1's reward (when an episode has just finished), the ``start`` of
the episode c_1 begins; then for each further c_k the ``end`` of the episode before it with
c_k's reward and the ``start`` of the next. The cost is scored after each ``start``.
A regressed input is a per-person polynomial in the regressor, fitted on their training data
points of the declared kinds and clipped to the input's declared range.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mmm_toolkit.compile.model import FloatArray, IntArray
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.errors import DataError
from mmm_toolkit.spec.model import InputRegression, ModelSpec, PredictedPoint


@dataclass(frozen=True)
class PointTemplate:
    """The inputs of one predicted data point as a function of the candidate values."""

    steps: int
    base: FloatArray  # (n_inputs,) fixed values, 0 elsewhere
    regressor: int  # column in the candidates of the regressor, -1 for none
    regressed: IntArray  # input columns predicted by the regression
    coefficients: FloatArray  # (len(regressed), degree + 1), lowest power first
    low: FloatArray  # clip range of each regressed input
    high: FloatArray

    def inputs(self, regressor_values: FloatArray) -> FloatArray:
        """Inputs (N, n_inputs) for N values of the regressor (or N copies without one)."""
        rows = np.broadcast_to(self.base, (len(regressor_values), len(self.base))).copy()
        if self.regressed.size:
            powers = regressor_values[:, None] ** np.arange(self.coefficients.shape[1])
            predicted = powers @ self.coefficients.T
            rows[:, self.regressed] = np.clip(predicted, self.low, self.high)
        return rows


def _fit(
    spec: ModelSpec, regression: InputRegression, training: pd.DataFrame
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Coefficients (n_inputs, degree + 1) and clip ranges of one declared regression."""
    rows = training[training["kind"].isin(regression.kinds)]
    columns = [regression.regressor, *regression.inputs]
    missing = [c for c in columns if c not in rows.columns]
    if missing:
        raise DataError(f"the training data lack the column(s) {', '.join(missing)}")
    rows = rows[columns].apply(pd.to_numeric, errors="coerce").dropna()
    x = rows[regression.regressor].to_numpy(float)
    if len(np.unique(x)) == 0:
        raise DataError(
            f"no training data point of kind {'/'.join(regression.kinds)} to regress "
            f"{', '.join(regression.inputs)} on {regression.regressor}"
        )
    # A person seen at fewer levels than the degree needs gets the polynomial the data allow.
    degree = min(regression.degree, len(np.unique(x)) - 1)
    coefficients = np.zeros((len(regression.inputs), regression.degree + 1))
    for k, input_id in enumerate(regression.inputs):
        fitted = np.polynomial.polynomial.polyfit(x, rows[input_id].to_numpy(float), degree)
        coefficients[k, : degree + 1] = fitted
    ranges = [spec.variables[i].range or (None, None) for i in regression.inputs]
    low = np.array([-np.inf if lo is None else lo for lo, _ in ranges])
    high = np.array([np.inf if hi is None else hi for _, hi in ranges])
    return coefficients, low, high


def point_template(
    spec: ModelSpec, problem: ControlProblem, point: PredictedPoint, training: pd.DataFrame
) -> PointTemplate:
    """One declared predicted point, its regression fitted on this person's training data."""
    ids = problem.model.inputs.ids
    base = np.zeros(len(ids))
    for input_id, value in point.values.items():
        base[ids.index(input_id)] = value
    regression = point.regression
    if regression is None:
        empty = np.zeros(0)
        return PointTemplate(
            point.steps, base, -1, np.zeros(0, np.int64), empty[:, None], empty, empty
        )
    coefficients, low, high = _fit(spec, regression, training)
    return PointTemplate(
        point.steps,
        base,
        problem.candidate_ids.index(regression.regressor),
        np.array([ids.index(i) for i in regression.inputs], dtype=np.int64),
        coefficients,
        low,
        high,
    )


@dataclass(frozen=True)
class Lookahead:
    """Builds the raw inputs of candidate sequences for one batched simulation."""

    problem: ControlProblem
    start: PointTemplate
    end: PointTemplate

    @classmethod
    def fit(cls, spec: ModelSpec, problem: ControlProblem, training: pd.DataFrame) -> Lookahead:
        prediction = spec.control.prediction
        return cls(
            problem,
            point_template(spec, problem, prediction.start, training),
            point_template(spec, problem, prediction.end, training),
        )

    def inputs(
        self, sequences: IntArray, finished: Mapping[str, float] | None
    ) -> tuple[FloatArray, IntArray]:
        """Raw inputs (N, S, n_inputs) of candidate sequences (N, h) and the scored steps (h,).

        finished: the end inputs of the episode that has just finished (its reward is the
        first decision's), or None at a session's start.
        """
        levels = [self.level(k, sequences, finished) for k in range(sequences.shape[1])]
        scored = np.cumsum([level.shape[1] for level in levels]) - 1
        return np.concatenate(levels, axis=1), scored.astype(np.int64)

    def level(
        self, k: int, sequences: IntArray, finished: Mapping[str, float] | None
    ) -> FloatArray:
        """Raw inputs (N, steps, n_inputs) of decision k of sequences (N, > k), scored at the
        last step: the episode before ends with the decision's reward, the chosen one starts."""
        chosen = sequences[:, k]
        if k > 0:
            return self._following[sequences[:, k - 1], chosen]
        if finished is None:
            return self._start_rows[chosen]
        row = np.array([float(finished.get(i, 0.0)) for i in self.problem.model.inputs.ids])
        block = np.broadcast_to(row, (len(chosen), 1, len(row))).copy()
        return np.concatenate([self._set_reward(block, chosen), self._start_rows[chosen]], axis=1)

    @functools.cached_property
    def _following(self) -> FloatArray:
        """Per pair of candidates (C, C, steps, n_inputs): the end of the episode the first
        began, with the second's reward, and the start of the episode the second begins."""
        count = len(self.problem.candidates)
        before, chosen = np.divmod(np.arange(count * count), count)
        end = self._set_reward(self._end_rows[before], chosen)
        rows = np.concatenate([end, self._start_rows[chosen]], axis=1)
        return rows.reshape(count, count, *rows.shape[1:])

    @functools.cached_property
    def _start_rows(self) -> FloatArray:
        """Per candidate (C, steps, n_inputs): the start of the episode it begins."""
        return self._point(self.start, self.problem.candidates)

    @functools.cached_property
    def _end_rows(self) -> FloatArray:
        """Per candidate (C, steps, n_inputs): the end of the episode it began, no reward."""
        return self._point(self.end, self.problem.candidates)

    def _point(self, template: PointTemplate, chosen: FloatArray) -> FloatArray:
        """A predicted point's inputs (N, steps, n_inputs) in the episode `chosen` begins."""
        problem = self.problem
        regressor = (
            chosen[:, template.regressor] if template.regressor >= 0 else np.zeros(len(chosen))
        )
        rows = template.inputs(regressor)
        others = [k for k in range(len(problem.candidate_ids)) if k != problem.reward]
        rows[:, problem.candidate_columns[others]] = chosen[:, others]
        return np.repeat(rows[:, None, :], template.steps, axis=1)

    def _set_reward(self, block: FloatArray, candidates: IntArray) -> FloatArray:
        """An end block (N, steps, n_inputs) with the reward of each sequence's candidate."""
        problem = self.problem
        if problem.reward >= 0:
            column = problem.candidate_columns[problem.reward]
            block[:, :, column] = problem.candidates[candidates, problem.reward, None]
        return block


def training_rows(frames: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """One table of every training session of a person."""
    if not frames:
        raise DataError("no training data to predict the person's inputs from")
    return pd.concat(frames, ignore_index=True)
