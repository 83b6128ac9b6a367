"""The resolved form of a spec: typed elements whose parameters carry structured keys.

The spec keeps what the user wrote (`<target> <- <source>` strings, shorthands, kind-wide self
weights); the resolved form is what the stages downstream read -- the parameter table, the path
diagram, the compiler and the stability analysis. Every parameter has a :class:`ParameterKey`,
and :attr:`ParameterKey.id` is the one place where a parameter id is formatted:

- `<target> <- <source>` for a linkage weight, `... [<piece>]` for a piece of a scheduled one;
- `<target> <- <source> : <field>` for a field of a rational-reasoning term;
- `<variable> : self_weight` (or `<kind> : self_weight` when shared by a kind);
- `<intention> <- <state>`, `<intention> : offset`, `<intention> : threshold`.

Resolution never raises: validation builds the parameter table of specs that are only
schema-valid, and the diagram of a partly wrong model is still drawn. A malformed link key
resolves with `ends` None.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from itertools import product

from mmm_toolkit.spec.loader import NodePath
from mmm_toolkit.spec.model import (
    FAMILY_FIELDS,
    Comparison,
    DefaultBounds,
    Kind,
    Linkage,
    ModelSpec,
    ParameterBase,
    Schedule,
)
from mmm_toolkit.spec.priors import Prior
from mmm_toolkit.spec.variants import LINK, split_link


class Role(StrEnum):
    """What a parameter is in the model (the suffix of its id where it has one)."""

    REASONING = "reasoning"
    SELF_WEIGHT = "self_weight"
    LINKAGE = "linkage"
    INTENTION_TERM = "intention_term"
    OFFSET = "offset"
    THRESHOLD = "threshold"


@dataclass(frozen=True)
class ParameterKey:
    """A parameter as (role, element key in the model file, detail).

    detail: the field of a reasoning term, the piece label of a scheduled weight, the state
    of an intention term; None otherwise.
    """

    role: Role
    element: str
    detail: str | None = None

    @property
    def id(self) -> str:
        """The canonical parameter id (the only place ids are formatted)."""
        if self.role is Role.LINKAGE:
            return self.element if self.detail is None else f"{self.element} [{self.detail}]"
        if self.role is Role.INTENTION_TERM:
            return f"{self.element}{LINK}{self.detail}"
        suffix = self.detail if self.role is Role.REASONING else self.role.value
        return f"{self.element} : {suffix}"


@dataclass(frozen=True)
class ResolvedParameter:
    """One parameter: its key, what the file says of it, where, and its default bounds."""

    key: ParameterKey
    value: ParameterBase
    path: NodePath
    default_bounds: tuple[float, float] | None = None

    @property
    def id(self) -> str:
        return self.key.id


@dataclass(frozen=True)
class _Link:
    """An element keyed `<target> <- <source>`; ends None when the key is malformed."""

    key: str
    ends: tuple[str, str] | None

    @property
    def target(self) -> str:
        return self.ends[0] if self.ends else ""

    @property
    def source(self) -> str:
        return self.ends[1] if self.ends else ""


@dataclass(frozen=True)
class ResolvedTerm(_Link):
    """A rational-reasoning term: `fields` in FAMILY_FIELDS order, None where absent."""

    family: str
    fields: tuple[ResolvedParameter | None, ...]


@dataclass(frozen=True)
class ResolvedLinkage(_Link):
    """A linkage weight: one piece when scalar, else one per (source cell, target cell).

    Piece index = source cell * (len(target_breakpoints) + 1) + target cell, where a value v
    is in cell m when breakpoints[m-1] <= v < breakpoints[m] (the kernel's rule).
    """

    scheduled: bool
    pieces: tuple[ResolvedParameter, ...]
    source_breakpoints: tuple[float, ...] = ()
    target_breakpoints: tuple[float, ...] = ()

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(p.key.detail or "" for p in self.pieces)

    def piece(self, source_cell: int, target_cell: int) -> int:
        return source_cell * (len(self.target_breakpoints) + 1) + target_cell


@dataclass(frozen=True)
class ResolvedIntention:
    id: str
    terms: tuple[tuple[str, ResolvedParameter], ...]
    offset: ResolvedParameter | None
    threshold: ResolvedParameter
    comparison: Comparison


@dataclass(frozen=True)
class ResolvedModel:
    """Every parameterized element of a spec, in the order of the model file."""

    terms: tuple[ResolvedTerm, ...]
    self_weights: Mapping[str, ResolvedParameter]
    linkages: tuple[ResolvedLinkage, ...]
    intentions: tuple[ResolvedIntention, ...]
    priors: Mapping[str, Prior]

    def parameters(self) -> list[ResolvedParameter]:
        """Every parameter in the table's order: perception, cognition, decision."""
        result = [p for term in self.terms for p in term.fields if p is not None]
        result.extend(self.self_weights.values())
        result.extend(p for linkage in self.linkages for p in linkage.pieces)
        for intention in self.intentions:
            result.extend(weight for _, weight in intention.terms)
            if intention.offset is not None:
                result.append(intention.offset)
            result.append(intention.threshold)
        return result

    def self_weight(self, variable_id: str) -> ResolvedParameter | None:
        """The variable's own self weight, else its kind's, else None (weight 0)."""
        kind = kind_of(variable_id)
        for key in (variable_id, kind.value if kind else None):
            if key is not None and key in self.self_weights:
                return self.self_weights[key]
        return None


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


def _term(key: str, term: object, family: str) -> ResolvedTerm:
    fields = []
    for name in FAMILY_FIELDS[family]:
        value = getattr(term, name)
        path: NodePath = ("perception", "reasoning", key, name)
        resolved = ResolvedParameter(ParameterKey(Role.REASONING, key, name), value, path)
        fields.append(resolved if value is not None else None)
    return ResolvedTerm(key, split_link(key), family, tuple(fields))


def _linkage(key: str, linkage: Linkage, default_bounds: DefaultBounds) -> ResolvedLinkage:
    ends = split_link(key)
    target_kind = kind_of(ends[0]) if ends else None
    default = default_bounds.of(target_kind) if target_kind else None
    path: NodePath = ("cognition", "linkages", key)
    schedule = linkage.schedule
    if schedule is None:
        weight = ResolvedParameter(ParameterKey(Role.LINKAGE, key), linkage, path, default)
        return ResolvedLinkage(key, ends, False, (weight,))
    overrides = linkage.pieces or {}
    pieces = []
    for label in piece_labels(schedule):
        piece = overrides.get(label)
        value: ParameterBase = piece if piece is not None else linkage
        where = (*path, "pieces", label) if piece is not None else path
        key_of_piece = ParameterKey(Role.LINKAGE, key, label)
        pieces.append(ResolvedParameter(key_of_piece, value, where, default))
    return ResolvedLinkage(
        key,
        ends,
        True,
        tuple(pieces),
        tuple(schedule.source_breakpoints),
        tuple(schedule.target_breakpoints),
    )


def _intention(intention_id: str, spec: ModelSpec) -> ResolvedIntention:
    intention = spec.decision.intentions[intention_id]
    base: NodePath = ("decision", "intentions", intention_id)
    terms = tuple(
        (
            state_id,
            ResolvedParameter(
                ParameterKey(Role.INTENTION_TERM, intention_id, state_id),
                weight,
                (*base, "terms", state_id),
            ),
        )
        for state_id, weight in intention.terms.items()
    )
    offset = (
        ResolvedParameter(
            ParameterKey(Role.OFFSET, intention_id), intention.offset, (*base, "offset")
        )
        if intention.offset is not None
        else None
    )
    threshold = ResolvedParameter(
        ParameterKey(Role.THRESHOLD, intention_id), intention.threshold, (*base, "threshold")
    )
    return ResolvedIntention(intention_id, terms, offset, threshold, intention.comparison)


def resolve(spec: ModelSpec) -> ResolvedModel:
    """The resolved form of a (schema-valid) spec."""
    cognition = spec.cognition
    return ResolvedModel(
        terms=tuple(_term(k, t, t.family) for k, t in spec.perception.reasoning.items()),
        self_weights={
            key: ResolvedParameter(
                ParameterKey(Role.SELF_WEIGHT, key), weight, ("cognition", "self_weights", key)
            )
            for key, weight in cognition.self_weights.items()
        },
        linkages=tuple(
            _linkage(k, linkage, cognition.default_bounds)
            for k, linkage in cognition.linkages.items()
        ),
        intentions=tuple(_intention(i, spec) for i in spec.decision.intentions),
        priors=spec.priors,
    )
