"""The JSON Schema under strict validators, and what an editor offers from it.

Strictness (the rules of ajv's strict mode, checked here in Python): every keyword is a
Draft 2020-12 keyword, every `required` name is a declared property, every `$ref` resolves.
ajv 8 itself runs when `make ajv` installed it (node is then needed; nothing is downloaded here).
"""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import REPO_ROOT, TINY_MODEL

from mmm_toolkit.spec.json_schema import SCHEMA_PATH, model_json_schema

jsonschema = pytest.importorskip("jsonschema")

#: The keywords of the Draft 2020-12 vocabularies (core, applicator, unevaluated, validation,
#: meta-data, format-annotation, content), as listed in its meta-schemas.
KEYWORDS = {
    *("$schema", "$id", "$ref", "$anchor", "$dynamicRef", "$dynamicAnchor", "$defs"),
    *("$comment", "$vocabulary"),
    *("allOf", "anyOf", "oneOf", "not", "if", "then", "else", "dependentSchemas"),
    *("prefixItems", "items", "contains", "properties", "patternProperties"),
    *("additionalProperties", "propertyNames", "unevaluatedItems", "unevaluatedProperties"),
    *("type", "const", "enum", "multipleOf", "maximum", "exclusiveMaximum", "minimum"),
    *("exclusiveMinimum", "maxLength", "minLength", "pattern", "maxItems", "minItems"),
    *("uniqueItems", "maxContains", "minContains", "maxProperties", "minProperties"),
    *("required", "dependentRequired"),
    *("title", "description", "default", "deprecated", "readOnly", "writeOnly", "examples"),
    *("format", "contentEncoding", "contentMediaType", "contentSchema"),
}
_SCHEMA_MAPS = ("properties", "patternProperties", "$defs", "dependentSchemas")
_SCHEMA_LISTS = ("allOf", "anyOf", "oneOf", "prefixItems")
_VALUES = ("const", "enum", "default", "examples")


def _schemas(node: Any, where: str = "#") -> Iterator[tuple[str, dict[str, Any]]]:
    """Every (sub)schema object with its JSON pointer; values (const, default) not entered."""
    if not isinstance(node, dict):
        return
    yield where, node
    for key, value in node.items():
        if key in _VALUES:
            continue
        if key in _SCHEMA_MAPS:
            for name, sub in value.items():
                yield from _schemas(sub, f"{where}/{key}/{name}")
        elif key in _SCHEMA_LISTS:
            for index, sub in enumerate(value):
                yield from _schemas(sub, f"{where}/{key}/{index}")
        elif isinstance(value, dict):
            yield from _schemas(value, f"{where}/{key}")


def _outside_if(schema: dict[str, Any]) -> Iterator[tuple[str, dict[str, Any]]]:
    """The schemas that describe data (an `if` only tests a tag)."""
    return ((where, node) for where, node in _schemas(schema) if "/if" not in where)


def test_schema_is_a_valid_draft_2020_12_schema() -> None:
    jsonschema.Draft202012Validator.check_schema(model_json_schema())


def test_only_standard_keywords() -> None:
    unknown = {
        f"{where}: {key}"
        for where, node in _schemas(model_json_schema())
        for key in node
        if key not in KEYWORDS
    }
    assert unknown == set()


def test_required_names_are_declared_properties() -> None:
    undeclared = [
        f"{where}: {name}"
        for where, node in _schemas(model_json_schema())
        for name in node.get("required", [])
        if name not in node.get("properties", {})
    ]
    assert undeclared == []


def test_every_reference_resolves() -> None:
    schema = model_json_schema()
    refs = {node["$ref"] for _, node in _schemas(schema) if "$ref" in node}
    assert refs and all(ref.removeprefix("#/$defs/") in schema["$defs"] for ref in refs)


def test_every_property_has_a_description() -> None:
    bare = [
        f"{where}/{name}"
        for where, node in _outside_if(model_json_schema())
        for name, sub in node.get("properties", {}).items()
        if not sub.get("description")
    ]
    assert bare == []


def test_every_enum_value_is_described() -> None:
    """An enum's description (or its property's) names each of its values."""
    schema = model_json_schema()
    undescribed = []
    for where, node in _outside_if(schema):
        for name, sub in node.get("properties", {}).items():
            target = schema["$defs"][sub["$ref"].removeprefix("#/$defs/")] if "$ref" in sub else sub
            text = f"{sub.get('description', '')} {target.get('description', '')}"
            values = target.get("enum", [])
            undescribed += [f"{where}/{name}: {v}" for v in values if f"`{v}`" not in text]
    assert undescribed == []


def test_no_null_defaults() -> None:
    assert '"default": null' not in json.dumps(model_json_schema())


def _errors(data: object) -> list[str]:
    validator = jsonschema.Draft202012Validator(model_json_schema())
    return [error.message for error in validator.iter_errors(data)]


def _tiny() -> dict[str, Any]:
    return copy.deepcopy(yaml.safe_load(TINY_MODEL))


def test_reasoning_families_are_an_enum_of_three() -> None:
    data = _tiny()
    data["perception"]["reasoning"]["rpk.x <- input.x"]["family"] = "cubic"
    [message] = _errors(data)
    assert all(family in message for family in ("affine", "exponential", "boolean"))


def test_a_family_still_decides_its_fields() -> None:
    data = _tiny()
    term = data["perception"]["reasoning"]["rpk.x <- input.x"]
    term["decay"] = 1
    assert _errors(data)
    term.update(family="exponential", amplitude=1)
    del term["slope"]
    assert _errors(data) == []


def _set(data: dict[str, Any], path: tuple[str, ...], value: object) -> dict[str, Any]:
    node = data
    for part in path[:-1]:
        node = node.setdefault(part, {})
    node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("cognition", "default_bounds", "beleif"), [0, 1]),
        (("cognition", "self_weights", "goals"), 0.5),
        (("cognition", "self_weights", "pk.x"), 0.5),
        (("control", "candidates", "x"), [0, 1]),
        (("cognition", "linkages", "goal.g<-emotion.e"), 0.5),
        (("cognition", "linkages", "goal.g <- emotion"), 0.5),
        (("perception", "reasoning", "pk.x <- input.x"), {"family": "affine", "slope": 1}),
        (("variables", "Goal.g"), {"concept": "a goal"}),
    ],
)
def test_keys_are_checked(path: tuple[str, ...], value: object) -> None:
    assert _errors(_set(_tiny(), path, value))


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("cognition", "default_bounds", "belief"), [0, 1]),
        (("cognition", "self_weights", "goal.g"), 0.5),
        (("control", "candidates", "input.x"), [0, 1]),
        (("cognition", "linkages", "goal.g <- constant.c"), 0.5),
    ],
)
def test_good_keys_pass(path: tuple[str, ...], value: object) -> None:
    assert _errors(_set(_tiny(), path, value)) == []


@pytest.mark.parametrize(
    ("overlay", "good"),
    [
        ({"add": {"cognitoin": {"linkages": {"goal.g <- belief.x": 0.5}}}}, False),
        ({"replace": {"cognition": {"self_weights": {"goal": "high"}}}}, False),
        ({"replace": {"variables": {"goal.g": {"concept": "g", "colour": "red"}}}}, False),
        ({"add": {"cognition": {"linkages": {"goal.g <- belief.x": 0.5}}}}, True),
        ({"replace": {"cognition": {"iterations_per_step": 3}}}, True),
    ],
)
def test_overlays_are_typed_as_the_sections_they_overlay(
    overlay: dict[str, Any], good: bool
) -> None:
    data = _tiny()
    data["variants"] = {"v": overlay}
    assert (_errors(data) == []) is good


def _ajv() -> Path:
    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    ajv = REPO_ROOT / ".tools" / "node" / "node_modules" / ".bin" / "ajv"
    if not ajv.exists():
        pytest.skip("ajv is not installed: run `make ajv`")
    return ajv


def test_ajv_strict_mode_compiles_the_schema_and_accepts_the_shipped_model(
    shipped_model: Path,
) -> None:
    schema = str(REPO_ROOT / SCHEMA_PATH)
    strict = ["--spec=draft2020", "--strict=true", "-s", schema]
    for command in (["compile", *strict], ["validate", *strict, "-d", str(shipped_model)]):
        done = subprocess.run([_ajv(), *command], capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stdout + done.stderr
