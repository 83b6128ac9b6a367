"""The pydantic spec: shorthands, extra=forbid, discriminated reasoning families."""

from __future__ import annotations

from typing import Any

import pytest
import yaml
from conftest import TINY_MODEL
from pydantic import ValidationError

from mmm_toolkit.spec.model import (
    AffineTerm,
    BooleanTerm,
    ExponentialTerm,
    Linkage,
    ModelSpec,
    Parameter,
    Perception,
    Scale,
)


def _tiny() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(TINY_MODEL)
    return data


def _linkage(value: object) -> Linkage:
    data = _tiny()
    data["cognition"]["linkages"]["goal.g <- emotion.e"] = value
    return ModelSpec.model_validate(data).cognition.linkages["goal.g <- emotion.e"]


def test_tiny_model_validates() -> None:
    spec = ModelSpec.model_validate(_tiny())
    assert spec.model.name == "tiny"
    assert len(spec.variables) == 10


@pytest.mark.parametrize("number", [0, 1, -0.25, 2.5])
def test_a_bare_number_is_a_fixed_parameter(number: float) -> None:
    linkage = _linkage(number)
    assert linkage.estimate is False
    assert linkage.initial == number
    assert linkage.schedule is None


def test_estimate_is_an_estimated_parameter_with_defaults() -> None:
    linkage = _linkage("estimate")
    assert linkage.estimate is True
    assert linkage.initial is None
    assert linkage.bounds is None
    assert linkage.scale is Scale.LIN


def test_schedule_sign_is_one_breakpoint_at_zero() -> None:
    schedule = _linkage({"schedule": "sign"}).schedule
    assert schedule is not None
    assert schedule.source_breakpoints == [0.0]
    assert schedule.source_labels == ["neg", "pos"]
    assert schedule.target_breakpoints == []


def test_mapping_form_of_a_parameter() -> None:
    linkage = _linkage({"bounds": [-1, 1], "initial": 0.2, "scale": "log10", "estimate": True})
    assert linkage.bounds == (-1.0, 1.0)
    assert linkage.initial == 0.2
    assert linkage.scale is Scale.LOG10


def test_a_boolean_is_not_a_number_parameter() -> None:
    # YAML `true` must not become the fixed value 1.
    with pytest.raises(ValidationError):
        Parameter.model_validate(True)
    with pytest.raises(ValidationError):
        _linkage(True)


def test_other_strings_are_rejected() -> None:
    with pytest.raises(ValidationError):
        _linkage("estimated")


@pytest.mark.parametrize(
    "where",
    [
        (),
        ("model",),
        ("variables", "input.x"),
        ("cognition",),
        ("decision", "intentions", "intention.g"),
    ],
)
def test_unknown_fields_are_forbidden(where: tuple[str, ...]) -> None:
    data = _tiny()
    node = data
    for part in where:
        node = node[part]
    node["colour"] = "blue"
    with pytest.raises(ValidationError) as caught:
        ModelSpec.model_validate(data)
    errors = caught.value.errors()
    assert [e["type"] for e in errors] == ["extra_forbidden"]
    assert errors[0]["loc"][-1] == "colour"


def test_unknown_field_in_a_linkage_is_forbidden() -> None:
    with pytest.raises(ValidationError):
        _linkage({"schedule": "sign", "weight": 1})


def test_the_format_version_is_required_and_fixed() -> None:
    data = _tiny()
    data["mmm"] = 2
    with pytest.raises(ValidationError):
        ModelSpec.model_validate(data)
    del data["mmm"]
    with pytest.raises(ValidationError):
        ModelSpec.model_validate(data)


@pytest.mark.parametrize(
    ("term", "expected"),
    [
        ({"family": "affine", "slope": 1}, AffineTerm),
        ({"family": "exponential", "amplitude": -1, "decay": 2}, ExponentialTerm),
        ({"family": "boolean", "if_true": 1, "if_false": -1}, BooleanTerm),
    ],
)
def test_reasoning_family_selects_the_term_class(term: dict[str, Any], expected: type) -> None:
    perception = Perception.model_validate({"reasoning": {"rpk.x <- input.x": term}})
    assert isinstance(perception.reasoning["rpk.x <- input.x"], expected)


def test_fields_of_another_family_are_rejected() -> None:
    # The discriminator picks the class, so a slope in an exponential term is an unknown field.
    term = {"family": "exponential", "amplitude": -1, "decay": 2, "slope": 1}
    with pytest.raises(ValidationError) as caught:
        Perception.model_validate({"reasoning": {"rpk.x <- input.x": term}})
    assert caught.value.errors()[0]["type"] == "extra_forbidden"


@pytest.mark.parametrize(
    ("term", "error_type"),
    [
        ({"family": "quadratic", "slope": 1}, "union_tag_invalid"),
        ({"slope": 1}, "union_tag_not_found"),
    ],
)
def test_unknown_or_missing_family(term: dict[str, Any], error_type: str) -> None:
    with pytest.raises(ValidationError) as caught:
        Perception.model_validate({"reasoning": {"rpk.x <- input.x": term}})
    assert caught.value.errors()[0]["type"] == error_type


def test_spec_objects_are_frozen() -> None:
    spec = ModelSpec.model_validate(_tiny())
    with pytest.raises(ValidationError):
        spec.model.name = "other"  # type: ignore[misc]


def test_default_bounds_have_one_field_per_linkage_target_kind() -> None:
    from mmm_toolkit.spec.model import LINKAGE_TARGET_KINDS, DefaultBounds, Kind

    assert list(DefaultBounds.model_fields) == [k.value for k in LINKAGE_TARGET_KINDS]
    bounds = DefaultBounds(goal=(-1.0, 1.0))
    assert bounds.of(Kind.GOAL) == (-1.0, 1.0) and bounds.of(Kind.EMOTION) is None
    assert bounds.of(Kind.INPUT) is None
