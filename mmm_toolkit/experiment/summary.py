"""The experiment's statistics over participants: the paper's Table 4 and beyond.

Per variable (every measured goal and emotion, and the true cost J): the mean over
participants of each participant's session mean with the model-based controller and with the
rule-based robot, ``difference_pct`` as in the paper's Table 4 -- (rule - mbc) / 2 x 100, the
difference as a share of the [-1, 1] range, positive when lower with the controller -- and the
p-value of a paired t-test over participants (scipy.stats.ttest_rel; None where it is
undefined: fewer than two participants, or differences without any spread).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from mmm_toolkit.experiment.design import BEST_FIXED, MBC, RULE, TRUE_MBC
from mmm_toolkit.identify.truth_comparison import summarize_comparisons

COST = "J"


def arm_values(record: Mapping[str, Any], arm: str, variable: str) -> float:
    """A participant's session mean of `variable` (or J) in `arm`."""
    values = record["arms"][arm]
    return float(values[COST] if variable == COST else values["variables"][variable])


def paired_p_value(first: Sequence[float], second: Sequence[float]) -> float | None:
    """The paired t-test's p; None with fewer than two pairs or differences all alike."""
    differences = np.subtract(first, second)
    # A spread at rounding level makes t arbitrary: no spread, no test.
    if len(differences) < 2 or np.ptp(differences) <= 1e-12 * max(1.0, np.abs(differences).max()):
        return None
    p = float(stats.ttest_rel(first, second).pvalue)
    return p if math.isfinite(p) else None


def comparison(
    records: Sequence[Mapping[str, Any]], variable: str, arm: str, baseline: str = RULE
) -> dict[str, Any]:
    """`arm` against `baseline` on `variable` over the participants."""
    ours = [arm_values(r, arm, variable) for r in records]
    theirs = [arm_values(r, baseline, variable) for r in records]
    arm_mean, base_mean = float(np.mean(ours)), float(np.mean(theirs))
    return {
        f"{arm}_mean": arm_mean,
        f"{baseline}_mean": base_mean,
        "difference_pct": (base_mean - arm_mean) / 2 * 100,
        "relative_pct": (base_mean - arm_mean) / abs(base_mean) * 100 if base_mean else None,
        "p_value": paired_p_value(ours, theirs),
        "lower_for": int(sum(o < t for o, t in zip(ours, theirs, strict=True))),
    }


def summarize(
    records: Sequence[Mapping[str, Any]], variables: Sequence[str], arms: Sequence[str]
) -> dict[str, Any]:
    """summary.json's statistics (the design and the seed are added by the caller)."""
    names = [*variables, COST]
    return {
        "variables": {v: comparison(records, v, MBC) for v in names},
        "participants": [_participant(r, names, arms) for r in records],
        "arms": {a: _arm(records, a) for a in arms},
        "versus_rule": {
            a: {v: comparison(records, v, a) for v in names} for a in arms if a not in (RULE,)
        },
        "oracles": _oracles(records, arms),
        "identification": _identification(records),
        "stability": _stability(records),
    }


def _participant(
    record: Mapping[str, Any], names: Sequence[str], arms: Sequence[str]
) -> dict[str, Any]:
    return {
        "participant": record["participant"],
        "seed": record["seed"],
        "order": record["order"],
        "stability": record["stability"]["verdict"],
        "J_per_arm": {a: arm_values(record, a, COST) for a in arms},
        "variables": {
            v: {"mbc_mean": arm_values(record, MBC, v), "rule_mean": arm_values(record, RULE, v)}
            for v in names
        },
        "quit": {a: record["arms"][a]["quit"] for a in (MBC, RULE)},
        "skips": {a: record["arms"][a]["skips"] for a in (MBC, RULE)},
    }


def _arm(records: Sequence[Mapping[str, Any]], arm: str) -> dict[str, Any]:
    return {
        "J_mean": float(np.mean([arm_values(r, arm, COST) for r in records])),
        "quits": int(sum(r["arms"][arm]["quit"] for r in records)),
        "skips": int(sum(r["arms"][arm]["skips"] for r in records)),
        "episodes_mean": float(np.mean([r["arms"][arm]["episodes"] for r in records])),
    }


def _oracles(records: Sequence[Mapping[str, Any]], arms: Sequence[str]) -> dict[str, Any]:
    """How much of the true model's gain over the rule-based robot the fitted model keeps."""
    if TRUE_MBC not in arms:
        return {}
    rule = np.mean([arm_values(r, RULE, COST) for r in records])
    fitted = np.mean([arm_values(r, MBC, COST) for r in records])
    true = np.mean([arm_values(r, TRUE_MBC, COST) for r in records])
    best = np.mean([arm_values(r, BEST_FIXED, COST) for r in records])
    gain = rule - true
    return {
        "J_rule": float(rule),
        "J_mbc": float(fitted),
        "J_true_mbc": float(true),
        "J_best_fixed": float(best),
        "gain_kept_pct": float((rule - fitted) / gain * 100) if gain > 0 else None,
    }


def _identification(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    summary = summarize_comparisons([r["fit"] for r in records])
    summary["share_algorithm1_mean"] = float(
        np.mean([r["fit"]["share_algorithm1"] for r in records])
    )
    strategies: dict[str, Any] = {}
    for name in records[0]["strategies"]:
        rows = [r["strategies"][name] for r in records]
        strategies[name] = {k: float(np.mean([row[k] for row in rows])) for k in rows[0]}
    summary["strategies"] = strategies
    return summary


def _stability(records: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    verdicts = [r["stability"]["verdict"] for r in records]
    return {v: verdicts.count(v) for v in sorted(set(verdicts), key=str)}
