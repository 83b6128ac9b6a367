"""The human-readable report of `mmm fit`: DIR/report.md and its PNG figures.

Everything comes from a :class:`~mmm_toolkit.identify.fit.FitOutcome`; the figures are
drawn by :mod:`mmm_toolkit.identify.figures`. The one-step predictions plotted against the
answers are those of the final model, whatever cost was declared for fitting.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mmm_toolkit.compile.model import FloatArray
from mmm_toolkit.errors import OutputError
from mmm_toolkit.identify import figures
from mmm_toolkit.identify.fit import FitOutcome
from mmm_toolkit.identify.fitting import ModelFit
from mmm_toolkit.identify.residuals import CostSpec, Residuals
from mmm_toolkit.identify.simplify import Step
from mmm_toolkit.markdown import number as _number
from mmm_toolkit.markdown import table as _table

#: Starts whose final cost is within this share of the stage's best count as reaching it.
SAME_COST = 0.01

FIGURES = {
    "waterfall": "waterfall.png",
    "estimates": "estimates.png",
    "scatter": "measured_vs_predicted.png",
    "time_series": "time_series.png",
    "simplification": "simplification.png",
}


def write_report(outcome: FitOutcome, directory: Path) -> Path:
    """Write directory/report.md and the PNGs it links to; the path of report.md."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{directory}: cannot create the report folder ({error})") from None
    one_step = one_step_predictions(outcome)
    stages = stage_costs(outcome)
    figures.waterfall(stages, directory / FIGURES["waterfall"])
    figures.estimates(estimates(outcome.final), directory / FIGURES["estimates"])
    figures.scatter(one_step, directory / FIGURES["scatter"])
    figures.time_series(one_step, directory / FIGURES["time_series"])
    figures.simplification(
        [_step_point(s) for s in _steps(outcome)], directory / FIGURES["simplification"]
    )
    path = directory / "report.md"
    path.write_text(markdown(outcome, stages), encoding="utf-8")
    return path


# --- what the figures show ---------------------------------------------------------------------


def stage_costs(outcome: FitOutcome) -> list[tuple[str, FloatArray]]:
    """Every stage's final start costs: the first fit's stages, then the final refit."""
    stages = list(outcome.first.stages)
    if outcome.final is not outcome.first:
        stages += list(outcome.final.stages)
    named = [(stage.name, stage.results.cost) for stage in stages]
    if len(named) > 1:
        named[-1] = (f"{named[-1][0]} (final model)", named[-1][1])
    return named


def reached_best(cost: FloatArray) -> int:
    """How many starts ended within SAME_COST of the best."""
    best = float(np.min(cost))
    return int(np.sum(cost <= best + SAME_COST * abs(best)))


def estimates(fit: ModelFit) -> figures.Estimates:
    """The free parameters placed within their bounds, intervals of +- 2 SE."""
    u = fit.uncertainty
    info = {p.id: p for p in fit.model.parameters}
    position, low, high, bounds = [], [], [], []
    for pid, value, se in zip(u.ids, u.value, u.se, strict=True):
        p = info[pid]
        bounds.append((p.lower, p.upper))
        log = p.scale.value == "log10" and value > 0
        lower, upper = (np.log10(p.lower), np.log10(p.upper)) if log else (p.lower, p.upper)
        centre = np.log10(value) if log else value
        spread = 2.0 * se / (value * np.log(10.0)) if log else 2.0 * se
        width = (upper - lower) or 1.0
        position.append((centre - lower) / width)
        finite = np.isfinite(spread)
        low.append((centre - spread - lower) / width if finite else np.nan)
        high.append((centre + spread - lower) / width if finite else np.nan)
    return figures.Estimates(
        u.ids, u.value, bounds, np.array(position), np.array(low), np.array(high), u.identified,
        u.algorithm1,
    )  # fmt: skip


def one_step_predictions(outcome: FitOutcome) -> list[figures.OneStep]:
    """The final model's one-step predictions at every answer, per measured variable."""
    fit = outcome.final
    dataset = fit.dataset
    residuals = Residuals(dataset, CostSpec())
    entries = residuals.entries()
    values = residuals.predictions(outcome.final_theta())[0]
    predicted = values[entries.window, entries.step, entries.slot]
    result = []
    for slot in dataset.model.measured_slots:
        pick = entries.measured_slot == slot
        point = entries.point[pick]
        order = np.argsort(point, kind="stable")
        point = point[order]
        result.append(
            figures.OneStep(
                variable=dataset.model.slots[int(slot)],
                point=point,
                session=dataset.origin.session[point],
                measured=entries.target[pick][order],
                predicted=predicted[pick][order],
                train=outcome.split.train[point],
                test=outcome.split.test[point],
            )
        )
    return result


def _steps(outcome: FitOutcome) -> list[Step]:
    return list(outcome.simplified.steps) if outcome.simplified else []


def _step_label(step: Step) -> str:
    return f"{step.change.kind} {step.change.target}"


def _step_point(step: Step) -> figures.StepPoint:
    return figures.StepPoint(
        _step_label(step), step.accepted, step.validation_mse_before, step.validation_mse_after
    )


# --- markdown ----------------------------------------------------------------------------------


def _yes(flag: object) -> str:
    return "yes" if flag else "no"


def _header(outcome: FitOutcome) -> list[str]:
    settings = outcome.first.spec.identification
    options = outcome.options
    starts = options.starts or settings.restarts
    perception = options.perception_starts or settings.perception_restarts
    lines = [
        f"# Fit report: {outcome.first.spec.model.name}",
        "",
        f"- Model file: `{outcome.model_path}`",
        f"- Variants: {', '.join(f'`{v}`' for v in outcome.variants) or 'none'}",
        f"- Participant: `{outcome.final.dataset.participant}`",
        f"- Strategy: {options.strategy}; optimizer: {options.optimizer}",
        f"- Starts: {starts} (perception stage: {perception}); seed: {outcome.seed}",
        f"- Split: {outcome.split.method} (seed {outcome.split.seed}): "
        f"{int(outcome.split.train.sum())} training and {int(outcome.split.test.sum())} "
        "test points",
        f"- Simplification: {'on' if options.simplify else 'off'}",
        f"- Wall time: {outcome.wall_s:.1f} s",
        f"- mmm-toolkit version: {outcome.version}",
        "",
        "Data files:",
        "",
    ]
    lines += _table(
        ["file", "sha256"], [(f"`{d['path']}`", f"`{d['sha256']}`") for d in outcome.data]
    )
    lines += [""] + [f"> {note}" for note in outcome.notes]
    return lines


def _costs(outcome: FitOutcome) -> list[str]:
    rows = []
    for label, fit in (("input model", outcome.first), ("final model", outcome.final)):
        if label == "input model" and fit is outcome.final:
            continue
        rows.append((label, len(fit.uncertainty.ids), _number(fit.mse("train")),
                     _number(fit.mse("test"))))  # fmt: skip
    lines = ["## Costs", "", "Mean squared error of the declared cost (the test points "
             "never chose a parameter, a start or a simplification step).", ""]  # fmt: skip
    lines += _table(["model", "free parameters", "train MSE", "test MSE"], rows)
    lines += ["", "Per measured variable, final model:", ""]
    lines += _table(["variable", "train MSE", "test MSE"], _per_variable(outcome.final))
    return lines


def _per_variable(fit: ModelFit) -> list[tuple[str, str, str]]:
    theta = fit.theta()
    columns = {}
    for part in ("train", "test"):
        sse = fit.residuals.per_variable_sse(theta, part)
        entries = fit.residuals.entries(part)
        counts = {
            fit.model.slots[int(s)]: int(np.sum(entries.measured_slot == s))
            for s in fit.model.measured_slots
        }
        columns[part] = {v: sse[v] / counts[v] if counts[v] else np.nan for v in sse}
    return [
        (f"`{v}`", _number(columns["train"][v]), _number(columns["test"][v]))
        for v in columns["train"]
    ]


def _waterfall(stages: Sequence[tuple[str, FloatArray]]) -> list[str]:
    lines = ["## Start costs", "", f"![Waterfall of start costs]({FIGURES['waterfall']})", ""]
    for name, cost in stages:
        lines.append(
            f"- {name}: {reached_best(cost)} of {len(cost)} starts reached the best cost "
            f"({_number(float(np.min(cost)))}) within {SAME_COST:.0%}"
        )
    return lines


def _parameters(outcome: FitOutcome) -> list[str]:
    u = outcome.final.uncertainty
    lines = [
        "## Parameters of the final model",
        "",
        f"Gauss-Newton rank {u.rank} of {len(u.ids)} free parameters, {u.n_residuals} "
        f"residuals, sigma^2 = {_number(u.sigma2)}. *Identified*: structurally identifiable, "
        "|estimate| > 2 SE and the starts within the cost tolerance agree. *Algorithm 1*: "
        "the authors' verdict (5 best starts within 10% of the minimum, std < 0.15), for "
        "comparison.",
        "",
        f"![Parameter estimates]({FIGURES['estimates']})",
        "",
    ]
    rows = [
        (f"`{pid}`", _number(v), _number(s), _yes(ok), _yes(a1))
        for pid, v, s, ok, a1 in zip(u.ids, u.value, u.se, u.identified, u.algorithm1, strict=True)
    ]
    lines += _table(["id", "value", "SE", "identified", "Algorithm 1"], rows)
    fixed = [
        (f"`{p.id}`", _number(outcome.final.model.nominal[i]))
        for i, p in enumerate(outcome.final.model.parameters)
        if p.id not in u.ids and p.id not in outcome.thresholds
    ]
    if fixed:
        lines += ["", "Not estimated (fixed in the final model):", ""]
        lines += _table(["id", "value"], fixed)
    return lines


def _thresholds(outcome: FitOutcome) -> list[str]:
    lines = ["## Decision thresholds", ""]
    if not outcome.thresholds:
        return [*lines, "No decision threshold was fitted."]
    return lines + _table(
        ["id", "value"], [(f"`{k}`", _number(v)) for k, v in outcome.thresholds.items()]
    )


def _stability(outcome: FitOutcome) -> list[str]:
    """The verdict of `mmm check` on the final model with the fitted parameters."""
    report = outcome.stability
    modes = [
        (str(m["mode"]), _number(m["spectral_radius"]), "yes" if m["reachable"] else "no")
        for m in report["modes"]
    ]
    lines = [
        "## Stability",
        "",
        f"Verdict: **{report['verdict']}** ({report['explanation']}); common quadratic "
        f"Lyapunov function: {report['common_lyapunov']}; the paper's W has spectral radius "
        f"{_number(report['paper_w_spectral_radius'])}.",
        "",
    ]
    return lines + _table(["mode", "spectral radius", "reachable"], modes)


def _redundancies(outcome: FitOutcome) -> list[str]:
    lines = ["## Structural redundancies", ""]
    if not outcome.redundancies:
        return [*lines, "None found: the declared cost determines every parameter locally."]
    lines += [
        "Groups of parameters the data cannot tell apart before any data is seen, and the "
        "combinations of them that the data do determine:",
        "",
    ]
    rows = []
    for group in outcome.redundancies:
        parameters = group.get("parameters", [])
        combinations = group.get("combinations", [])
        rows.append((
            ", ".join(f"`{p}`" for p in parameters) if isinstance(parameters, list) else "",
            "; ".join(f"`{c}`" for c in combinations) if isinstance(combinations, list) else "",
        ))  # fmt: skip
    return lines + _table(["parameters", "determined combinations"], rows)


def _simplification(outcome: FitOutcome) -> list[str]:
    lines = ["## Simplification", ""]
    steps = _steps(outcome)
    if outcome.simplified is None:
        return [*lines, "Not run (`--no-simplify`)."]
    if not steps:
        return [*lines, "No step was needed: every parameter of the input model is identified."]
    kept = sum(s.accepted for s in steps)
    tried = f"{len(steps)} step{'s' if len(steps) != 1 else ''} tried"
    lines += [
        f"{tried}, {kept} kept. {_remaining(outcome.final)} A step is kept "
        "when the validation MSE (training-side points held out of the refit) does not rise "
        "beyond the declared tolerance "
        f"({outcome.first.spec.identification.simplify_tolerance:.0%}); "
        "structural fixes change no prediction and are always kept.",
        "",
        f"![Simplification steps]({FIGURES['simplification']})",
        "",
    ]
    rows = [
        (s.number, s.change.kind, f"`{s.change.target}`", "kept" if s.accepted else "rejected",
         _number(s.validation_mse_before), _number(s.validation_mse_after), s.n_parameters,
         s.change.reason)
        for s in steps
    ]  # fmt: skip
    return lines + _table(
        ["step", "change", "target", "verdict", "validation MSE before", "after",
         "parameters", "reason"], rows,
    )  # fmt: skip


def _remaining(fit: ModelFit) -> str:
    u = fit.uncertainty
    remaining = [f"`{pid}`" for pid, ok in zip(u.ids, u.identified, strict=True) if not ok]
    if not remaining:
        return "Every remaining parameter is identified."
    return (
        f"{len(remaining)} parameters remain not identified (no further step was kept): "
        f"{', '.join(remaining)}."
    )


def _predictions() -> list[str]:
    return [
        "## Measured vs predicted",
        "",
        "One-step predictions of the final model (each from the previous answer) against "
        "the answers; circles are training points, triangles test points.",
        "",
        f"![Measured vs predicted]({FIGURES['scatter']})",
        "",
        f"![Measured and predicted over time]({FIGURES['time_series']})",
    ]


def markdown(outcome: FitOutcome, stages: Sequence[tuple[str, FloatArray]]) -> str:
    sections = [
        _header(outcome),
        _costs(outcome),
        _waterfall(stages),
        _parameters(outcome),
        _thresholds(outcome),
        _stability(outcome),
        _redundancies(outcome),
        _simplification(outcome),
        _predictions(),
    ]
    return "\n\n".join("\n".join(section).strip() for section in sections) + "\n"
