"""The YAML loader: locations of nested nodes, duplicate keys, and every unreadable input."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import TINY_MODEL, WriteYaml, line_of

from mmm_toolkit.errors import InputUnreadableError, Location
from mmm_toolkit.spec import loader
from mmm_toolkit.spec.loader import load_document, parse_document


def test_locations_of_nested_nodes() -> None:
    document = parse_document(TINY_MODEL, "tiny.yaml")
    key = "emotion.e <- belief.x"
    location = document.locations[("cognition", "linkages", key)]
    assert location == Location("tiny.yaml", line_of(TINY_MODEL, key), 5)
    threshold = ("decision", "intentions", "intention.g", "threshold")
    assert document.locations[threshold].line == line_of(TINY_MODEL, "threshold:")
    assert document.locations[threshold].column == 7


def test_locations_of_list_items_and_flow_mappings() -> None:
    document = parse_document(TINY_MODEL, "tiny.yaml")
    line = line_of(TINY_MODEL, "slope: {bounds: [0, 2]}")
    bounds = ("perception", "reasoning", "rpk.x <- input.x", "slope", "bounds")
    assert document.locations[bounds].line == line
    # The value node of the second list item: `2` in `[0, 2]`.
    assert document.locations[(*bounds, 1)] == Location("tiny.yaml", line, 27)


def test_locate_falls_back_to_the_deepest_existing_node() -> None:
    document = parse_document(TINY_MODEL, "tiny.yaml")
    found = document.locate(("variables", "goal.g", "no", "such", "path"))
    assert found == document.locations[("variables", "goal.g")]
    assert document.locate(()).line == 1


def test_duplicate_keys_are_recorded_and_the_first_wins() -> None:
    text = "mmm: 1\nmodel:\n  name: a\n  name: b\n"
    document = parse_document(text, "d.yaml")
    assert document.data["model"]["name"] == "a"
    assert document.duplicate_keys == [(("model", "name"), Location("d.yaml", 4, 3))]


def test_load_document_reads_a_file(write_yaml: WriteYaml) -> None:
    path = write_yaml(TINY_MODEL)
    document = load_document(path)
    assert document.source == str(path)
    assert document.data["model"]["name"] == "tiny"


def test_a_utf8_byte_order_mark_is_accepted(write_yaml: WriteYaml) -> None:
    path = write_yaml(b"\xef\xbb\xbf" + TINY_MODEL.encode())
    assert load_document(path).data["mmm"] == 1


def _unreadable(path: Path) -> str:
    with pytest.raises(InputUnreadableError) as caught:
        load_document(path)
    assert caught.value.exit_code == 2
    return str(caught.value)


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    assert _unreadable(path) == f"{path}: no such file"


def test_a_directory(tmp_path: Path) -> None:
    assert "is a directory" in _unreadable(tmp_path)


def test_binary_file(write_yaml: WriteYaml) -> None:
    assert "binary" in _unreadable(write_yaml(b"\x89PNG\r\n\x1a\n\x00\x00\x00"))


def test_not_utf8(write_yaml: WriteYaml) -> None:
    assert "not UTF-8" in _unreadable(write_yaml(b"mmm: 1\nname: caf\xe9\n"))


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n"])
def test_empty_file(write_yaml: WriteYaml, text: str) -> None:
    assert "empty" in _unreadable(write_yaml(text))


@pytest.mark.parametrize(
    ("text", "kind"), [("- a\n- b\n", "list"), ("just text\n", "str"), ("42\n", "int")]
)
def test_top_level_not_a_mapping(write_yaml: WriteYaml, text: str, kind: str) -> None:
    assert f"the top level is a {kind}" in _unreadable(write_yaml(text))


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        ("mmm: 1\nmodel: [unclosed\n", 3, 1),
        ("mmm: 1\nmodel:\n  name: a\n bad indent: 1\n", 4, 2),
        ("a: b\n---\nc: d\n", 2, 1),
        ("a: !!python/object:os.system 1\n", 1, 4),
        ("a: 'unterminated\n", 2, 1),
        ("a: 1\nb: \x07\n", 2, 4),
    ],
)
def test_invalid_yaml_names_line_and_column(
    write_yaml: WriteYaml, text: str, line: int, column: int
) -> None:
    path = write_yaml(text)
    message = _unreadable(path)
    assert message.startswith(f"{path}:{line}:{column}: not valid YAML"), message


def test_complex_mapping_key(write_yaml: WriteYaml) -> None:
    path = write_yaml("? [a, b]\n: 1\n")
    assert re.match(
        rf"{re.escape(str(path))}:1:3: a mapping key must be a plain value", _unreadable(path)
    )


def test_recursive_alias(write_yaml: WriteYaml) -> None:
    path = write_yaml("mmm: 1\nloop: &a\n  again: *a\n")
    message = _unreadable(path)
    assert message.startswith(f"{path}:2:7: recursive YAML alias")


def test_alias_bomb_is_refused(write_yaml: WriteYaml, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(loader, "MAX_NODES", 1000)
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 5)]
    assert "expands to more than 1000 values" in _unreadable(write_yaml("\n".join(levels)))


def test_plain_aliases_are_expanded() -> None:
    document = parse_document("base: &b {x: 1}\ncopy: *b\n", "a.yaml")
    assert document.data["copy"] == {"x": 1}


def test_deep_nesting_is_unreadable_not_a_crash(write_yaml: WriteYaml) -> None:
    assert "nested too deeply" in _unreadable(write_yaml("a: " + "[" * 1500 + "]" * 1500))
