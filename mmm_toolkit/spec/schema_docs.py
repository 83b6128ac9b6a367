"""The model-file reference in Markdown, generated from the JSON Schema (`mmm schema --markdown`).

One section per object or enumeration of the schema, in the order a reader meets them from
the top of a model file; each field with its type, default and description, each type linked
to its section. Generated, so it follows the schema: `make docs` rewrites it.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

from mmm_toolkit.spec.json_schema import model_json_schema

_DEFS = "#/$defs/"
_ROOT = "Model file"
#: Keys of a number's bounds and how the reference writes them.
_BOUNDS = (
    ("minimum", ">= {}"),
    ("exclusiveMinimum", "> {}"),
    ("maximum", "<= {}"),
    ("exclusiveMaximum", "< {}"),
)


def _anchor(name: str) -> str:
    return f"#{name.lower().replace(' ', '-')}"


def _link(ref: str) -> str:
    name = ref.removeprefix(_DEFS)
    return f"[{name}]({_anchor(name)})"


def _literal(value: Any) -> str:
    return f"`{json.dumps(value, ensure_ascii=False)}`"


def _bounds(node: dict[str, Any]) -> str:
    parts = [text.format(node[key]) for key, text in _BOUNDS if key in node]
    if "pattern" in node:
        parts.append(f"matching `{node['pattern']}`")
    return f" ({', '.join(parts)})" if parts else ""


def _keys(node: dict[str, Any]) -> str:
    """What the keys of a mapping may be."""
    names = node.get("propertyNames", {})
    if "enum" in names:
        return ", ".join(f"`{name}`" for name in names["enum"])
    if "pattern" in names:
        return f"keys matching `{names['pattern']}`"
    return "names"


def _tagged(node: dict[str, Any]) -> str:
    """A union chosen by a tag field: `family: affine` selects AffineTerm, and so on."""
    [tag] = node["required"]
    choices = [
        f"{_link(branch['then']['$ref'])} (`{tag}: {branch['if']['properties'][tag]['const']}`)"
        for branch in node["allOf"]
    ]
    return " or ".join(choices)


def type_text(node: dict[str, Any], nullable: bool = False) -> str:
    """A schema node as one line of Markdown: `[number, number]`, `map of ... to ...`, ..."""
    if "$ref" in node:
        return _link(node["$ref"])
    if "const" in node:
        return _literal(node["const"])
    if "enum" in node:
        return " or ".join(_literal(value) for value in node["enum"])
    if "allOf" in node:
        return _tagged(node)
    for union in ("anyOf", "oneOf"):
        if union in node:
            options = [o for o in node[union] if nullable or o.get("type") != "null"]
            return " or ".join(type_text(option, nullable) for option in options)
    kind = node.get("type", "any")
    if kind == "array" and "prefixItems" in node:
        return "[" + ", ".join(type_text(item, True) for item in node["prefixItems"]) + "]"
    if kind == "array":
        return f"list of {type_text(node.get('items', {}))}"
    if kind == "object" and "additionalProperties" in node:
        return f"map of {_keys(node)} to {type_text(node['additionalProperties'])}"
    return f"{kind}{_bounds(node)}"


def _cell(text: str) -> str:
    """Text for one table cell: no line breaks, no bare `|`."""
    return text.replace("|", "\\|").replace("\n- ", "<br>- ").replace("\n", " ").strip()


def _default(name: str, node: dict[str, Any], required: list[str]) -> str:
    if name in required:
        return "required"
    return _literal(node["default"]) if "default" in node else ""


def _fields(node: dict[str, Any]) -> Iterator[str]:
    required: list[str] = node.get("required", [])
    yield "| field | type | default | description |"
    yield "|---|---|---|---|"
    # Required fields first, then the others in the order the schema declares them.
    names = sorted(node["properties"], key=lambda name: name not in required)
    for name in names:
        field = node["properties"][name]
        cells = (
            f"`{name}`",
            type_text(field),
            _default(name, field, required),
            field.get("description", ""),
        )
        yield "| " + " | ".join(_cell(cell) for cell in cells) + " |"


def _refs(node: Any) -> Iterator[str]:
    """The definitions `node` refers to, in the order they appear."""
    if isinstance(node, dict):
        if "$ref" in node:
            yield node["$ref"].removeprefix(_DEFS)
        for value in node.values():
            yield from _refs(value)
    elif isinstance(node, list):
        for item in node:
            yield from _refs(item)


def _reading_order(schema: dict[str, Any]) -> list[str]:
    """The definitions breadth-first from the top of the file, then any left over."""
    definitions: dict[str, Any] = schema["$defs"]
    order: list[str] = []
    queue = list(_refs(schema["properties"]))
    while queue:
        name = queue.pop(0)
        if name not in order:
            order.append(name)
            queue.extend(_refs(definitions[name]))
    return order + sorted(set(definitions) - set(order))


def _users(schema: dict[str, Any]) -> dict[str, list[str]]:
    """For each definition, the sections whose fields refer to it."""
    sections = {_ROOT: schema, **schema["$defs"]}
    users: dict[str, list[str]] = {}
    for section, node in sections.items():
        for name in dict.fromkeys(_refs(node.get("properties", {}))):
            users.setdefault(name, []).append(section)
    return users


def _section(name: str, node: dict[str, Any], users: list[str]) -> Iterator[str]:
    yield f"## {name}"
    yield ""
    if users:
        yield "Used in: " + ", ".join(f"[{user}]({_anchor(user)})" for user in users) + "."
        yield ""
    if node.get("description"):
        yield node["description"].strip()
        yield ""
    if "enum" in node:
        yield "Allowed values: " + ", ".join(_literal(value) for value in node["enum"]) + "."
        yield ""
    if "properties" in node:
        yield from _fields(node)
        yield ""


def schema_markdown(schema: dict[str, Any] | None = None) -> str:
    """The reference of every section and field of a model file, as Markdown."""
    schema = schema if schema is not None else model_json_schema()
    definitions: dict[str, Any] = schema["$defs"]
    users = _users(schema)
    lines = [
        "# Model file reference",
        "",
        "Generated from the JSON Schema of model files (`mmm schema`) by "
        "`mmm schema --markdown`: do not edit, run `make docs`. Every section and field, its "
        "type, default and meaning; `mmm validate` also checks what a schema cannot (ids, "
        "module order, bounds), see [the model format](../model-format.md) and "
        "[common errors](../errors.md).",
        "",
        "A type in brackets is a list of that length: `[number, number]` is `[low, high]`.",
        "",
        *_section(_ROOT, schema, []),
    ]
    for name in _reading_order(schema):
        lines.extend(_section(name, definitions[name], users.get(name, [])))
    return "\n".join(lines).rstrip() + "\n"
