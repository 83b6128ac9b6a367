"""The paper's identification strategies (Algorithms 2-4) over the multi-start optimizers.

- conventional: every parameter of perception and cognition at once, from random starts;
- A: perception alone first (rationally perceived knowledge fitted to the measured belief it
  feeds), then everything, perception warm-started and cognition random;
- B: perception alone, then cognition alone with perception fixed, then one joint run from
  each of the best (at most 5) cognition sets.

Decision-making thresholds are fitted separately (:mod:`mmm_toolkit.identify.thresholds`).
Every stage draws its starts from a seed derived from the fit's seed and the stage's number.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from mmm_toolkit.compile.model import CompiledModel, FloatArray
from mmm_toolkit.errors import ParameterError
from mmm_toolkit.identify.dataset import Dataset
from mmm_toolkit.identify.optimize import (
    Optimizer,
    Settings,
    StartDesign,
    StartResults,
    draw_starts,
    minimize,
)
from mmm_toolkit.identify.residuals import CostSpec, FreeParameters, Residuals
from mmm_toolkit.spec.model import Kind
from mmm_toolkit.spec.parameters import Group, kind_of

Strategy = Literal["conventional", "A", "B"]
STRATEGIES: tuple[Strategy, ...] = ("conventional", "A", "B")

#: Runs the starts of one stage: (stage name, residuals, free parameters, starts) -> results.
StageRunner = Callable[[str, Residuals, FreeParameters, FloatArray], StartResults]


@dataclass(frozen=True)
class Budget:
    """Starts per stage and the optimizer's settings."""

    starts: int = 250
    perception_starts: int = 100
    joint_from_best: int = 5
    optimizer: Optimizer = "lm"
    design: StartDesign = "lhs"
    settings: Settings = field(default_factory=Settings)


@dataclass(frozen=True)
class Stage:
    name: str
    free: FreeParameters
    results: StartResults


@dataclass(frozen=True)
class StrategyResult:
    """Every stage run; the last is the joint fit whose best start is the estimate."""

    strategy: Strategy
    stages: tuple[Stage, ...]

    @property
    def final(self) -> Stage:
        return self.stages[-1]

    def best_theta(self) -> FloatArray:
        final = self.final
        theta: FloatArray = final.free.theta(final.results.z[final.results.best()])[0]
        return theta


def stage_seed(seed: int, stage: int) -> int:
    """A seed per stage, derived from the fit's seed alone."""
    return int(np.random.SeedSequence([seed, stage]).generate_state(1)[0])


def estimated_ids(model: CompiledModel, group: Group | None = None) -> list[str]:
    """Estimated parameters that the state residuals depend on (not decision making)."""
    return [
        p.id
        for p in model.parameters
        if p.estimate and p.group is not Group.DECISION and (group is None or p.group is group)
    ]


def perception_targets(model: CompiledModel) -> dict[int, int]:
    """Measured belief slot -> the rpk slot that feeds it through perceived knowledge."""
    links = model.linkages
    kinds = [kind_of(v) for v in model.slots]

    def sources(target: int, kind: Kind) -> list[int]:
        return [
            int(s)
            for s, t in zip(links.source, links.target, strict=True)
            if t == target and kinds[s] is kind
        ]

    targets = {}
    for belief in model.measured_slots:
        if kinds[belief] is not Kind.BELIEF:
            continue
        rpk = [r for pk in sources(int(belief), Kind.PK) for r in sources(pk, Kind.RPK)]
        if len(rpk) == 1:
            targets[int(belief)] = rpk[0]
    return targets


def perception_cost(model: CompiledModel, cost: CostSpec) -> CostSpec:
    """One-step comparison of each rpk with the measured belief it feeds; others weigh 0."""
    targets = perception_targets(model)
    if not targets:
        raise ParameterError(
            f"model '{model.name}' has no measured belief fed by rational reasoning through "
            "perceived knowledge, so perception cannot be fitted alone; use --strategy "
            "conventional"
        )
    weights = {model.slots[s]: (1.0 if s in targets else 0.0) for s in model.measured_slots}
    return CostSpec(
        horizon=1, variable_weights=weights, predicted=targets, prior_penalty=cost.prior_penalty
    )


def run_strategy(
    strategy: Strategy,
    dataset: Dataset,
    residuals: Residuals,
    perception_residuals: Callable[[], Residuals],
    budget: Budget,
    seed: int,
    run_stage: StageRunner,
) -> StrategyResult:
    """Fit the state parameters by `strategy`; `run_stage` runs each stage's starts."""
    model = dataset.model
    everything = FreeParameters.of(model, estimated_ids(model))
    if strategy == "conventional":
        starts = draw_starts(everything, budget.starts, stage_seed(seed, 0), budget.design)
        return StrategyResult(
            strategy, (_stage("joint", everything, starts, residuals, run_stage),)
        )
    if strategy not in STRATEGIES:
        raise ParameterError(f"unknown strategy '{strategy}' (use {', '.join(STRATEGIES)})")
    perception = FreeParameters.of(model, estimated_ids(model, Group.PERCEPTION))
    cognition_ids = estimated_ids(model, Group.COGNITION)
    starts = draw_starts(perception, budget.perception_starts, stage_seed(seed, 1), budget.design)
    first = _stage("perception", perception, starts, perception_residuals(), run_stage)
    fitted = first.free.theta(first.results.z[first.results.best()])[0]
    position = {pid: i for i, pid in enumerate(everything.ids)}
    joint = everything.with_base(fitted)
    perception_columns = [position[pid] for pid in perception.ids]
    cognition_columns = [position[pid] for pid in cognition_ids]
    if strategy == "A":
        starts = draw_starts(joint, budget.starts, stage_seed(seed, 2), budget.design)
        starts[:, perception_columns] = perception.search(fitted[perception.index])
        return StrategyResult(
            strategy, (first, _stage("joint", joint, starts, residuals, run_stage))
        )
    cognition = FreeParameters.of(model, cognition_ids, base=fitted)
    starts = draw_starts(cognition, budget.starts, stage_seed(seed, 2), budget.design)
    second = _stage("cognition", cognition, starts, residuals, run_stage)
    best = second.results.order()[: budget.joint_from_best]
    starts = np.repeat(joint.search(fitted[joint.index])[None, :], len(best), axis=0)
    starts[:, cognition_columns] = second.results.z[best]
    return StrategyResult(
        strategy, (first, second, _stage("joint", joint, starts, residuals, run_stage))
    )


def _stage(
    name: str,
    free: FreeParameters,
    starts: FloatArray,
    residuals: Residuals,
    run_stage: StageRunner,
) -> Stage:
    return Stage(name, free, run_stage(name, residuals, free, starts))


def in_process(budget: Budget) -> StageRunner:
    """The simplest stage runner: every start in this process, in one lockstep batch."""

    def run(
        name: str, residuals: Residuals, free: FreeParameters, starts: FloatArray
    ) -> StartResults:
        return minimize(residuals, free, starts, budget.optimizer, budget.settings)

    return run
