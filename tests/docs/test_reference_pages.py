"""The generated reference pages: committed as generated, and complete by another route."""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

from mmm_toolkit.cli.main import main
from mmm_toolkit.cli.reference import cli_markdown
from mmm_toolkit.spec.json_schema import model_json_schema
from mmm_toolkit.spec.schema_docs import schema_markdown

REPO = Path(__file__).resolve().parents[2]
YAML_PAGE = REPO / "docs" / "reference" / "model-yaml.md"
CLI_PAGE = REPO / "docs" / "reference" / "cli.md"
STALE = "is stale: run `make docs` and commit it"
generated_cli = cache(cli_markdown)


def _sections(text: str) -> dict[str, str]:
    """Each `## heading` of a page and the text under it."""
    parts = re.split(r"^## (.+)$", text, flags=re.MULTILINE)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def test_the_yaml_reference_is_as_generated() -> None:
    assert YAML_PAGE.read_text(encoding="utf-8") == schema_markdown(), f"{YAML_PAGE} {STALE}"


def test_the_cli_reference_is_as_generated() -> None:
    assert CLI_PAGE.read_text(encoding="utf-8") == generated_cli(), f"{CLI_PAGE} {STALE}"


def test_every_definition_and_field_of_the_schema_has_its_row() -> None:
    schema = model_json_schema()
    sections = _sections(schema_markdown(schema))
    for name, node in {"Model file": schema, **schema["$defs"]}.items():
        for field in node.get("properties", {}):
            assert f"| `{field}` |" in sections[name], (name, field)
        for value in node.get("enum", []):
            assert f'`"{value}"`' in sections[name], (name, value)


def test_a_default_and_its_bounds_are_shown() -> None:
    # Known from the model: Cognition.iterations_per_step is an integer in [1, 100], default 2.
    [row] = [
        line
        for line in _sections(schema_markdown())["Cognition"].splitlines()
        if line.startswith("| `iterations_per_step`")
    ]
    assert "integer (>= 1, <= 100) | `2` |" in row


def _commands() -> list[list[str]]:
    return [heading.split()[1:] for heading in _sections(CLI_PAGE.read_text(encoding="utf-8"))]


@pytest.mark.parametrize("command", _commands(), ids=" ".join)
def test_every_option_of_a_command_help_is_in_its_section(
    command: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    # The option column of the help: lines starting with two spaces and a dash.
    column = re.findall(r"^  (-\S.*?)(?:\s{2,}|$)", capsys.readouterr().out, re.MULTILINE)
    options = {option for text in column for option in re.findall(r"--?[a-z][a-z-]*", text)}
    assert "--help" in options
    section = _sections(generated_cli())[" ".join(["mmm", *command])]
    assert {option for option in options if f"`{option}" not in section} <= {"-h", "--help"}


def test_mmm_schema_markdown_writes_the_reference(tmp_path: Path) -> None:
    target = tmp_path / "model-yaml.md"
    assert main(["schema", "--markdown", "-o", str(target)]) == 0
    assert target.read_text(encoding="utf-8") == schema_markdown()
