"""A fit of a simulated participant against its known ground truth.

The test MSE against the true parameters' test MSE on the same points, the share of the input
model's parameters reported identified (honest verdict and the authors' Algorithm 1), and for
the parameters reported identified their sign and absolute error against the pseudo-truth: the
final model fitted to the noise-free true states (for a reparameterized or simplified model the
truth's own values are not comparable; the pseudo-truth is the final model closest to the truth
on the same inputs).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd

from mmm_toolkit.compile.model import FloatArray
from mmm_toolkit.identify.fit import FitOutcome
from mmm_toolkit.identify.fitting import fit_spec


def _truth_theta(outcome: FitOutcome, truth: Mapping[str, Any]) -> FloatArray:
    values = {**truth["parameters"], **truth.get("thresholds", {})}
    return outcome.input_model.parameter_vector(values)


def _pseudo_truth(outcome: FitOutcome, true_states: pd.DataFrame) -> dict[str, float]:
    """The final model fitted to the true states at every target point."""
    context = outcome.context
    table = context.table.copy()
    key = ["session", "index"]
    merged = table[key].merge(true_states, on=key, how="left")
    for variable_id in outcome.final.model.measured_ids:
        known = merged[variable_id].notna().to_numpy()
        table.loc[known, variable_id] = merged.loc[known, variable_id].to_numpy()
    targets = outcome.split.train | outcome.split.test
    parts = {**context.parts, "train": targets, "test": targets}
    pseudo_context = replace(context, table=table, parts=parts)
    final = outcome.final
    fit = fit_spec(pseudo_context, final.spec, final.model, warm=final.theta(), random_starts=4)
    return dict(zip(fit.uncertainty.ids, fit.uncertainty.value.tolist(), strict=True))


def _unclipped_ratio(
    outcome: FitOutcome, truth_theta: FloatArray, true_states: pd.DataFrame
) -> float:
    """Test MSE ratio over the answers whose true value lies inside the answer scale.

    Answers are clipped to their scale while true states are not, so the truth's own error
    includes the clipping; on these entries it does not.
    """
    first, final = outcome.first, outcome.final
    entries = first.residuals.entries("test")
    origin = first.dataset.origin
    keys = pd.DataFrame({"session": origin.session[entries.point],
                         "index": origin.index[entries.point]})  # fmt: skip
    merged = keys.merge(true_states, on=["session", "index"], how="left")
    names = [first.model.slots[int(s)] for s in entries.measured_slot]
    true = np.array([merged.at[i, name] for i, name in enumerate(names)], dtype=float)
    inside = np.abs(true) <= 1.0
    truth = first.residuals(truth_theta[None, :], "test")[0]
    fitted_entries = final.residuals.entries("test")
    assert len(fitted_entries) == len(entries)
    fitted = final.residuals(final.theta()[None, :], "test")[0]
    return float(np.mean(fitted[inside] ** 2) / np.mean(truth[inside] ** 2))


def compare_with_truth(
    outcome: FitOutcome, truth: Mapping[str, Any], true_states: pd.DataFrame
) -> dict[str, Any]:
    """The fit of a simulated participant against its ground truth (see the module docstring).

    truth: the ground truth's `parameters` and `thresholds` (truth.yaml); true_states: the
    true state at every data point (true_states.csv).
    """
    first, final = outcome.first, outcome.final
    truth_theta = _truth_theta(outcome, truth)
    truth_test = float(first.residuals.sse(truth_theta, "test")[0])
    truth_test_mse = truth_test / first.residuals.size("test")
    pseudo = _pseudo_truth(outcome, true_states)
    u = final.uncertainty
    identified = [pid for pid, ok in zip(u.ids, u.identified, strict=True) if ok]
    values = dict(zip(u.ids, u.value.tolist(), strict=True))
    signs = [np.sign(values[p]) == np.sign(pseudo[p]) for p in identified]
    # Errors on each parameter's search scale (log10 for the decays), weights apart.
    free = final.final.free
    search = dict(
        zip(free.ids, free.search(np.array([values[p] for p in free.ids])).tolist(), strict=True)
    )
    pseudo_search = dict(
        zip(free.ids, free.search(np.array([pseudo[p] for p in free.ids])).tolist(), strict=True)
    )
    groups = {p.id: p.group.value for p in final.model.parameters}
    errors = [abs(search[p] - pseudo_search[p]) for p in identified]
    weight_errors = [abs(search[p] - pseudo_search[p]) for p in identified
                     if groups[p] == "cognition"]  # fmt: skip
    n_input = len([p for p in first.uncertainty.ids])
    return {
        "participant": final.dataset.participant,
        "points": final.dataset.n_points,
        "train_mse": final.mse("train"),
        "test_mse": final.mse("test"),
        "truth_test_mse": truth_test_mse,
        "test_ratio": final.mse("test") / truth_test_mse,
        "test_ratio_unclipped": _unclipped_ratio(outcome, truth_theta, true_states),
        "n_input_parameters": n_input,
        "n_final_parameters": len(u.ids),
        "n_identified": len(identified),
        "share_identified": len(identified) / n_input,
        "share_algorithm1_unsimplified": float(first.uncertainty.algorithm1.mean()),
        "sign_right": int(sum(signs)),
        "abs_errors": errors,
        "weight_abs_errors": weight_errors,
        "wall_s": outcome.wall_s,
    }


def summarize_comparisons(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The comparisons of a cohort: medians, maxima, shares and means."""
    ratios = np.array([r["test_ratio"] for r in rows])
    identified = sum(r["n_identified"] for r in rows)
    errors = [e for r in rows for e in r["abs_errors"]]
    weights = [e for r in rows for e in r["weight_abs_errors"]]
    return {
        "participants": len(rows),
        "test_ratio_median": float(np.median(ratios)),
        "test_ratio_max": float(ratios.max()),
        "test_ratio_unclipped_median": float(np.median([r["test_ratio_unclipped"] for r in rows])),
        "test_ratio_unclipped_max": float(max(r["test_ratio_unclipped"] for r in rows)),
        "share_identified_mean": float(np.mean([r["share_identified"] for r in rows])),
        "algorithm1_share_mean": float(np.mean([r["share_algorithm1_unsimplified"] for r in rows])),
        "sign_right_share": (sum(r["sign_right"] for r in rows) / identified)
        if identified
        else None,
        "median_abs_error": float(np.median(errors)) if errors else None,
        "median_weight_abs_error": float(np.median(weights)) if weights else None,
        "train_mse_mean": float(np.mean([r["train_mse"] for r in rows])),
        "test_mse_mean": float(np.mean([r["test_mse"] for r in rows])),
        "wall_s_mean": float(np.mean([r["wall_s"] for r in rows])),
    }
