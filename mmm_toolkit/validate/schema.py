"""Stage 1 of validation: the document against the pydantic schema, with located problems.

When an element of a keyed collection (a variable, a linkage, ...) breaks the schema, it is set
aside and the rest is validated again, so that stage 2 can still check everything else.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError
from pydantic_core import ErrorDetails

from mmm_toolkit.errors import Problem, Severity
from mmm_toolkit.spec.loader import Document, NodePath
from mmm_toolkit.spec.model import OVERLAY_COLLECTIONS, ModelSpec

_MAX_ROUNDS = 50


@dataclass
class SchemaResult:
    spec: ModelSpec | None
    problems: list[Problem]
    #: ids of collection elements set aside because they broke the schema
    invalid_ids: set[str] = field(default_factory=set)


def _data_path(data: Any, loc: tuple[int | str, ...]) -> NodePath:
    """The part of a pydantic `loc` that names real nodes (union tags and validators dropped)."""
    path: list[str | int] = []
    node = data
    for index, part in enumerate(loc):
        last = index == len(loc) - 1
        in_list = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if (isinstance(node, dict) and part in node) or in_list:
            path.append(part)
            node = node[part]
        elif last and isinstance(node, dict):
            path.append(part)
    return tuple(path)


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _message(error: ErrorDetails, path: NodePath) -> tuple[str, str]:
    kind = error["type"]
    name = str(path[-1]) if path else "document"
    if kind == "extra_forbidden":
        return f"unknown field '{name}'", "remove it or check its spelling against the schema"
    if kind == "missing":
        return f"missing required field '{name}'", f"add '{name}'"
    if kind == "union_tag_invalid":
        expected = error.get("ctx", {}).get("expected_tags", "")
        return (
            f"'{name}' has an unknown family {_describe(error.get('input'))}",
            f"use one of {expected}",
        )
    if kind == "union_tag_not_found":
        return f"'{name}' needs a 'family'", "add family: affine | exponential | boolean"
    text = error["msg"][0].lower() + error["msg"][1:]
    return f"'{name}': {text} (got {_describe(error.get('input'))})", "correct the value"


def _collection_entry(path: NodePath) -> tuple[tuple[str, ...], str] | None:
    """The keyed collection and element id that `path` lies in, if any (deepest first)."""
    for length in range(len(path) - 1, 0, -1):
        prefix = tuple(str(p) for p in path[:length])
        if prefix in OVERLAY_COLLECTIONS:
            return prefix, str(path[length])
    return None


def _set_aside(data: dict[str, Any], path: NodePath) -> str | None:
    entry = _collection_entry(path)
    if entry is None:
        return None
    collection_path, key = entry
    node: Any = data
    for part in collection_path:
        node = node.get(part) if isinstance(node, dict) else None
    if isinstance(node, dict) and key in node:
        del node[key]
        return key
    return None


def validate_schema(document: Document) -> SchemaResult:
    """Validate against ModelSpec, setting aside broken elements until the rest validates."""
    data = copy.deepcopy(document.data)
    problems: list[Problem] = []
    invalid: set[str] = set()
    for _ in range(_MAX_ROUNDS):
        try:
            return SchemaResult(ModelSpec.model_validate(data), problems, invalid)
        except ValidationError as exc:
            progressed = False
            for error in exc.errors():
                path = _data_path(data, error["loc"])
                message, fix = _message(error, path)
                problems.append(
                    Problem(Severity.ERROR, "schema", document.locate(path), message, fix, path)
                )
            for error in exc.errors():
                key = _set_aside(data, _data_path(data, error["loc"]))
                if key is not None:
                    invalid.add(key)
                    progressed = True
            if not progressed:
                break
    return SchemaResult(None, _unique(problems), invalid)


def _unique(problems: list[Problem]) -> list[Problem]:
    seen: set[tuple[str, str]] = set()
    result = []
    for problem in problems:
        key = (str(problem.location), problem.message)
        if key not in seen:
            seen.add(key)
            result.append(problem)
    return result
