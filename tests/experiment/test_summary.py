"""The experiment's statistics on hand-made participant records."""

from __future__ import annotations

import math
from typing import Any

import pytest
from scipy import stats

from mmm_toolkit.experiment.summary import comparison, paired_p_value, summarize


def _record(name: str, bored: tuple[float, float], cost: tuple[float, float]) -> dict[str, Any]:
    arms = {
        arm: {"J": j, "quit": False, "skips": 0, "episodes": 10, "variables": {"emotion.bored": b}}
        for arm, b, j in zip(("mbc", "rule"), bored, cost, strict=True)
    }
    return {
        "participant": name,
        "seed": 1,
        "order": ["mbc", "rule"],
        "stability": {"verdict": "stable"},
        "arms": arms,
    }


def test_difference_pct_is_the_papers_share_of_the_range() -> None:
    # The paper's boredom row: MBC -0.460, RBC -0.140 -> (RBC - MBC) / 2 x 100 = 16.0.
    records = [_record("a", (-0.46, -0.14), (1.0, 2.0)), _record("b", (-0.46, -0.14), (1.0, 2.0))]
    row = comparison(records, "emotion.bored", "mbc")
    assert row["mbc_mean"] == pytest.approx(-0.46)
    assert row["rule_mean"] == pytest.approx(-0.14)
    assert row["difference_pct"] == pytest.approx(16.0)
    assert row["lower_for"] == 2
    # J: 1.0 against 2.0 is 50 % of the range and 50 % lower.
    cost = comparison(records, "J", "mbc")
    assert cost["difference_pct"] == pytest.approx(50.0)
    assert cost["relative_pct"] == pytest.approx(50.0)


def test_p_value_is_the_paired_t_test_computed_by_hand() -> None:
    mbc, rule = [0.1, 0.4, 0.2, 0.5], [0.3, 0.5, 0.6, 0.6]
    d = [r - m for m, r in zip(mbc, rule, strict=True)]
    n = len(d)
    mean = sum(d) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1))
    t = mean / (sd / math.sqrt(n))
    expected = 2 * stats.t.sf(abs(t), n - 1)
    assert paired_p_value(mbc, rule) == pytest.approx(expected, rel=1e-12)


def test_p_value_is_undefined_without_a_difference_or_a_second_participant() -> None:
    assert paired_p_value([0.2, 0.3], [0.2, 0.3]) is None
    assert paired_p_value([0.2, 0.3], [0.5, 0.6]) is None  # every difference alike
    assert paired_p_value([0.2], [0.5]) is None


def test_summary_lists_every_variable_and_participant() -> None:
    records = [_record("a", (0.1, 0.3), (1.0, 1.5)), _record("b", (0.2, 0.1), (2.0, 1.0))]
    for record in records:
        record["fit"] = {
            "train_mse": 0.1, "test_mse": 0.2, "test_ratio": 1.0, "test_ratio_unclipped": 1.0,
            "n_input_parameters": 4, "n_identified": 2, "share_identified": 0.5,
            "share_algorithm1_unsimplified": 1.0, "share_algorithm1": 1.0, "sign_right": 2,
            "abs_errors": [0.1], "weight_abs_errors": [0.1], "wall_s": 1.0,
        }  # fmt: skip
        record["strategies"] = {}
    summary = summarize(records, ["emotion.bored"], ["mbc", "rule"])
    assert set(summary["variables"]) == {"emotion.bored", "J"}
    assert [p["participant"] for p in summary["participants"]] == ["a", "b"]
    assert summary["participants"][1]["variables"]["J"] == {"mbc_mean": 2.0, "rule_mean": 1.0}
    assert summary["variables"]["J"]["lower_for"] == 1
    assert summary["stability"] == {"stable": 2}
