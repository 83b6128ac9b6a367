"""Unknown ids come with the closest declared ids as a suggestion."""

from __future__ import annotations

from conftest import TINY_MODEL, WriteYaml, line_of

from mmm_toolkit.api import validate_file


def test_misspelt_source_suggests_the_declared_id(write_yaml: WriteYaml) -> None:
    text = TINY_MODEL.replace("goal.g <- emotion.e: estimate", "goal.g <- emotion.ee: estimate")
    report = validate_file(write_yaml(text))
    unknown = [p for p in report.errors if p.check == "unknown-id"]
    assert len(unknown) == 1
    assert "did you mean 'emotion.e'?" in unknown[0].fix
    assert unknown[0].location.line == line_of(text, "goal.g <- emotion.ee")


def test_no_suggestion_when_nothing_is_close(write_yaml: WriteYaml) -> None:
    text = TINY_MODEL.replace("goal.g <- emotion.e: estimate", "goal.g <- emotion.zzzzzz: estimate")
    unknown = [p for p in validate_file(write_yaml(text)).errors if p.check == "unknown-id"]
    assert unknown and "did you mean" not in unknown[0].fix
