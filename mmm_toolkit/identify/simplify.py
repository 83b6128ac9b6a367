"""The automatic simplification loop: simplify until every remaining parameter is identified.

1. Structural redundancies first: the fixes proposed by the identifiability analysis are
   applied together (a reparameterized model that predicts the same trajectories).
2. Then, while a parameter is not identified: the candidate changes, most promising first
   (the parameter with the smallest |estimate| / SE), are a removed linkage for a scalar
   weight, a scalar weight for a piece of a scheduled weight, and for other parameters
   (perception terms, self weights) a fixed value: 0 where the bounds allow, else the
   estimate. A candidate is refitted warm-started on the training-side fit points and kept
   when its error on the training-side validation points rises by at most the declared
   tolerance; the test points are never looked at. The first kept candidate is applied and
   the model refitted on all training points; the loop ends when every parameter is
   identified or no candidate is kept.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mmm_toolkit.compile import compile_model
from mmm_toolkit.errors import SpecError
from mmm_toolkit.identify.edits import FITTED_VARIANT, Change, ModelEdit, with_variant
from mmm_toolkit.identify.fitting import FitContext, ModelFit, carry_over, fit_spec
from mmm_toolkit.spec.loader import Document
from mmm_toolkit.spec.model import ModelSpec
from mmm_toolkit.spec.parameters import Group, ParameterInfo, parameter_table
from mmm_toolkit.validate import validate_document

DESCRIPTION = "Simplified by mmm fit until every remaining parameter is identified."


@dataclass(frozen=True)
class Step:
    """One tried simplification: the change, the validation errors and whether it was kept."""

    number: int
    change: Change
    accepted: bool
    validation_mse_before: float
    validation_mse_after: float
    n_parameters: int

    def as_dict(self) -> dict[str, Any]:
        return {
            "step": self.number,
            **self.change.as_dict(),
            "accepted": self.accepted,
            "validation_mse_before": self.validation_mse_before,
            "validation_mse_after": self.validation_mse_after,
            "n_parameters": self.n_parameters,
        }


@dataclass
class Simplified:
    """Where the loop ended: the edit, the final fit on the training points, every step."""

    edit: ModelEdit
    fit: ModelFit
    steps: list[Step] = field(default_factory=list)


def edited_spec(base: Document, edit: ModelEdit) -> ModelSpec:
    """The spec of `base` with the edit applied as its variant; every problem is an error."""
    report = validate_document(with_variant(base, edit, DESCRIPTION), (FITTED_VARIANT,))
    if report.spec is None:
        raise SpecError(list(report.problems))
    return report.spec


def candidates(fit: ModelFit) -> list[Change]:
    """Changes for the parameters that are not identified, most promising first."""
    u = fit.uncertainty
    info = {p.id: p for p in fit.model.parameters}
    t_value = np.where(np.isfinite(u.se) & (u.se > 0), np.abs(u.value) / u.se, 0.0)
    changes: list[Change] = []
    for i in np.argsort(t_value, kind="stable"):
        if u.identified[i]:
            continue
        pid = u.ids[i]
        reason = (
            f"'{pid}' is not identified (estimate {u.value[i]:.3g}, "
            f"SE {'inf' if not np.isfinite(u.se[i]) else format(u.se[i], '.3g')})"
        )
        change = _change_for(info[pid], float(u.value[i]), reason)
        if all((c.kind, c.target) != (change.kind, change.target) for c in changes):
            changes.append(change)
    return changes


def _change_for(info: ParameterInfo, value: float, reason: str) -> Change:
    if info.group is Group.COGNITION and info.path[:2] == ("cognition", "linkages"):
        key = str(info.path[2])
        if info.id != key:
            return Change("unschedule", key, reason + ": one scalar weight for its pieces")
        return Change("remove", key, reason + ": the linkage is removed")
    fixed = 0.0 if info.lower <= 0.0 <= info.upper else value
    return Change("fix", info.id, reason + f": fixed at {fixed:.4g}", fixed)


def simplify(
    context: FitContext,
    base: Document,
    first: ModelFit,
    structural: Sequence[Change],
    progress: Callable[[str], None] = lambda _: None,
) -> Simplified:
    """Run the loop of the module docstring from `first`, the fit of the unsimplified model."""
    edit = ModelEdit(base.data)
    state = Simplified(edit, first)
    if structural:
        context = replace(context, stage_prefix="structural-")
        for change in structural:
            edit = edit.with_change(change, _table(state.fit))
        spec = edited_spec(base, edit)
        model = compile_model(spec)
        warm = carry_over(first.model, first.theta(), model)
        refit = fit_spec(context, spec, model, warm=warm, random_starts=_starts(context))
        state = Simplified(edit, refit)
        state.steps.extend(
            Step(n + 1, c, True, np.nan, np.nan, len(state.fit.uncertainty.ids))
            for n, c in enumerate(structural)
        )
    tried: set[tuple[str, str]] = set()
    while not state.fit.uncertainty.identified.all():
        before = replace(context, stage_prefix=f"before-step{len(state.steps) + 1}-")
        current = _validation_fit(before, state.fit)
        for change in candidates(state.fit):
            if (change.kind, change.target) in tried:
                continue
            tried.add((change.kind, change.target))
            step, accepted = _try(context, base, state, current, change)
            state.steps.append(step)
            progress(f"step {step.number}: {'kept' if step.accepted else 'rejected'} "
                     f"{change.kind} {change.target}")  # fmt: skip
            if accepted is not None:
                state = Simplified(accepted.edit, accepted.fit, state.steps)
                break
        else:
            break
    return state


def _try(
    context: FitContext, base: Document, state: Simplified, current: ModelFit, change: Change
) -> tuple[Step, Simplified | None]:
    context = replace(context, stage_prefix=f"step{len(state.steps) + 1}-")
    edit = state.edit.with_change(change, _table(state.fit))
    spec = edited_spec(base, edit)
    model = compile_model(spec)
    warm = carry_over(current.model, current.theta(), model)
    candidate = fit_spec(context, spec, model, warm=warm, on=("fit", "validation"))
    before, after = current.mse("test"), candidate.mse("test")
    keep = after <= before * (1.0 + context.settings.simplify_tolerance)
    step = Step(
        len(state.steps) + 1, change, bool(keep), before, after, len(candidate.uncertainty.ids)
    )
    if not keep:
        return step, None
    full_warm = carry_over(state.fit.model, state.fit.theta(), model)
    refit = fit_spec(context, spec, model, warm=full_warm, random_starts=_starts(context))
    return step, Simplified(edit, refit)


def _validation_fit(context: FitContext, fit: ModelFit) -> ModelFit:
    """The current model fitted on the fit points, scored on the validation points."""
    return fit_spec(context, fit.spec, fit.model, warm=fit.theta(), on=("fit", "validation"))


def _table(fit: ModelFit) -> dict[str, ParameterInfo]:
    return {p.id: p for p in parameter_table(fit.spec)}


def _starts(context: FitContext) -> int:
    return context.settings.simplify_starts
