"""What `mmm fit -o DIR` writes: fit.json, model.yaml (the final model) and parameters.yaml.

The report (report.md with its figures) is :mod:`mmm_toolkit.identify.report`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from mmm_toolkit.errors import OutputError
from mmm_toolkit.files import write_yaml
from mmm_toolkit.identify.edits import FITTED_VARIANT, ModelEdit, merged_base, with_variant
from mmm_toolkit.identify.fit import FitOutcome
from mmm_toolkit.identify.fitting import ModelFit
from mmm_toolkit.identify.simplify import DESCRIPTION
from mmm_toolkit.spec.loader import load_model_document

FIT_FILE, MODEL_FILE, PARAMETERS_FILE = "fit.json", "model.yaml", "parameters.yaml"


def per_variable_mse(fit: ModelFit, part: str) -> dict[str, float | None]:
    """Mean squared error of each measured variable over the part's entries."""
    entries = fit.residuals.entries(part)
    residuals = fit.residuals.data(fit.theta()[None, :], part)[0] if len(entries) else np.zeros(0)
    result: dict[str, float | None] = {}
    for slot in fit.model.measured_slots:
        mine = entries.measured_slot == slot
        result[fit.model.slots[int(slot)]] = (
            float(np.mean(residuals[mine] ** 2)) if mine.any() else None
        )
    return result


def final_variants(outcome: FitOutcome) -> list[str]:
    return [FITTED_VARIANT] if outcome.simplified and outcome.simplified.edit.changes else []


def ensemble(outcome: FitOutcome) -> list[dict[str, Any]]:
    """The starts within the agreement tolerance of the best, best first, as input values."""
    final = outcome.final
    results, free = final.results, final.final.free
    tolerance = final.spec.identification.agreement_tolerance
    best = results.cost[results.best()]
    members = []
    thresholds = outcome.final_theta()
    for start in results.order():
        if results.cost[start] > best * (1.0 + tolerance) + 1e-12:
            break
        theta = free.theta(results.z[start])[0]
        decision = final.model.decision.threshold_param
        theta[decision] = thresholds[decision]
        members.append(
            {
                "cost": float(results.cost[start]),
                "parameters_in_input_model": outcome.values_in_input_model(theta),
            }
        )
    return members


def fit_document(outcome: FitOutcome) -> dict[str, Any]:
    """The content of fit.json."""
    final = outcome.final
    theta = outcome.final_theta()
    parameters: dict[str, Any] = final.uncertainty.as_dict()
    ids = final.model.parameter_ids
    for pid, value in outcome.thresholds.items():
        parameters[pid] = {"value": value, "se": None, "identified": None, "algorithm1": None}
    for i, info in enumerate(final.model.parameters):
        if info.estimate and info.id not in parameters:
            parameters[info.id] = {
                "value": float(theta[i]), "se": None, "identified": None, "algorithm1": None,
            }  # fmt: skip
    steps = outcome.simplified.steps if outcome.simplified else []
    return {
        "model": outcome.model_path,
        "variants": list(outcome.variants),
        "final_variants": final_variants(outcome),
        "strategy": outcome.options.strategy,
        "optimizer": outcome.options.optimizer,
        "seed": outcome.seed,
        "starts": int(sum(len(stage.results) for stage in outcome.first.stages)),
        "toolkit_version": outcome.version,
        "wall_s": round(outcome.wall_s, 3),
        "data": outcome.data,
        "participant": final.dataset.participant,
        "normalization": final.dataset.normalization,
        "split": {
            "method": outcome.split.method,
            "train": outcome.split.pairs(final.dataset, "train"),
            "test": outcome.split.pairs(final.dataset, "test"),
        },
        "cost": {
            "train_mse": final.mse("train"),
            "test_mse": final.mse("test"),
            "unsimplified": {
                "train_mse": outcome.first.mse("train"),
                "test_mse": outcome.first.mse("test"),
            },
            "per_variable": _per_variable(final),
            "prior_penalty": final.residuals.cost.prior_penalty,
            "objective_train": final.objective("train"),
        },
        "parameters": parameters,
        "parameters_in_input_model": outcome.values_in_input_model(theta),
        "ensemble": ensemble(outcome),
        "rank": final.uncertainty.rank,
        "stability": outcome.stability,
        "redundancies": outcome.redundancies,
        "simplification": [step.as_dict() for step in steps],
        "parameter_ids": list(ids),
    }


def _per_variable(fit: ModelFit) -> dict[str, dict[str, float | None]]:
    train, test = per_variable_mse(fit, "train"), per_variable_mse(fit, "test")
    return {v: {"train_mse": train[v], "test_mse": test[v]} for v in train}


def _finite(value: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def write_outputs(outcome: FitOutcome, directory: Path) -> list[Path]:
    """fit.json, model.yaml and parameters.yaml in `directory` (created)."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{directory}: cannot create the output folder: {error}") from error
    document = fit_document(outcome)
    fit_path = directory / FIT_FILE
    _write_text(fit_path, json.dumps(_finite(document), indent=2) + "\n")
    model_path = directory / MODEL_FILE
    _write_model(outcome, model_path)
    parameters_path = directory / PARAMETERS_FILE
    final = outcome.final
    theta = outcome.final_theta()
    values = {
        info.id: float(theta[i]) for i, info in enumerate(final.model.parameters) if info.estimate
    }
    write_yaml(
        parameters_path,
        {"parameters": values},
        header=f"# Fitted by mmm fit: {MODEL_FILE} with variants {final_variants(outcome)}\n",
    )
    return [fit_path, model_path, parameters_path]


def _write_model(outcome: FitOutcome, path: Path) -> None:
    base = merged_base(load_model_document(outcome.model_path), outcome.variants)
    edit = outcome.simplified.edit if outcome.simplified else ModelEdit(base.data)
    document = with_variant(base, edit, DESCRIPTION) if edit.changes else base
    given = ", ".join(outcome.variants) or "none"
    header = (
        f"# The model fitted by mmm fit: {outcome.model_path} with variants {given} applied;\n"
        f"# its variant '{FITTED_VARIANT}' is the automatic simplification.\n"
    )
    write_yaml(path, document.data, header=header)


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise OutputError(f"{path}: cannot write: {error}") from error
