"""Fitting one model (a spec) to one participant's data: the unit the pipeline repeats.

A :class:`FitContext` holds what stays fixed while the model changes during simplification:
the participant's tidy table, the normalization, the point masks of the split (train, test,
and the training-side fit/validation split that simplification uses), the budget and the
stage runner. :func:`fit_spec` compiles a spec, builds its Dataset and residuals, fits the
state parameters (a full strategy, or warm-started from a previous fit) and computes the
verdicts.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mmm_toolkit.compile import CompiledModel, compile_model
from mmm_toolkit.compile.model import BoolArray, FloatArray
from mmm_toolkit.identify.dataset import Dataset, build_dataset
from mmm_toolkit.identify.optimize import StartResults, draw_starts
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals
from mmm_toolkit.identify.strategies import (
    Budget,
    Stage,
    StageRunner,
    Strategy,
    estimated_ids,
    perception_cost,
    run_strategy,
    stage_seed,
)
from mmm_toolkit.identify.uncertainty import Uncertainty, verdicts
from mmm_toolkit.spec.model import Identification, ModelSpec

#: The point masks every model of one fit is scored on.
PARTS = ("train", "test", "fit", "validation")


def cost_spec(settings: Identification) -> CostSpec:
    """The declared cost of a model file's identification section."""
    weights = tuple(settings.horizon_weights) if settings.horizon_weights else None
    return CostSpec(
        horizon=settings.horizon,
        step_weights=weights,
        variable_weights=dict(settings.variable_weights),
        free_run=settings.cost == "free_run",
        prior_penalty=settings.prior_penalty,
    )


@dataclass(frozen=True)
class FitContext:
    """What a fit keeps while the model changes (see the module docstring)."""

    table: pd.DataFrame
    normalization: Mapping[str, float]
    parts: Mapping[str, BoolArray]
    strategy: Strategy
    budget: Budget
    settings: Identification
    seed: int
    runner: StageRunner
    stage_prefix: str = ""  # makes stage names (and their checkpoints) unique per step


@dataclass(frozen=True)
class ModelFit:
    """One model fitted: its data and residuals, every stage's starts, and the verdicts."""

    spec: ModelSpec
    model: CompiledModel
    dataset: Dataset
    residuals: Residuals
    stages: tuple[Stage, ...]
    uncertainty: Uncertainty

    @property
    def final(self) -> Stage:
        return self.stages[-1]

    @property
    def results(self) -> StartResults:
        return self.final.results

    def theta(self) -> FloatArray:
        """Every parameter of the model at the best start (thresholds at their nominal)."""
        theta: FloatArray = self.final.free.theta(self.results.z[self.results.best()])[0]
        return theta

    def objective(self, part: str) -> dict[str, float]:
        """The fitted objective on the part: the weighted SSE, the prior penalty, their sum."""
        theta = self.theta()
        data = float(self.residuals.data_sse(theta, part)[0])
        total = float(self.residuals.sse(theta, part)[0])
        return {"sse": data, "prior_penalty": total - data, "with_penalty": total}

    def mse(self, part: str) -> float:
        size = self.residuals.size(part)
        sse = float(self.residuals.data_sse(self.theta(), part)[0])
        return sse / size if size else float("nan")


def fit_spec(
    context: FitContext,
    spec: ModelSpec,
    model: CompiledModel | None = None,
    *,
    warm: FloatArray | None = None,
    random_starts: int = 0,
    on: tuple[str, str] = ("train", "test"),
    structurally_free: Collection[str] = (),
) -> ModelFit:
    """Fit `spec` by the strategy, or from `warm` plus `random_starts` random starts.

    on: the parts fitted and scored, named "train" and "test" in the returned residuals;
    simplification fits on ("fit", "validation"), both inside the training points.
    """
    model = model if model is not None else compile_model(spec)
    dataset = build_dataset(model, spec, context.table, context.normalization)
    cost = cost_spec(context.settings)
    parts = {"train": context.parts[on[0]], "test": context.parts[on[1]]}
    residuals = Residuals(dataset, cost, parts)
    if warm is None:
        result = run_strategy(
            context.strategy,
            dataset,
            residuals,
            lambda: Residuals(dataset, perception_cost(model, cost), parts),
            context.budget,
            context.seed,
            context.runner,
        )
        stages = result.stages
    else:
        stages = (_warm_stage(context, model, residuals, warm, random_starts, on[0]),)
    uncertainty = verdicts(
        residuals,
        stages[-1].free,
        stages[-1].results,
        structurally_free,
        context.settings.agreement_tolerance,
    )
    return ModelFit(spec, model, dataset, residuals, stages, uncertainty)


def _warm_stage(
    context: FitContext,
    model: CompiledModel,
    residuals: Residuals,
    warm: FloatArray,
    n_random: int,
    name: str,
) -> Stage:
    free = FreeParameters.of(model, estimated_ids(model), base=warm)
    inside = np.clip(warm[free.index], free.natural(free.lower), free.natural(free.upper))
    starts = free.search(inside)[None, :]
    if n_random:
        random = draw_starts(free, n_random, stage_seed(context.seed, 100), context.budget.design)
        starts = np.vstack([starts, random])
    stage = f"{context.stage_prefix}refit-{name}"
    return Stage(stage, free, context.runner(stage, residuals, free, starts))


def carry_over(old: CompiledModel, theta: FloatArray, new: CompiledModel) -> FloatArray:
    """Start values for `new` from a fit of `old`: same ids, pieces merged to their mean."""
    values = dict(zip(old.parameter_ids, theta.tolist(), strict=True))
    result = new.nominal.copy()
    for i, pid in enumerate(new.parameter_ids):
        if not new.parameters[i].estimate:
            continue
        if pid in values:
            result[i] = values[pid]
            continue
        pieces = [v for key, v in values.items() if key.startswith(f"{pid} [")]
        if pieces:
            result[i] = float(np.mean(pieces))
    return result
