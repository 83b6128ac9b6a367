"""The JSON Schema of model files: committed copy up to date, input forms accepted."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import TINY_MODEL

from mmm_toolkit.spec.json_schema import SCHEMA_DIALECT, SCHEMA_PATH, model_json_schema, schema_text


def test_committed_schema_is_up_to_date(repo_root: Path) -> None:
    committed = (repo_root / SCHEMA_PATH).read_text(encoding="utf-8")
    assert committed == schema_text(), "stale schema: run `make schema` and commit the result"


def test_schema_header() -> None:
    schema = model_json_schema()
    assert schema["$schema"] == SCHEMA_DIALECT
    assert schema["$id"].startswith("urn:mmm-toolkit:")
    assert schema["title"] and schema["description"]
    assert schema["additionalProperties"] is False


def test_shipped_model_points_at_the_schema(shipped_model: Path) -> None:
    first = shipped_model.read_text(encoding="utf-8").splitlines()[0]
    assert first == "# yaml-language-server: $schema=../schemas/mmm-model.schema.json"


def _validator() -> Any:
    jsonschema = pytest.importorskip("jsonschema")
    schema = model_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _errors(data: object) -> list[str]:
    return [error.message for error in _validator().iter_errors(data)]


def test_shipped_model_validates_against_the_schema(shipped_model: Path) -> None:
    assert _errors(yaml.safe_load(shipped_model.read_text(encoding="utf-8"))) == []


SHORTHANDS: list[object] = [0.5, 1, -2, "estimate", {"bounds": [-1, 1], "initial": 0}]


@pytest.mark.parametrize("linkage", [*SHORTHANDS, {"schedule": "sign"}])
def test_linkage_shorthands_are_accepted_by_the_schema(linkage: object) -> None:
    data = yaml.safe_load(TINY_MODEL)
    data["cognition"]["linkages"]["goal.g <- emotion.e"] = linkage
    assert _errors(data) == []


@pytest.mark.parametrize("parameter", SHORTHANDS)
def test_parameter_shorthands_are_accepted_by_the_schema(parameter: object) -> None:
    data = yaml.safe_load(TINY_MODEL)
    data["perception"]["reasoning"]["rpk.x <- input.x"]["slope"] = parameter
    data["cognition"]["self_weights"]["goal"] = parameter
    data["decision"]["intentions"]["intention.g"]["threshold"] = parameter
    assert _errors(data) == []


@pytest.mark.parametrize(
    ("where", "value"),
    [
        (("cognition", "linkages", "goal.g <- emotion.e"), "estimated"),
        (("cognition", "linkages", "goal.g <- emotion.e"), {"schedule": "signs"}),
        (("cognition", "linkages", "goal.g <- emotion.e"), {"weight": 1}),
        (("perception", "reasoning", "rpk.x <- input.x"), {"family": "cubic", "slope": 1}),
        (("model", "colour"), "blue"),
    ],
)
def test_schema_rejects_what_the_spec_rejects(where: tuple[str, ...], value: object) -> None:
    data = yaml.safe_load(TINY_MODEL)
    node = data
    for part in where[:-1]:
        node = node[part]
    node[where[-1]] = value
    assert _errors(data)


def test_schema_text_is_sorted_and_ends_with_a_newline() -> None:
    text = schema_text()
    assert text.endswith("}\n")
    assert json.loads(text) == model_json_schema()
    assert list(json.loads(text)) == sorted(json.loads(text))
