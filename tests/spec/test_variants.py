"""Variants: remove with cascade, add, replace, unknown names, and the order of overlays."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pytest
from conftest import TINY_MODEL, line_of

from mmm_toolkit.errors import Problem
from mmm_toolkit.spec.loader import Document, load_document, parse_document
from mmm_toolkit.spec.model import ModelSpec
from mmm_toolkit.spec.variants import apply_variants, split_link
from mmm_toolkit.validate import validate_document

OVERLAYS = """\
variants:
  add_bias:
    add:
      variables:
        bias.x: {concept: a bias}
      cognition:
        linkages:
          bias.x <- emotion.e: {bounds: [-1, 1]}
          pk.x <- bias.x: 1
  drop_bias_link:
    remove: [bias.x <- emotion.e]
  add_existing:
    add:
      cognition:
        linkages:
          goal.g <- emotion.e: 0.3
  add_setting:
    add:
      cognition:
        iterations_per_step: 3
  three_iterations:
    replace:
      cognition:
        iterations_per_step: 3
  scalar_emotion:
    replace:
      cognition:
        linkages:
          emotion.e <- belief.x: estimate
  drop_emotion:
    remove: [emotion.e]
  drop_goal:
    remove: [goal.g]
  drop_unknown:
    remove: [goal.nothing]
  replace_unknown:
    replace:
      cognition:
        linkages:
          goal.g <- belief.x: 0.3
  drop_and_replace:
    remove: [goal.g <- emotion.e]
    replace:
      cognition:
        linkages:
          goal.g <- emotion.e: 0.3
"""


def _document(overlays: str = OVERLAYS) -> Document:
    return parse_document(TINY_MODEL + overlays, "tiny.yaml")


def _apply(
    names: Sequence[str], overlays: str = OVERLAYS
) -> tuple[ModelSpec | None, list[Problem]]:
    report = validate_document(_document(overlays), names)
    return report.spec, list(report.problems)


def test_split_link() -> None:
    assert split_link("goal.g <- emotion.e") == ("goal.g", "emotion.e")
    assert split_link("goal.g") is None


def test_no_variants_is_the_base_model() -> None:
    spec, problems = _apply([], "")
    assert spec is not None and problems == []


def test_remove_cascades_to_links_self_weights_intentions_and_actions() -> None:
    spec, problems = _apply(["drop_goal"])
    # constant.c fed only the goal.
    assert [(p.check, p.path) for p in problems] == [
        ("unused-variable", ("variables", "constant.c"))
    ]
    assert spec is not None
    assert "goal.g" not in spec.variables
    assert not [k for k in spec.cognition.linkages if "goal.g" in k]
    # The intention read only goal.g, so it goes with its action.
    assert spec.decision.intentions == {}
    assert spec.decision.actions == {}
    assert "intention.g" not in spec.variables and "action.g" not in spec.variables


def test_removing_a_source_removes_the_links_from_it() -> None:
    spec, problems = _apply(["drop_emotion"])
    assert spec is not None and problems == []
    assert "goal.g <- emotion.e" not in spec.cognition.linkages
    assert "emotion.e <- belief.x" not in spec.cognition.linkages


def test_shipped_simplified_removes_goals_intentions_actions_and_constraints(
    shipped_model: Path,
) -> None:
    report = validate_document(load_document(shipped_model), ["simplified"])
    assert report.spec is not None
    spec = report.spec
    assert "goal.get_help" not in spec.variables
    assert set(spec.decision.intentions) == {"intention.quit_game", "intention.skip_puzzle"}
    assert set(spec.decision.actions) == {"action.quit_game", "action.skip_puzzle"}
    assert [c.action for c in spec.control.constraints] == [
        "action.quit_game",
        "action.skip_puzzle",
    ]


def test_add_new_elements() -> None:
    spec, problems = _apply(["add_bias"])
    assert problems == []
    assert spec is not None
    assert "bias.x" in spec.variables
    assert spec.cognition.linkages["pk.x <- bias.x"].initial == 1


BROKEN_OVERLAYS = """\
variants:
  typo:
    add:
      cognitoin:
        linkages:
          goal.g <- belief.x: 0.5
  goal_as_text:
    replace:
      cognition:
        self_weights:
          goal: high
  fine:
    replace:
      cognition:
        iterations_per_step: 3
"""


@pytest.mark.parametrize("names", [[], ["fine"], ["typo"]])
def test_a_broken_overlay_is_a_schema_error_where_it_is(names: list[str]) -> None:
    spec, problems = _apply(names, BROKEN_OVERLAYS)
    assert spec is None
    text = TINY_MODEL + BROKEN_OVERLAYS
    assert [(p.check, p.location.line) for p in problems] == [
        ("schema", line_of(text, "cognitoin:")),
        ("schema", line_of(text, "goal: high")),
    ]
    assert "unknown field 'cognitoin'" in problems[0].message


def test_without_variants_every_variant_is_checked_alone() -> None:
    spec, problems = _apply([])
    assert spec is None
    text = TINY_MODEL + OVERLAYS
    found = {(p.check, p.location.line, p.message.partition(":")[0]) for p in problems}
    assert found == {
        ("variant", line_of(text, "goal.g <- emotion.e: 0.3"), "with variant 'add_existing'"),
        ("variant", line_of(text, "iterations_per_step: 3"), "with variant 'add_setting'"),
        ("unused-variable", line_of(text, "constant.c:"), "with variant 'drop_goal'"),
        ("variant", line_of(text, "goal.nothing"), "with variant 'drop_unknown'"),
        ("variant", line_of(text, "goal.g <- belief.x: 0.3"), "with variant 'replace_unknown'"),
    }


def test_a_semantic_problem_inside_a_variant_is_found_without_naming_it() -> None:
    overlays = OVERLAYS.replace("bias.x <- emotion.e: {bounds", "bias.x <- emotion.ee: {bounds")
    _, problems = _apply([], overlays)
    [problem] = [p for p in problems if p.check == "unknown-id"]
    assert problem.message.startswith("with variant 'add_bias': the source 'emotion.ee'")
    assert problem.location.line == line_of(TINY_MODEL + overlays, "emotion.ee")


def test_add_of_an_existing_element_is_an_error() -> None:
    _, problems = _apply(["add_existing"])
    [problem] = problems
    assert problem.check == "variant"
    assert "already there" in problem.message
    text = TINY_MODEL + OVERLAYS
    assert problem.location.line == line_of(text, "goal.g <- emotion.e: 0.3")


def test_add_of_a_setting_is_an_error_but_replace_works() -> None:
    _, problems = _apply(["add_setting"])
    assert [p.check for p in problems] == ["variant"]
    spec, problems = _apply(["three_iterations"])
    assert problems == [] and spec is not None
    assert spec.cognition.iterations_per_step == 3


def test_replace_changes_an_element() -> None:
    spec, _ = _apply(["scalar_emotion"])
    assert spec is not None
    assert spec.cognition.linkages["emotion.e <- belief.x"].schedule is None


def test_replace_of_a_removed_element_is_skipped() -> None:
    spec, problems = _apply(["drop_emotion", "scalar_emotion"])
    assert spec is not None
    assert "emotion.e <- belief.x" not in spec.cognition.linkages
    assert problems == []


def test_replace_of_an_element_the_model_never_had_is_an_error() -> None:
    spec, problems = _apply(["replace_unknown"])
    assert spec is None
    [problem] = problems
    assert problem.check == "variant"
    assert "replaces linkage 'goal.g <- belief.x', which the model does not have" in problem.message
    assert problem.location.line == line_of(TINY_MODEL + OVERLAYS, "goal.g <- belief.x: 0.3")


def test_replace_of_an_element_the_same_variant_removed_is_skipped() -> None:
    spec, problems = _apply(["drop_and_replace"])
    assert problems == []
    assert spec is not None and "goal.g <- emotion.e" not in spec.cognition.linkages


def test_the_hint_for_a_variant_of_a_model_without_variants_names_none() -> None:
    report = validate_document(parse_document(TINY_MODEL, "tiny.yaml"), ["v"])
    [problem] = report.problems
    assert problem.check == "unknown-variant"
    assert problem.fix == "the model has no variants: drop the --variant option"


def test_remove_of_an_unknown_element_is_an_error() -> None:
    _, problems = _apply(["drop_unknown"])
    [problem] = problems
    assert problem.check == "variant"
    assert "'goal.nothing'" in problem.message
    assert problem.location.line == line_of(TINY_MODEL + OVERLAYS, "goal.nothing")


def test_unknown_variant() -> None:
    spec, problems = _apply(["no_such_variant"])
    assert spec is None
    [problem] = problems
    assert problem.check == "unknown-variant"
    assert "add_bias" in problem.fix
    assert problem.location.line == line_of(TINY_MODEL + OVERLAYS, "variants:")


def test_order_matters() -> None:
    overlays = OVERLAYS
    spec, problems = _apply(["add_bias", "drop_bias_link"], overlays)
    assert spec is not None
    assert "bias.x <- emotion.e" not in spec.cognition.linkages
    # Reversed, the link is not there yet when it is removed.
    _, problems = _apply(["drop_bias_link", "add_bias"], overlays)
    assert [p.check for p in problems] == ["variant"]


def test_applying_does_not_change_the_base_document() -> None:
    document = _document()
    before = repr(document.data)
    apply_variants(document, ["drop_goal", "scalar_emotion"])
    assert repr(document.data) == before


def test_merged_elements_keep_the_location_of_the_variant() -> None:
    overlays = OVERLAYS
    merged, _ = apply_variants(_document(overlays), ["add_bias"])
    location = merged.locate(("cognition", "linkages", "bias.x <- emotion.e"))
    assert location.line == line_of(TINY_MODEL + overlays, "bias.x <- emotion.e: {bounds")


@pytest.mark.parametrize(
    ("names", "intentions"),
    [
        ([], 5),
        (["simplified"], 2),
        (["simplified", "bias_bored", "slow"], 2),
        (["all_scheduled_weights", "linear_perception"], 5),
    ],
)
def test_shipped_variants_are_valid(shipped_model: Path, names: list[str], intentions: int) -> None:
    report = validate_document(load_document(shipped_model), names)
    assert report.problems == ()
    assert report.spec is not None
    assert len(report.spec.decision.intentions) == intentions


def test_a_model_used_without_variants_is_not_blocked_by_a_variant_it_does_not_apply() -> None:
    report = validate_document(_document(), [], every_variant=False)
    assert report.spec is not None and report.problems == ()
