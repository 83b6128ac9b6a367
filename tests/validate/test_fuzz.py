"""Property-based tests: no mutation of the shipped model makes validation crash.

Every mutated file is either valid, or rejected with problems that each name a line, or
unreadable (InputUnreadableError). Anything else, a traceback in particular, is a bug.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import SHIPPED_MODEL
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mmm_toolkit.diagram import to_dot
from mmm_toolkit.errors import InputUnreadableError
from mmm_toolkit.graph import build_diagram
from mmm_toolkit.spec.loader import NodePath, load_document, parse_document
from mmm_toolkit.spec.parameters import parameter_table
from mmm_toolkit.validate import ValidationReport, validate_document

SHIPPED_TEXT = SHIPPED_MODEL.read_text(encoding="utf-8")
SHIPPED_DATA: dict[str, Any] = yaml.safe_load(SHIPPED_TEXT)
VARIANTS = sorted(SHIPPED_DATA["variants"])

FUZZ = settings(
    max_examples=30,  # about 200 in all: the suite must stay quick
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


def _check(report: ValidationReport) -> None:
    """The report is consistent, every problem has a line, a valid spec can be used."""
    for problem in report.problems:
        assert problem.location.line >= 1, problem.as_text()
        assert problem.check and problem.message
    if report.ok:
        assert report.spec is not None
        parameter_table(report.spec)
        to_dot(build_diagram(report.spec))
    else:
        assert report.errors, "an invalid model must have at least one error"


def _validate_text(text: str, variants: list[str] | None = None) -> None:
    try:
        document = parse_document(text, "fuzz.yaml")
    except InputUnreadableError:
        return
    _check(validate_document(document, variants or []))


# --- mutations of the parsed document ------------------------------------------------------


def _paths(node: Any, path: NodePath = ()) -> Iterator[NodePath]:
    yield path
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*path, index))


def _parent(data: Any, path: NodePath) -> Any:
    for part in path[:-1]:
        data = data[part]
    return data


SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(-10, 10)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
    | st.sampled_from(["estimate", "sign", "input.n_hints", "goal.quit_game", "a <- b", ""])
)
KEYS = (
    st.text(max_size=10)
    | st.sampled_from(["family", "bounds", "schedule", "terms", "x <- y"])
    # Keys that YAML reads back as something other than a string.
    | st.none()
    | st.booleans()
    | st.integers(-3, 3)
    | st.floats(allow_nan=False)
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(KEYS, inner, max_size=3),
    max_leaves=6,
)

Mutation = Callable[[Any, NodePath, st.DataObject], None]


def _delete(data: Any, path: NodePath, draw: st.DataObject) -> None:
    del _parent(data, path)[path[-1]]


def _replace(data: Any, path: NodePath, draw: st.DataObject) -> None:
    _parent(data, path)[path[-1]] = draw.draw(VALUES)


def _rename(data: Any, path: NodePath, draw: st.DataObject) -> None:
    parent = _parent(data, path)
    if isinstance(parent, dict):
        parent[draw.draw(KEYS)] = parent.pop(path[-1])


def _insert_unknown_field(data: Any, path: NodePath, draw: st.DataObject) -> None:
    node = _parent(data, path)[path[-1]]
    if isinstance(node, dict):
        node[draw.draw(KEYS)] = draw.draw(VALUES)


def _unknown_id(data: Any, path: NodePath, draw: st.DataObject) -> None:
    # An id written somewhere (a key or a value) replaced by one that is not declared.
    parent = _parent(data, path)
    unknown = draw.draw(st.sampled_from(["goal.nothing", "emotion.gone", "input.x", "nope"]))
    if isinstance(parent, dict):
        value = parent.pop(path[-1])
        key = str(path[-1])
        parent[key.replace(key.partition(" <- ")[2] or key, unknown)] = value
    else:
        parent[path[-1]] = unknown


MUTATIONS: list[Mutation] = [_delete, _replace, _rename, _insert_unknown_field, _unknown_id]


@FUZZ
@given(st.data())
def test_random_document_mutations(data: st.DataObject) -> None:
    document = copy.deepcopy(SHIPPED_DATA)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = [p for p in _paths(document) if p]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        data.draw(st.sampled_from(MUTATIONS))(document, path, data)
    variants = data.draw(st.lists(st.sampled_from([*VARIANTS, "missing"]), max_size=2))
    _validate_text(yaml.safe_dump(document, sort_keys=False, allow_unicode=True), variants)


@FUZZ
@given(
    st.sampled_from(["cognition", "perception", "decision"]),
    st.sampled_from(["x <- y", "goal.quit_game <- goal.quit_game", "rpk.a <- emotion.bored",
                     "goal.quit_game", "intention.quit_game <- goal.quit_game", ""]),
    VALUES,
)  # fmt: skip
def test_duplicated_linkage_with_a_bad_id(section: str, bad_id: str, value: Any) -> None:
    document = copy.deepcopy(SHIPPED_DATA)
    collection = {"cognition": "linkages", "perception": "reasoning", "decision": "intentions"}
    entries = document[section][collection[section]]
    entries[bad_id] = copy.deepcopy(next(iter(entries.values()))) if value is None else value
    _validate_text(yaml.safe_dump(document, sort_keys=False))


@FUZZ
@given(st.data())
def test_swapped_bounds(data: st.DataObject) -> None:
    document = copy.deepcopy(SHIPPED_DATA)
    bounds = [p for p in _paths(document) if p and p[0] != "variants" and p[-1] == "bounds"]
    for path in data.draw(st.lists(st.sampled_from(bounds), min_size=1, max_size=4, unique=True)):
        parent = _parent(document, path)
        parent["bounds"] = list(reversed(parent["bounds"]))
    report = validate_document(parse_document(yaml.safe_dump(document), "fuzz.yaml"))
    _check(report)
    assert not report.ok


def _known_ids() -> list[str]:
    ids = list(SHIPPED_DATA["variables"])
    ids += list(SHIPPED_DATA["perception"]["reasoning"])
    ids += list(SHIPPED_DATA["cognition"]["linkages"])
    return ids


IDS = st.sampled_from(_known_ids()) | st.sampled_from(["goal.nothing", "a <- b", "", "goal"])
COLLECTIONS = st.sampled_from(
    [("variables",), ("perception", "reasoning"), ("cognition", "linkages"),
     ("cognition", "self_weights"), ("decision", "intentions"), ("decision", "actions"),
     ("control", "candidates"), ("control", "objective", "terms"), ("cognition",), ("model",)]
)  # fmt: skip


def _nest(path: tuple[str, ...], leaf: Any) -> Any:
    for part in reversed(path):
        leaf = {part: leaf}
    return leaf


@st.composite
def overlays(draw: st.DrawFn) -> dict[str, Any]:
    """A variant with random removals, and adds and replaces of known or unknown elements."""
    variant: dict[str, Any] = {"remove": draw(st.lists(IDS, max_size=3))}
    for mode in ("add", "replace"):
        if draw(st.booleans()):
            collection = draw(COLLECTIONS)
            entries = draw(st.dictionaries(IDS, VALUES, max_size=2))
            variant[mode] = _nest(collection, entries)
    return variant


@FUZZ
@given(st.lists(overlays(), min_size=1, max_size=3), st.permutations(range(3)))
def test_random_overlays(variants: list[dict[str, Any]], order: list[int]) -> None:
    document = copy.deepcopy(SHIPPED_DATA)
    names = [f"v{i}" for i in range(len(variants))]
    document["variants"].update(zip(names, variants, strict=True))
    chosen = [names[i] for i in order if i < len(names)] + ["simplified"]
    _validate_text(yaml.safe_dump(document, sort_keys=False), chosen)


# --- mutations of the text and the bytes ---------------------------------------------------


@FUZZ
@given(st.integers(0, len(SHIPPED_TEXT)))
def test_truncated_text(cut: int) -> None:
    _validate_text(SHIPPED_TEXT[:cut])


@pytest.fixture(scope="module")
def fuzz_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "model.yaml"


@FUZZ
@given(st.integers(0, len(SHIPPED_TEXT)), st.binary(min_size=1, max_size=8))
def test_random_bytes_inserted(fuzz_file: Path, at: int, junk: bytes) -> None:
    raw = SHIPPED_TEXT.encode()
    fuzz_file.write_bytes(raw[:at] + junk + raw[at:])
    try:
        document = load_document(fuzz_file)
    except InputUnreadableError:
        return
    _check(validate_document(document))
