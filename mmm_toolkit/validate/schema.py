"""Stage 1 of validation: the document against the pydantic schema, with located problems.

When an element of a keyed collection (a variable, a linkage, ...) or a variant breaks the
schema, it is set aside and the rest is validated again, so that stage 2 can still check
everything else.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError
from pydantic_core import ErrorDetails

from mmm_toolkit.errors import Problem, Severity, describe, suggestion
from mmm_toolkit.spec.loader import Document, NodePath
from mmm_toolkit.spec.model import OVERLAY_COLLECTIONS, DefaultBounds, ModelSpec

_MAX_ROUNDS = 50
_VARIANTS = ("variants",)
#: What a broken element can be set aside from: the keyed collections, and the variants.
_SET_ASIDE = (*OVERLAY_COLLECTIONS, _VARIANTS)


@dataclass
class SchemaResult:
    spec: ModelSpec | None
    problems: list[Problem]
    #: ids of collection elements set aside because they broke the schema
    invalid_ids: set[str] = field(default_factory=set)
    #: names of the variants set aside because their overlays broke the schema
    invalid_variants: set[str] = field(default_factory=set)


#: The last part of a pydantic `loc` for an error in a mapping key rather than its value.
_KEY_MARKER = "[key]"


def _key_form(key: Any) -> str | int:
    """A key as the loader names it in locations: str and int kept, anything else str()."""
    return key if isinstance(key, str | int) else str(key)


def _child(node: Any, part: str | int) -> tuple[bool, Any]:
    """Whether `part` of a pydantic loc names a child of `node`, and its key as parsed.

    pydantic writes a key that is not a string (YAML `1.5:`, `null:`, a date) as its repr.
    """
    if isinstance(node, list):
        return isinstance(part, int) and 0 <= part < len(node), part
    if isinstance(node, dict):
        if part in node:
            return True, part
        for key in node:
            if not isinstance(key, str) and part in (repr(key), str(key)):
                return True, key
    return False, None


def _resolve(data: Any, path: NodePath) -> Any:
    node = data
    for part in path:
        found, key = _child(node, part)
        if not found:
            return None
        node = node[key]
    return node


def _data_path(data: Any, loc: tuple[int | str, ...]) -> NodePath:
    """The part of a pydantic `loc` that names real nodes (union tags and validators dropped)."""
    path: list[str | int] = []
    node = data
    for index, part in enumerate(loc):
        found, key = _child(node, part)
        if found:
            path.append(_key_form(key))
            node = node[key]
        elif index == len(loc) - 1 and isinstance(node, dict) and part != _KEY_MARKER:
            path.append(part)
    return tuple(path)


def _error_path(data: Any, error: ErrorDetails) -> NodePath:
    """The node to report: for an unknown union tag, the tag field itself (e.g. `family`)."""
    path = _data_path(data, error["loc"])
    if error["type"] == "union_tag_invalid":
        field_name = str(error.get("ctx", {}).get("discriminator", "")).strip("'")
        node = _resolve(data, path)
        if isinstance(node, dict) and field_name in node:
            return (*path, field_name)
    return path


def _yaml_text(value: Any) -> str:
    """A scalar as YAML spells it (null, true), so a message shows what the user wrote."""
    if value is None or isinstance(value, bool):
        return {None: "null", True: "true", False: "false"}[value]
    if isinstance(value, float) and not math.isfinite(value):
        return {"nan": ".nan", "inf": ".inf", "-inf": "-.inf"}[str(value)]
    return str(value)


def _message(error: ErrorDetails, path: NodePath) -> tuple[str, str]:
    kind = error["type"]
    name = str(path[-1]) if path else "document"
    if kind == "invalid_key" or error["loc"][-1:] == (_KEY_MARKER,):
        return (
            f"the key '{_yaml_text(error.get('input'))}' is not a string",
            "write ids as text; quote a key that YAML reads as a number, date, boolean or null",
        )
    if kind == "extra_forbidden" and path[-2:-1] == ("default_bounds",):
        kinds = ", ".join(DefaultBounds.model_fields)
        return (
            f"unknown kind '{name}' in default_bounds",
            f"key default bounds by the kind of the linkages' target: {kinds}"
            f"{suggestion(name, DefaultBounds.model_fields)}",
        )
    if kind == "extra_forbidden":
        return f"unknown field '{name}'", "remove it or check its spelling against the schema"
    if kind == "missing":
        return f"missing required field '{name}'", f"add '{name}'"
    if kind == "union_tag_invalid":
        context = error.get("ctx", {})
        # The path ends at the tag field (see _error_path); name the element that has it.
        owner = str(path[-2]) if len(path) > 1 else name
        return (
            f"'{owner}' has an unknown {name} {describe(context.get('tag'))}",
            f"use one of {context.get('expected_tags', '')}",
        )
    if kind == "finite_number":
        return (
            f"'{name}' must be a finite number, not {_yaml_text(error.get('input'))}",
            "write a finite number: .nan and .inf (and numbers beyond 1.7e+308) have no "
            "place in a model",
        )
    if kind == "union_tag_not_found":
        return f"'{name}' needs a 'family'", "add 'family: affine' (or exponential, or boolean)"
    text = error["msg"][0].lower() + error["msg"][1:]
    return f"'{name}': {text} (got {describe(error.get('input'))})", "correct the value"


def _collection_entry(path: NodePath) -> tuple[tuple[str, ...], str | int] | None:
    """The keyed collection and element key that `path` lies in, if any (deepest first)."""
    for length in range(len(path) - 1, 0, -1):
        prefix = tuple(str(p) for p in path[:length])
        if prefix in _SET_ASIDE:
            return prefix, path[length]
    return None


def _set_aside(data: dict[str, Any], path: NodePath) -> tuple[tuple[str, ...], str] | None:
    """Remove the element that `path` lies in; its collection and key, or None."""
    entry = _collection_entry(path)
    if entry is None:
        return None
    collection_path, part = entry
    node = _resolve(data, collection_path)
    found, key = _child(node, part)
    # The key as parsed (1.5, not '1.5'), so that a key of the wrong type is found too.
    if isinstance(node, dict) and found:
        del node[key]
        return collection_path, str(part)
    return None


def validate_schema(document: Document) -> SchemaResult:
    """Validate against ModelSpec, setting aside broken elements until the rest validates."""
    data = copy.deepcopy(document.data)
    problems: list[Problem] = []
    invalid: set[str] = set()
    variants: set[str] = set()
    for _ in range(_MAX_ROUNDS):
        try:
            return SchemaResult(ModelSpec.model_validate(data), problems, invalid, variants)
        except ValidationError as exc:
            progressed = False
            for error in exc.errors():
                path = _error_path(data, error)
                message, fix = _message(error, path)
                problems.append(
                    Problem(Severity.ERROR, "schema", document.locate(path), message, fix, path)
                )
            for error in exc.errors():
                aside = _set_aside(data, _data_path(data, error["loc"]))
                if aside is not None:
                    collection, key = aside
                    (variants if collection == _VARIANTS else invalid).add(key)
                    progressed = True
            if not progressed:
                break
    return SchemaResult(None, _unique(problems), invalid, variants)


def _unique(problems: list[Problem]) -> list[Problem]:
    seen: set[tuple[str, str]] = set()
    result = []
    for problem in problems:
        key = (str(problem.location), problem.message)
        if key not in seen:
            seen.add(key)
            result.append(problem)
    return result
