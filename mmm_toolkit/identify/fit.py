"""`mmm fit` as a library call: one participant's data, one model file, the whole pipeline.

load and validate -> read the tidy files -> Dataset (normalization fixed once) -> split ->
structural identifiability -> fit by the strategy -> automatic simplification -> decision
thresholds -> the final model with its parameters, and the input model's equivalent values.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mmm_toolkit import __version__
from mmm_toolkit.api import LoadedModel
from mmm_toolkit.compile import CompiledModel, compile_model
from mmm_toolkit.compile.model import FloatArray
from mmm_toolkit.control.stability import analyse as analyse_stability
from mmm_toolkit.errors import SpecError
from mmm_toolkit.identify.dataset import build_dataset, read_tidy
from mmm_toolkit.identify.edits import Change, merged_base
from mmm_toolkit.identify.fitting import FitContext, ModelFit, fit_spec
from mmm_toolkit.identify.identifiability import check_identifiability
from mmm_toolkit.identify.optimize import Optimizer, Settings
from mmm_toolkit.identify.simplify import Simplified, simplify
from mmm_toolkit.identify.split import Split, SplitMethod, blocked_train_mask, split_dataset
from mmm_toolkit.identify.strategies import Budget, StageRunner, Strategy, in_process, stage_seed
from mmm_toolkit.identify.thresholds import fit_decision_thresholds
from mmm_toolkit.spec.loader import load_model_document
from mmm_toolkit.spec.model import Identification
from mmm_toolkit.validate import validate_document


@dataclass(frozen=True)
class FitOptions:
    """Choices of `mmm fit`; None takes the model file's identification section."""

    strategy: Strategy = "B"
    simplify: bool = True
    starts: int | None = None
    perception_starts: int | None = None
    seed: int | None = None
    optimizer: Optimizer = "lm"
    split: SplitMethod = "authors"
    normalization: Mapping[str, float] | None = None
    prior_penalty: bool | None = None  # the priors as a MAP penalty; None: the model file's


@dataclass
class FitOutcome:
    """Everything `mmm fit` reports (see :mod:`mmm_toolkit.identify.outputs`)."""

    model_path: str
    variants: tuple[str, ...]
    options: FitOptions
    seed: int
    data: list[dict[str, str]]
    split: Split
    context: FitContext
    first: ModelFit
    final: ModelFit
    input_model: CompiledModel
    thresholds: dict[str, float]
    redundancies: list[dict[str, object]]
    simplified: Simplified | None
    wall_s: float
    stability: dict[str, Any] = field(default_factory=dict)
    version: str = __version__
    notes: list[str] = field(default_factory=list)

    def final_theta(self) -> FloatArray:
        theta = self.final.theta()
        ids = self.final.model.parameter_ids
        for pid, value in self.thresholds.items():
            theta[ids.index(pid)] = value
        return theta

    def values_in_input_model(self, theta: FloatArray) -> dict[str, float]:
        """Every parameter of the input model such that it predicts what the final one does."""
        return equivalent_values(self.final.model, theta, self.input_model)


def equivalent_values(
    final: CompiledModel, theta: FloatArray, original: CompiledModel
) -> dict[str, float]:
    """Values of `original`'s parameters that reproduce `final` with `theta`.

    A parameter of both takes its value; a piece of a weight made scalar takes the scalar;
    a parameter of a removed linkage is 0.
    """
    values = dict(zip(final.parameter_ids, theta.tolist(), strict=True))
    result = {}
    for pid in original.parameter_ids:
        key = pid.partition(" [")[0]
        result[pid] = values.get(pid, values.get(key, 0.0))
    return result


def budget_of(options: FitOptions, settings: Identification) -> Budget:
    """The starts and optimizer settings of a fit: the options, else the model file's."""
    return Budget(
        starts=options.starts or settings.restarts,
        perception_starts=options.perception_starts or settings.perception_restarts,
        optimizer=options.optimizer,
        settings=Settings(max_iterations=settings.iterations),
    )


def file_digest(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def fit_participant(
    model_path: str | Path,
    data_paths: Sequence[str | Path],
    variants: Sequence[str] = (),
    options: FitOptions | None = None,
    *,
    runner: Callable[[Budget], StageRunner] | None = None,
    progress: Callable[[str], None] = lambda _: None,
) -> FitOutcome:
    """Fit one participant (see the module docstring).

    runner: makes the stage runner from the budget (default: every start in this process).
    """
    started = time.perf_counter()
    options = options or FitOptions()
    document = load_model_document(model_path)
    report = validate_document(document, variants)
    if report.spec is None:
        raise SpecError(list(report.problems))
    spec = report.spec
    settings = spec.identification
    if options.prior_penalty is not None:
        settings = settings.model_copy(update={"prior_penalty": options.prior_penalty})
    seed = settings.seed if options.seed is None else options.seed
    table = read_tidy(data_paths)
    model = compile_model(spec, None, tuple(variants))
    dataset = build_dataset(model, spec, table, options.normalization)
    split = split_dataset(
        dataset,
        options.split,
        seed=seed,
        block=settings.split_block,
        train_per_block=settings.split_train_per_block,
    )
    budget = budget_of(options, settings)
    context = FitContext(
        table,
        dataset.normalization,
        _parts(split, settings.split_block, settings.split_train_per_block, seed),
        options.strategy,
        budget,
        settings,
        seed,
        (runner or in_process)(budget),
    )
    progress(f"{dataset.n_points} data points, {int(split.train.sum())} for training")
    # Thresholds read measured states and observed actions only, never the test points:
    # fitted first, so that data lacking the actions fail before the long fit.
    not_test = ~split.test
    decision = fit_decision_thresholds(model, dataset.measured[not_test], dataset.actions[not_test])
    structure, fixes = check_identifiability(
        LoadedModel(spec, str(model_path), tuple(variants), report), seed
    )
    free_ids = {pid for group in structure.redundancies for pid in group.parameters}
    progress(f"structural rank {structure.rank} of {structure.n_parameters}")
    first = fit_spec(context, spec, model, structurally_free=free_ids)
    progress(f"fitted: train MSE {first.mse('train'):.4g}")
    simplified = None
    final = first
    if options.simplify:
        base = merged_base(document, tuple(variants))
        structural = [Change("fix", f.parameter, f.reason, f.value) for f in fixes]
        simplified = simplify(context, base, first, structural, progress)
        final = simplified.fit
    outcome = FitOutcome(
        model_path=str(model_path),
        variants=tuple(variants),
        options=options,
        seed=seed,
        data=[{"path": str(p), "sha256": file_digest(p)} for p in data_paths],
        split=split,
        context=context,
        first=first,
        final=final,
        input_model=model,
        thresholds=decision.thresholds(),
        redundancies=[group.as_dict() for group in structure.redundancies],
        simplified=simplified,
        wall_s=0.0,
    )
    # The verdict of `mmm check` on the final model with the fitted values.
    outcome.stability = analyse_stability(
        final.spec, final.model, outcome.final_theta(), normalization=dataset.normalization
    ).as_dict()
    outcome.wall_s = time.perf_counter() - started
    return outcome


def _parts(split: Split, block: int, train_per_block: int, seed: int) -> dict[str, np.ndarray]:
    """train/test, and inside train the fit/validation points that simplification uses."""
    train_points = np.flatnonzero(split.train)
    rng = np.random.default_rng(stage_seed(seed, 50))
    inner = blocked_train_mask(len(train_points), block, train_per_block, rng)
    fit, validation = np.zeros_like(split.train), np.zeros_like(split.train)
    fit[train_points[inner]] = True
    validation[train_points[~inner]] = True
    return {"train": split.train, "test": split.test, "fit": fit, "validation": validation}
