"""Named overlays: apply `remove`, `add` and `replace` of a variant to a model document.

Overlays work on the plain document (not on the pydantic objects) so that the merged model is
validated exactly like a hand-written one, and every element keeps the location it came from.
The document's schema stage must have passed: overlays are then mappings of known sections.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

from mmm_toolkit.errors import Problem, Severity
from mmm_toolkit.spec.loader import Document, NodePath
from mmm_toolkit.spec.model import OVERLAY_COLLECTIONS

LINK = " <- "
_LINK_COLLECTIONS: tuple[tuple[str, ...], ...] = (
    ("perception", "reasoning"),
    ("cognition", "linkages"),
)


def split_link(element_id: str) -> tuple[str, str] | None:
    """`target <- source` -> (target, source); None for a plain id."""
    if LINK not in element_id:
        return None
    target, _, source = element_id.partition(LINK)
    return target.strip(), source.strip()


class _Overlay:
    """Applies one variant to a deep copy of the document, collecting problems."""

    def __init__(
        self,
        document: Document,
        name: str,
        removed: set[NodePath],
        added_elsewhere: frozenset[str],
    ) -> None:
        self.document = document
        self.added_elsewhere = added_elsewhere
        self.data: dict[str, Any] = document.data
        self.name = name
        self.origin: NodePath = ("variants", name)
        self.problems: list[Problem] = []
        #: (collection..., key) of every element removed so far, by this or an earlier overlay
        self.removed = removed

    # -- helpers -------------------------------------------------------------------------

    def _problem(self, path: NodePath, message: str, fix: str) -> None:
        self.problems.append(
            Problem(Severity.ERROR, "variant", self.document.locate(path), message, fix, path)
        )

    def _collection(self, path: tuple[str, ...], create: bool = False) -> dict[str, Any] | None:
        node: Any = self.data
        for part in path:
            if not isinstance(node, dict):
                return None
            if part not in node:
                if not create:
                    return None
                node[part] = {}
            node = node[part]
        return node if isinstance(node, dict) else None

    def _move_locations(self, src: NodePath, dst: NodePath) -> None:
        locations = self.document.locations
        for key in [k for k in locations if k[: len(dst)] == dst]:
            del locations[key]
        for key, location in list(locations.items()):
            if key[: len(src)] == src:
                locations[dst + key[len(src) :]] = location

    # -- remove --------------------------------------------------------------------------

    def remove(self, element_id: str, where: NodePath) -> None:
        # An element that another variant adds may be removed by this one, composed after it.
        if not self._remove_element(element_id) and element_id not in self.added_elsewhere:
            self._problem(
                where,
                f"variant '{self.name}' removes '{element_id}', which the model does not have "
                "(at this point of the variant list)",
                "check the id, or the order of --variant options",
            )

    def _remove_element(self, element_id: str) -> bool:
        link = split_link(element_id)
        if link is not None:
            found = False
            for path in _LINK_COLLECTIONS:
                found |= self._pop(path, element_id)
            target, source = link
            terms = self._intention_terms(target)
            if terms is not None and source in terms:
                del terms[source]
                found = True
            return found
        found = self._pop(("variables",), element_id)
        self._cascade(element_id)
        return found

    def _pop(self, path: tuple[str, ...], key: str) -> bool:
        collection = self._collection(path)
        if collection is None or key not in collection:
            return False
        self._delete(path, collection, key)
        return True

    def _delete(self, path: tuple[str, ...], collection: dict[str, Any], key: str) -> None:
        del collection[key]
        self.removed.add((*path, key))

    def _intention_terms(self, intention_id: str) -> dict[str, Any] | None:
        intentions = self._collection(("decision", "intentions")) or {}
        entry = intentions.get(intention_id)
        terms = entry.get("terms") if isinstance(entry, dict) else None
        return terms if isinstance(terms, dict) else None

    def _cascade(self, variable_id: str) -> None:
        """Remove what only made sense with the variable: its links, intentions and actions."""
        for path in _LINK_COLLECTIONS:
            collection = self._collection(path) or {}
            for key in [k for k in collection if variable_id in (split_link(str(k)) or ())]:
                self._delete(path, collection, key)
        keyed_by_variable: tuple[tuple[str, ...], ...] = (
            ("cognition", "self_weights"),
            ("control", "candidates"),
            ("control", "objective", "terms"),
        )
        for path in keyed_by_variable:
            self._pop(path, variable_id)
        intentions = self._collection(("decision", "intentions")) or {}
        self._pop(("decision", "intentions"), variable_id)
        for intention_id in list(intentions):
            terms = self._intention_terms(intention_id)
            if terms is not None and variable_id in terms:
                del terms[variable_id]
                if not terms:
                    self._delete(("decision", "intentions"), intentions, intention_id)
                    self._pop(("variables",), intention_id)
        actions = self._collection(("decision", "actions")) or {}
        self._pop(("decision", "actions"), variable_id)
        for action_id, intention_id in list(actions.items()):
            # Overlays are not validated yet: a value that is not an id (even an unhashable
            # list) is left for the schema stage to report.
            if isinstance(intention_id, str) and intention_id not in intentions:
                self._delete(("decision", "actions"), actions, action_id)
                self._pop(("variables",), action_id)
        self._drop_constraints(actions)

    def _drop_constraints(self, actions: dict[str, Any]) -> None:
        control = self.data.get("control")
        if isinstance(control, dict) and isinstance(control.get("constraints"), list):
            control["constraints"] = [
                c
                for c in control["constraints"]
                if not isinstance(c, dict)
                or not isinstance(c.get("action"), str)
                or c["action"] in actions
            ]

    # -- add / replace -------------------------------------------------------------------

    def merge(self, overlay: dict[str, Any], mode: str) -> None:
        for section, value in overlay.items():
            self._merge_at((str(section),), value, mode)

    def _merge_at(self, path: tuple[str, ...], value: Any, mode: str) -> None:
        where = (*self.origin, mode, *path)
        if path in OVERLAY_COLLECTIONS:
            self._merge_collection(path, value, mode, where)
        elif isinstance(value, dict) and any(c[: len(path)] == path for c in OVERLAY_COLLECTIONS):
            for key, sub in value.items():
                self._merge_at((*path, str(key)), sub, mode)
        elif mode == "replace":
            parent = self._collection(path[:-1], create=True)
            if parent is not None:
                parent[path[-1]] = copy.deepcopy(value)
                self._move_locations(where, path)
        else:
            self._problem(
                where,
                f"'add' takes elements of a collection; '{'.'.join(path)}' is a setting",
                "put settings under 'replace'",
            )

    def _merge_collection(
        self, path: tuple[str, ...], value: dict[str, Any], mode: str, where: NodePath
    ) -> None:
        target = self._collection(path, create=(mode == "add"))
        kind = OVERLAY_COLLECTIONS[path]
        for key, entry in value.items():
            present = target is not None and key in target
            if mode == "add" and present:
                self._problem(
                    (*where, key),
                    f"variant '{self.name}' adds {kind} '{key}', which is already there",
                    "use 'replace' to change an existing element",
                )
            elif target is not None and (mode == "add" or present):
                target[key] = copy.deepcopy(entry)
                self._move_locations((*where, key), (*path, key))
            elif (*path, key) not in self.removed and key not in self.added_elsewhere:
                self._problem(
                    (*where, key),
                    f"variant '{self.name}' replaces {kind} '{key}', which the model does not have",
                    "use 'add' for a new element, or correct the id",
                )
            # Else skipped: an earlier overlay removed the element, so there is none to replace.


def _iter_remove(variant: Any) -> Iterator[tuple[int, Any]]:
    removals = variant.get("remove", []) if isinstance(variant, dict) else []
    yield from enumerate(removals if isinstance(removals, list) else [])


def added_elements(document: Document, names: Iterable[str]) -> frozenset[str]:
    """Ids of the elements that the named variants add, in every keyed collection."""
    variants = document.data.get("variants")
    ids: set[str] = set()
    for name in names:
        variant = variants.get(name) if isinstance(variants, dict) else None
        for path in OVERLAY_COLLECTIONS:
            node = variant.get("add") if isinstance(variant, dict) else None
            for part in path:
                node = node.get(part) if isinstance(node, dict) else None
            ids.update(str(key) for key in node or ())
    return frozenset(ids)


def apply_variants(
    document: Document, names: Sequence[str], added_elsewhere: frozenset[str] = frozenset()
) -> tuple[Document, list[Problem]]:
    """The document with the named variants applied in order, and the problems found.

    added_elsewhere: ids that other variants add, so that removing one is not an error when a
    variant is checked on its own.
    """
    merged = Document(
        document.source,
        copy.deepcopy(document.data),
        dict(document.locations),
        list(document.duplicate_keys),
    )
    variants = merged.data.get("variants")
    variants = variants if isinstance(variants, dict) else {}
    problems: list[Problem] = []
    removed: set[NodePath] = set()
    for name in names:
        if name not in variants:
            # A hint that names no variant when there is none to use.
            known = (
                f"use one of: {', '.join(variants)}"
                if variants
                else "the model has no variants: drop the --variant option"
            )
            problems.append(
                Problem(
                    Severity.ERROR,
                    "unknown-variant",
                    # The option has no place in the file; point at the variants it offers.
                    document.locate(("variants",)),
                    f"the model has no variant '{name}'",
                    known,
                )
            )
            continue
        overlay = _Overlay(merged, name, removed, added_elsewhere)
        variant = variants[name]
        for index, element_id in _iter_remove(variant):
            overlay.remove(str(element_id), ("variants", name, "remove", index))
        for mode in ("add", "replace"):
            if isinstance(variant, dict) and mode in variant:
                overlay.merge(variant[mode], mode)
        problems.extend(overlay.problems)
    return merged, problems
