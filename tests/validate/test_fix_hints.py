"""A fix hint is itself valid: applied to the file as it says, the file validates.

Each case breaks the tiny model, takes the hint from the report, applies what it literally
says (the quoted text), and validates again.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import TINY_MODEL

from mmm_toolkit.errors import InputUnreadableError, Problem
from mmm_toolkit.spec.loader import parse_document
from mmm_toolkit.validate import validate_document

LINK = "    goal.g <- constant.c: estimate\n"


def _problems(text: str, variants: tuple[str, ...] = ()) -> list[Problem]:
    return list(validate_document(parse_document(text, "tiny.yaml"), variants).problems)


def _only(text: str, check: str, variants: tuple[str, ...] = ()) -> Problem:
    [problem] = _problems(text, variants)
    assert problem.check == check, problem.as_text()
    return problem


def _quoted(hint: str) -> list[str]:
    return re.findall(r"'([^']*)'", hint)


def test_the_closest_id_that_is_suggested_validates() -> None:
    broken = TINY_MODEL.replace(LINK, LINK + "    goal.g <- belif.x: 0.1\n")
    problem = _only(broken, "unknown-id")
    [suggested] = re.findall(r"did you mean '([^']+)'", problem.fix)
    assert _problems(broken.replace("belif.x", suggested)) == []


def test_the_spelling_of_a_link_that_is_suggested_validates() -> None:
    broken = TINY_MODEL.replace(LINK, "    goal.g  <-   constant.c: estimate\n")
    problem = _only(broken, "link-id")
    spelled = _quoted(problem.fix)[0]
    assert spelled == "goal.g <- constant.c"
    assert _problems(broken.replace("goal.g  <-   constant.c", spelled)) == []


def test_removing_one_of_a_link_written_twice_validates() -> None:
    broken = TINY_MODEL.replace(LINK, LINK + "    goal.g  <-  constant.c: 0.2\n")
    problem = _only(broken, "duplicate-id")
    assert _quoted(problem.fix) == ["goal.g <- constant.c"]
    assert _problems(broken.replace("    goal.g  <-  constant.c: 0.2\n", "")) == []


def test_the_question_that_is_suggested_validates() -> None:
    question = "    question: {text: how sure of x}\n"
    broken = TINY_MODEL.replace(question, "")
    problem = _only(broken, "question-missing")
    [snippet] = [q for q in _quoted(problem.fix) if q.startswith("question:")]
    fixed = broken.replace("    measured: true\n", f"    measured: true\n    {snippet}\n", 1)
    assert _problems(fixed) == []


def test_the_family_that_is_suggested_validates() -> None:
    broken = TINY_MODEL.replace("      family: affine\n", "")
    problem = _only(broken, "schema")
    [line] = [q for q in _quoted(problem.fix) if q.startswith("family:")]
    fixed = broken.replace("      slope: {bounds", f"      {line}\n      slope: {{bounds", 1)
    assert _problems(fixed) == []


def test_adding_what_a_variant_replaced_in_vain_validates() -> None:
    variant = (
        "variants:\n  v:\n    replace:\n      cognition:\n        linkages:\n"
        "          goal.g <- belief.x: 0.3\n"
    )
    problem = _only(TINY_MODEL + variant, "variant", ("v",))
    assert "use 'add'" in problem.fix
    assert _problems(TINY_MODEL + variant.replace("replace:", "add:"), ("v",)) == []


def test_without_variants_the_hint_is_to_drop_the_option() -> None:
    problem = _only(TINY_MODEL, "unknown-variant", ("v",))
    assert "drop the --variant option" in problem.fix
    assert _problems(TINY_MODEL) == []


def test_a_number_of_as_many_digits_as_the_hint_allows_is_read(tmp_path: Path) -> None:
    with pytest.raises(InputUnreadableError) as caught:
        parse_document(TINY_MODEL + "identification:\n  seed: " + "9" * 5000 + "\n", "t.yaml")
    [limit] = re.findall(r"at most (\d+) digits", str(caught.value))
    text = TINY_MODEL + "identification:\n  seed: " + "9" * int(limit) + "\n"
    assert _problems(text) == []


def test_an_unknown_kind_in_default_bounds_is_located_and_the_suggested_kind_validates() -> None:
    default = "    goal: [-0.5, 0.5]\n"
    broken = TINY_MODEL.replace(default, default + "    emotions: [-0.5, 0.5]\n")
    problem = _only(broken, "schema")
    assert problem.location.line == TINY_MODEL.splitlines().index(default.rstrip()) + 2
    assert "unknown kind 'emotions' in default_bounds" in problem.message
    [suggested] = re.findall(r"did you mean '([^']+)'", problem.fix)
    assert suggested == "emotion" and "pk, bias, belief, goal, emotion" in problem.fix
    fixed = broken.replace("    emotions: [-0.5, 0.5]\n", "").replace(
        "    emotion: [-0.5, 0.5]\n", f"    {suggested}: [-0.5, 0.5]\n"
    )
    assert _problems(fixed) == []


def test_an_offset_without_bounds_is_told_to_take_its_own_not_default_bounds() -> None:
    terms = "      terms: {goal.g: 1}\n"
    broken = TINY_MODEL.replace(terms, terms + "      offset: estimate\n")
    problem = _only(broken, "missing-bounds")
    assert _quoted(problem.fix)[:2] == ["bounds: [low, high]", "offset"]
    assert "or default bounds" not in problem.fix
    fixed = broken.replace("offset: estimate", "offset: {bounds: [-1, 1]}")
    assert _problems(fixed) == []


def test_a_linkage_without_bounds_is_offered_default_bounds_of_its_target_kind() -> None:
    broken = TINY_MODEL.replace("    goal: [-0.5, 0.5]\n", "")
    problems = _problems(broken)
    assert problems and {p.check for p in problems} == {"missing-bounds"}
    for problem in problems:
        assert problem.path[:2] == ("cognition", "linkages")
        assert "default bounds for its target kind under cognition.default_bounds" in problem.fix
    assert _problems(TINY_MODEL) == []
