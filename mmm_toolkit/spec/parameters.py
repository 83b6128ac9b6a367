"""The parameter table of a spec: every parameter with its canonical id, bounds and group.

The table reads the resolved form (mmm_toolkit.spec.resolved), where ids are formatted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum

from mmm_toolkit.spec.loader import NodePath
from mmm_toolkit.spec.model import ModelSpec, Scale
from mmm_toolkit.spec.priors import Prior, prior_of
from mmm_toolkit.spec.resolved import ResolvedModel, ResolvedParameter, Role, resolve

# Kept importable from here (identification reads them with the table); defined beside ids.
from mmm_toolkit.spec.resolved import kind_of as kind_of
from mmm_toolkit.spec.resolved import piece_labels as piece_labels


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
    prior: Prior | None = None  # from the model's priors section (estimated ones only)

    @property
    def is_threshold(self) -> bool:
        """An intention's threshold (a parameter file lists these under `thresholds:`)."""
        return self.group is Group.DECISION and self.path[-1:] == ("threshold",)

    def as_dict(self) -> dict[str, object]:
        result: dict[str, object] = {
            "id": self.id,
            "group": self.group.value,
            "lower": self.lower,
            "upper": self.upper,
            "initial": self.initial,
            "scale": self.scale.value,
            "estimate": self.estimate,
        }
        if self.prior is not None:
            result["prior"] = {"type": self.prior.type.value, "parameters": self.prior.parameters}
        return result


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


#: The identification stage of each role of parameter.
GROUP_OF_ROLE: dict[Role, Group] = {
    Role.REASONING: Group.PERCEPTION,
    Role.SELF_WEIGHT: Group.COGNITION,
    Role.LINKAGE: Group.COGNITION,
    Role.INTENTION_TERM: Group.DECISION,
    Role.OFFSET: Group.DECISION,
    Role.THRESHOLD: Group.DECISION,
}


def _info(parameter: ResolvedParameter, priors: Mapping[str, Prior]) -> ParameterInfo:
    pid, group, spec = parameter.id, GROUP_OF_ROLE[parameter.key.role], parameter.value
    path = parameter.path
    bounds = spec.bounds or parameter.default_bounds
    if not spec.estimate:
        value = spec.initial if spec.initial is not None else 0.0
        lower, upper = bounds if bounds else (value, value)
        return ParameterInfo(pid, group, value, lower, upper, spec.scale, False, path)
    lower, upper = bounds if bounds else (-math.inf, math.inf)
    initial = spec.initial
    if initial is None:
        initial = default_initial(lower, upper, spec.scale) if bounds else 0.0
    found = prior_of(pid, parameter.key.element, priors)
    prior = found[1] if found else None
    return ParameterInfo(pid, group, initial, lower, upper, spec.scale, True, path, prior)


def resolved_table(resolved: ResolvedModel) -> list[ParameterInfo]:
    """The table of a resolved model, in the order of ResolvedModel.parameters()."""
    return [_info(p, resolved.priors) for p in resolved.parameters()]


def parameter_table(spec: ModelSpec) -> list[ParameterInfo]:
    """Every parameter of the model in a stable order: perception, cognition, decision."""
    return resolved_table(resolve(spec))
