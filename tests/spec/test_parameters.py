"""The parameter table: canonical ids, the authors' parameter counts, defaults from bounds."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from conftest import TINY_MODEL

from mmm_toolkit.api import load_model
from mmm_toolkit.spec.loader import parse_document
from mmm_toolkit.spec.model import Scale
from mmm_toolkit.spec.parameters import Group, ParameterInfo, default_initial, parameter_table
from mmm_toolkit.validate import validate_document

#: variants -> (estimated perception + cognition parameters, decision thresholds), from
#: shared/golden/README.md and docs/reference-semantics.md.
CONFIGURATIONS: list[tuple[tuple[str, ...], int, int]] = [
    ((), 35, 5),
    (("simplified",), 28, 2),
    (("simplified", "bias_bored"), 29, 2),
    (("simplified", "bias_bored", "no_scheduled_weights"), 24, 2),
    (("bias_bored",), 36, 5),
    (("bias_bored", "no_scheduled_weights"), 29, 5),
    (("all_scheduled_weights",), 42, 5),
    (("linear_perception",), 33, 5),
    (("simplified", "bias_bored", "slow"), 29, 2),
    (("simplified", "bias_bored", "no_scheduled_weights", "slow"), 24, 2),
]


def _estimated(path: Path, variants: tuple[str, ...]) -> list[ParameterInfo]:
    return [p for p in load_model(path, variants).parameters() if p.estimate]


@pytest.mark.parametrize(
    ("variants", "identifiable", "thresholds"),
    CONFIGURATIONS,
    ids=[" ".join(c[0]) or "complete" for c in CONFIGURATIONS],
)
def test_parameter_counts_of_the_configurations(
    shipped_model: Path, variants: tuple[str, ...], identifiable: int, thresholds: int
) -> None:
    estimated = _estimated(shipped_model, variants)
    decision = [p for p in estimated if p.group is Group.DECISION]
    assert len(estimated) - len(decision) == identifiable
    assert len(decision) == thresholds
    assert all(p.id.endswith(" : threshold") for p in decision)
    assert sum(p.group is Group.PERCEPTION for p in estimated) == (
        6 if "linear_perception" in variants else 8
    )


def test_canonical_ids(shipped_model: Path) -> None:
    ids = {p.id for p in _estimated(shipped_model, ())}
    assert "pk.game_difficulty <- rpk.game_difficulty" in ids
    assert "goal.quit_game <- belief.game_difficulty [neg]" in ids
    assert "goal.quit_game <- belief.game_difficulty [pos]" in ids
    assert "rpk.game_difficulty <- input.time_to_solve : decay" in ids
    assert "rpk.game_difficulty <- input.skipped_puzzle : if_false" in ids
    assert "intention.ask_easier_game : threshold" in ids


def test_ids_are_unique_and_order_is_perception_cognition_decision(shipped_model: Path) -> None:
    table = load_model(shipped_model).parameters()
    assert len({p.id for p in table}) == len(table)
    groups = [p.group for p in table]
    assert groups == sorted(groups, key=list(Group).index)


def test_bounds_come_from_default_bounds_of_the_target_kind(shipped_model: Path) -> None:
    by_id = {p.id: p for p in _estimated(shipped_model, ())}
    weight = by_id["emotion.bored <- constant.focused"]
    assert (weight.lower, weight.upper, weight.initial) == (-0.5, 0.5, 0.0)
    decay = by_id["rpk.game_difficulty <- input.n_wrong_attempts : decay"]
    assert decay.scale is Scale.LOG10
    assert decay.initial == pytest.approx(1.0)  # the geometric middle of [0.1, 10]


def test_fixed_parameters_have_their_value_as_bounds() -> None:
    spec = validate_document(parse_document(TINY_MODEL, "t")).spec
    assert spec is not None
    fixed = {p.id: p for p in parameter_table(spec) if not p.estimate}
    assert fixed["goal : self_weight"] == ParameterInfo(
        "goal : self_weight", Group.COGNITION, 0.9, 0.9, 0.9, Scale.LIN, False,
        ("cognition", "self_weights", "goal"),
    )  # fmt: skip


def test_as_dict_has_the_table_columns(shipped_model: Path) -> None:
    row = load_model(shipped_model).parameters()[0].as_dict()
    assert set(row) == {"id", "group", "lower", "upper", "initial", "scale", "estimate"}


@pytest.mark.parametrize(
    ("lower", "upper", "scale", "expected"),
    [
        (0.0, 2.0, Scale.LIN, 1.0),
        (0.1, 10.0, Scale.LOG10, 1.0),
        (-1.0, 1.0, Scale.LOG10, 0.0),  # not positive: the linear middle
        (1.0, -1.0, Scale.LOG10, 0.0),  # reversed bounds must not raise (a domain error once)
        (1.0, math.inf, Scale.LOG10, math.inf),
    ],
)
def test_default_initial(lower: float, upper: float, scale: Scale, expected: float) -> None:
    assert default_initial(lower, upper, scale) == pytest.approx(expected)
