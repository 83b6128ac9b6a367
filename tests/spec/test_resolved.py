"""The resolved form: structured keys, ids formatted once, read alike by table and compiler."""

from __future__ import annotations

from pathlib import Path

import pytest

from mmm_toolkit.api import load_model
from mmm_toolkit.spec.parameters import parameter_table
from mmm_toolkit.spec.resolved import ParameterKey, Role, resolve

VARIANTS = [(), ("simplified", "bias_bored"), ("all_scheduled_weights",), ("no_scheduled_weights",)]


@pytest.mark.parametrize(
    ("role", "element", "detail", "expected"),
    [
        (Role.LINKAGE, "goal.g <- belief.b", None, "goal.g <- belief.b"),
        (Role.LINKAGE, "goal.g <- belief.b", "neg", "goal.g <- belief.b [neg]"),
        (Role.REASONING, "rpk.x <- input.x", "decay", "rpk.x <- input.x : decay"),
        (Role.SELF_WEIGHT, "goal", None, "goal : self_weight"),
        (Role.INTENTION_TERM, "intention.i", "goal.g", "intention.i <- goal.g"),
        (Role.OFFSET, "intention.i", None, "intention.i : offset"),
        (Role.THRESHOLD, "intention.i", None, "intention.i : threshold"),
    ],
)
def test_the_id_formats(role: Role, element: str, detail: str | None, expected: str) -> None:
    assert ParameterKey(role, element, detail).id == expected


@pytest.mark.parametrize("variants", VARIANTS, ids=[" ".join(v) or "complete" for v in VARIANTS])
def test_table_and_compiler_read_the_same_keys(
    shipped_model: Path, variants: tuple[str, ...]
) -> None:
    loaded = load_model(shipped_model, variants)
    resolved = resolve(loaded.spec)
    model = loaded.compile()
    keys = [p.key for p in resolved.parameters()]
    assert len(set(keys)) == len(keys)
    assert [k.id for k in keys] == [p.id for p in parameter_table(loaded.spec)]
    assert list(model.parameter_ids) == [k.id for k in keys]
    # Every compiled linkage row points at its resolved pieces, in the pieces' order.
    by_key = {linkage.key: linkage for linkage in resolved.linkages}
    links = model.linkages
    for row, key in enumerate(links.keys):
        pieces = links.piece_param[links.piece_start[row] : links.piece_start[row + 1]]
        assert [model.parameter_ids[i] for i in pieces] == [p.id for p in by_key[key].pieces]
        assert model.slots[links.source[row]] == by_key[key].source


def test_a_scheduled_weight_resolves_to_its_pieces(shipped_model: Path) -> None:
    resolved = resolve(load_model(shipped_model).spec)
    linkage = next(
        k for k in resolved.linkages if k.key == "emotion.bored <- belief.game_difficulty"
    )
    assert linkage.scheduled and linkage.labels == ("neg", "pos")
    assert linkage.source_breakpoints == (0.0,) and linkage.target_breakpoints == ()
    assert (linkage.target, linkage.source) == ("emotion.bored", "belief.game_difficulty")
    assert [p.default_bounds for p in linkage.pieces] == [(-0.5, 0.5), (-0.5, 0.5)]
    shared = resolved.self_weight("emotion.bored")
    assert shared is not None and shared.key == ParameterKey(Role.SELF_WEIGHT, "emotion")
    assert resolved.self_weight("pk.game_difficulty") is None
