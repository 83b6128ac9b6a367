"""Simplifications of a model as one cumulative overlay: the variant that `mmm fit` writes.

A :class:`ModelEdit` holds what the simplification changed relative to the model it fits
(the input file with the given variants applied): linkages and reasoning terms removed,
scheduled weights made scalar, parameters fixed. It renders as a variant (``remove`` and
``replace``) of that model, so the final model is an ordinary, valid model file.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import Any, Literal

from mmm_toolkit.spec.loader import Document
from mmm_toolkit.spec.parameters import ParameterInfo
from mmm_toolkit.spec.variants import apply_variants

ChangeKind = Literal["fix", "remove", "unschedule"]
FITTED_VARIANT = "fitted"

_Key = tuple[tuple[str, ...], str]  # (collection path, element key)


@dataclass(frozen=True)
class Change:
    """One simplification step: what, on which element or parameter, and why."""

    kind: ChangeKind
    target: str  # a linkage/reasoning key (remove, unschedule) or a parameter id (fix)
    reason: str
    value: float | None = None  # fix: the value

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "target": self.target,
            "value": self.value,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class ModelEdit:
    """The cumulative overlay (see the module docstring); immutable, one change at a time."""

    base: dict[str, Any]  # the document data of the model being simplified
    removed: tuple[str, ...] = ()
    replaced: dict[_Key, Any] = field(default_factory=dict)
    changes: tuple[Change, ...] = ()

    def entry(self, path: tuple[str, ...], key: str) -> Any:
        if (path, key) in self.replaced:
            return copy.deepcopy(self.replaced[(path, key)])
        node: Any = self.base
        for part in path:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        return copy.deepcopy(node[key])

    def with_change(self, change: Change, parameters: dict[str, ParameterInfo]) -> ModelEdit:
        if change.kind == "remove":
            replaced = {k: v for k, v in self.replaced.items() if k[1] != change.target}
            return replace(
                self,
                removed=(*self.removed, change.target),
                replaced=replaced,
                changes=(*self.changes, change),
            )
        if change.kind == "unschedule":
            key = (("cognition", "linkages"), change.target)
            entry = self.entry(*key)
            scalar = {
                k: v for k, v in _as_mapping(entry).items() if k not in ("schedule", "pieces")
            }
            return self._replacing(key, scalar or "estimate", change)
        return self._fixing(change, parameters[change.target])

    def _replacing(self, key: _Key, entry: Any, change: Change) -> ModelEdit:
        replaced = {**self.replaced, key: entry}
        return replace(self, replaced=replaced, changes=(*self.changes, change))

    def _fixing(self, change: Change, info: ParameterInfo) -> ModelEdit:
        value = float(change.value if change.value is not None else info.initial)
        path = tuple(str(p) for p in info.path)
        collection, key, rest = path[:2], path[2], path[3:]
        if collection == ("perception", "reasoning"):
            term = self.entry(collection, key)
            term[rest[0]] = value
            return self._replacing((collection, key), term, change)
        label = change.target.rpartition("[")[2].rstrip("]") if change.target.endswith("]") else ""
        if collection == ("cognition", "linkages") and label:
            linkage = _as_mapping(self.entry(collection, key))
            linkage["pieces"] = {**linkage.get("pieces", {}), label: value}
            return self._replacing((collection, key), linkage, change)
        return self._replacing((collection, key), value, change)

    def variant(self, description: str) -> dict[str, Any]:
        """The overlay as a variant of the model being simplified."""
        replace_section: dict[str, Any] = {}
        for (path, key), entry in self.replaced.items():
            node = replace_section
            for part in path:
                node = node.setdefault(part, {})
            node[key] = entry
        result: dict[str, Any] = {"description": description}
        if self.removed:
            result["remove"] = list(self.removed)
        if replace_section:
            result["replace"] = replace_section
        return result


def _as_mapping(entry: Any) -> dict[str, Any]:
    """A linkage entry in its long form (a number means fixed, `estimate` estimated)."""
    if isinstance(entry, dict):
        return dict(entry)
    if entry == "estimate":
        return {}
    return {"initial": entry, "estimate": False}


def merged_base(document: Document, variants: tuple[str, ...]) -> Document:
    """The document with its variants applied, as a base without variants of its own."""
    merged, _ = apply_variants(document, variants)
    merged.data["variants"] = {}
    return merged


def with_variant(base: Document, edit: ModelEdit, description: str) -> Document:
    """A copy of `base` whose only variant is the edit, named FITTED_VARIANT."""
    data = copy.deepcopy(base.data)
    data["variants"] = {FITTED_VARIANT: edit.variant(description)}
    return Document(base.source, data, dict(base.locations), list(base.duplicate_keys))
