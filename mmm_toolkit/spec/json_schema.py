"""The JSON Schema of a model file, for editors (yaml-language-server) and other tools.

It describes the input form users write, shorthands included (a bare number for a fixed
parameter, `estimate`, `schedule: sign`); the semantic checks of stage 2 are not in it.
"""

from __future__ import annotations

import json
from typing import Any

from mmm_toolkit.spec.model import FORMAT_VERSION, ModelSpec

SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
SCHEMA_ID = f"urn:mmm-toolkit:schema:mmm-model:{FORMAT_VERSION}"
SCHEMA_PATH = "schemas/mmm-model.schema.json"


def model_json_schema() -> dict[str, Any]:
    """The JSON Schema of ModelSpec with `$schema`, `$id`, title and description."""
    schema = ModelSpec.model_json_schema(mode="validation")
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


def schema_text() -> str:
    """The schema as committed: indented, keys sorted, with a trailing newline."""
    return json.dumps(model_json_schema(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"
