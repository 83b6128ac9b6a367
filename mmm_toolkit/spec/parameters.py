"""The parameter table of a spec: every parameter with its canonical id, derived from the graph.

Ids: `<target> <- <source>` for a linkage weight, `... [<piece>]` for a piece of a scheduled
weight, `<target> <- <source> : <field>` for a rational-reasoning term, `<variable> : self_weight`
(or `<kind> : self_weight` when shared by a kind), `<intention> : threshold | offset` and
`<intention> <- <state>` for rational intention selection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from itertools import product

from mmm_toolkit.spec.loader import NodePath
from mmm_toolkit.spec.model import (
    FAMILY_FIELDS,
    Kind,
    Linkage,
    ModelSpec,
    ParameterBase,
    Scale,
    Schedule,
)


class Group(StrEnum):
    """Which stage of identification a parameter belongs to."""

    PERCEPTION = "perception"
    COGNITION = "cognition"
    DECISION = "decision"


@dataclass(frozen=True)
class ParameterInfo:
    id: str
    group: Group
    initial: float
    lower: float
    upper: float
    scale: Scale
    estimate: bool
    path: NodePath

    @property
    def is_threshold(self) -> bool:
        """An intention's threshold (a parameter file lists these under `thresholds:`)."""
        return self.group is Group.DECISION and self.path[-1:] == ("threshold",)

    def as_dict(self) -> dict[str, object]:
        return {
            "id": self.id,
            "group": self.group.value,
            "lower": self.lower,
            "upper": self.upper,
            "initial": self.initial,
            "scale": self.scale.value,
            "estimate": self.estimate,
        }


def kind_of(variable_id: str) -> Kind | None:
    prefix = variable_id.partition(".")[0]
    try:
        return Kind(prefix)
    except ValueError:
        return None


def piece_labels(schedule: Schedule) -> list[str]:
    """Labels of every piece: source pieces, crossed with target pieces when those exist."""
    source = schedule.source_labels or [
        f"s{i}" for i in range(len(schedule.source_breakpoints) + 1)
    ]
    if not schedule.target_breakpoints:
        return list(source)
    target = schedule.target_labels or [
        f"t{i}" for i in range(len(schedule.target_breakpoints) + 1)
    ]
    return [f"{s}, {t}" for s, t in product(source, target)]


def default_initial(lower: float, upper: float, scale: Scale) -> float:
    """The middle of the bounds on the search scale (linear when log10 bounds are not positive)."""
    # Bounds are not checked yet when the table is built (validation reports them from the
    # table), so reversed, non-positive or extreme bounds must not raise here.
    if scale is Scale.LOG10 and 0 < lower <= upper < math.inf:
        try:
            return float(10 ** ((math.log10(lower) + math.log10(upper)) / 2))
        except OverflowError:  # both bounds next to the largest float
            return math.sqrt(lower) * math.sqrt(upper)
    # Halves first: lower + upper can overflow where their mean does not.
    return lower / 2 + upper / 2


def _info(
    pid: str,
    group: Group,
    spec: ParameterBase,
    path: NodePath,
    default_bounds: tuple[float, float] | None = None,
) -> ParameterInfo:
    bounds = spec.bounds or default_bounds
    if not spec.estimate:
        value = spec.initial if spec.initial is not None else 0.0
        lower, upper = bounds if bounds else (value, value)
        return ParameterInfo(pid, group, value, lower, upper, spec.scale, False, path)
    lower, upper = bounds if bounds else (-math.inf, math.inf)
    initial = spec.initial
    if initial is None:
        initial = default_initial(lower, upper, spec.scale) if bounds else 0.0
    return ParameterInfo(pid, group, initial, lower, upper, spec.scale, True, path)


def linkage_parameters(
    key: str, linkage: Linkage, default_bounds: tuple[float, float] | None
) -> list[ParameterInfo]:
    path: NodePath = ("cognition", "linkages", key)
    if linkage.schedule is None:
        return [_info(key, Group.COGNITION, linkage, path, default_bounds)]
    overrides = linkage.pieces or {}
    result = []
    for label in piece_labels(linkage.schedule):
        piece = overrides.get(label)
        spec: ParameterBase = piece if piece is not None else linkage
        where = (*path, "pieces", label) if piece is not None else path
        result.append(_info(f"{key} [{label}]", Group.COGNITION, spec, where, default_bounds))
    return result


def parameter_table(spec: ModelSpec) -> list[ParameterInfo]:
    """Every parameter of the model in a stable order: perception, cognition, decision."""
    table: list[ParameterInfo] = []
    path: NodePath
    for key, term in spec.perception.reasoning.items():
        for field_name in FAMILY_FIELDS[term.family]:
            value = getattr(term, field_name)
            if value is not None:
                path = ("perception", "reasoning", key, field_name)
                table.append(_info(f"{key} : {field_name}", Group.PERCEPTION, value, path))
    bounds = spec.cognition.default_bounds
    for key, weight in spec.cognition.self_weights.items():
        path = ("cognition", "self_weights", key)
        table.append(_info(f"{key} : self_weight", Group.COGNITION, weight, path))
    for key, linkage in spec.cognition.linkages.items():
        target_kind = kind_of(key.partition(" <- ")[0])
        default = bounds.get(target_kind.value) if target_kind else None
        table.extend(linkage_parameters(key, linkage, default))
    for intention_id, intention in spec.decision.intentions.items():
        base = ("decision", "intentions", intention_id)
        for state_id, weight in intention.terms.items():
            path = (*base, "terms", state_id)
            table.append(_info(f"{intention_id} <- {state_id}", Group.DECISION, weight, path))
        if intention.offset is not None:
            table.append(_info(f"{intention_id} : offset", Group.DECISION, intention.offset, base))
        path = (*base, "threshold")
        table.append(
            _info(f"{intention_id} : threshold", Group.DECISION, intention.threshold, path)
        )
    return table
