"""The JSON Schema of a model file, for editors (yaml-language-server) and other tools.

It describes the input form users write, shorthands included (a bare number for a fixed
parameter, `estimate`, `schedule: sign`); the semantic checks of stage 2 are not in it. It is
plain Draft 2020-12, so that strict validators (ajv strict mode) compile it.
"""

from __future__ import annotations

import json
from typing import Any

from mmm_toolkit.spec.model import FORMAT_VERSION, ModelSpec

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
SCHEMA_ID = f"urn:mmm-toolkit:schema:mmm-model:{FORMAT_VERSION}"
SCHEMA_PATH = "schemas/mmm-model.schema.json"
_DEFS = "#/$defs/"


def model_json_schema() -> dict[str, Any]:
    """The JSON Schema of ModelSpec with `$schema`, `$id`, title and description."""
    schema = ModelSpec.model_json_schema(mode="validation")
    schema = _standard(schema, schema["$defs"])
    schema["$schema"] = SCHEMA_DIALECT
    schema["$id"] = SCHEMA_ID
    schema["title"] = "MMM model file"
    schema["description"] = (
        f"A Mathematical Model of Mind (format version {FORMAT_VERSION}) for mmm-toolkit: "
        "variables, perception, cognition, decision making, control, identification and "
        "variants. `mmm validate` checks what a schema cannot (ids, module order, bounds, ...); "
        "see docs/model-format.md."
    )
    return schema


def _standard(node: dict[str, Any], definitions: dict[str, Any]) -> dict[str, Any]:
    """pydantic's output as standard JSON Schema: tagged unions as if/then, no null defaults.

    A `default: null` only says "absent", which an editor would offer as a value to insert.
    """
    if "discriminator" in node:
        return _tagged_union(node, definitions)
    return {
        key: _standard_value(value, definitions)
        for key, value in node.items()
        if not (key == "default" and value is None)
    }


def _standard_value(value: Any, definitions: dict[str, Any]) -> Any:
    if isinstance(value, dict):
        return _standard(value, definitions)
    if isinstance(value, list):
        return [_standard_value(item, definitions) for item in value]
    return value


def _tagged_union(node: dict[str, Any], definitions: dict[str, Any]) -> dict[str, Any]:
    """`discriminator` (an OpenAPI keyword) as an enum of the tags and one if/then per tag.

    The tag's description lists what each tag means (the description of its schema).
    """
    tag = node["discriminator"]["propertyName"]
    mapping: dict[str, str] = node["discriminator"]["mapping"]
    meanings = [
        f"- `{value}`: {definitions[ref.removeprefix(_DEFS)].get('description', '')}"
        for value, ref in mapping.items()
    ]
    common = definitions[next(iter(mapping.values())).removeprefix(_DEFS)]["properties"][tag]
    union = {key: value for key, value in node.items() if key not in ("discriminator", "oneOf")}
    return {
        **union,
        "type": "object",
        "required": [tag],
        "properties": {
            tag: {
                "enum": list(mapping),
                "description": "\n".join([common.get("description", ""), *meanings]).strip(),
            }
        },
        "allOf": [
            {
                "if": {"properties": {tag: {"const": value}}, "required": [tag]},
                "then": {"$ref": ref},
            }
            for value, ref in mapping.items()
        ],
    }


def schema_text() -> str:
    """The schema as committed: indented, keys sorted, with a trailing newline."""
    return json.dumps(model_json_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"
