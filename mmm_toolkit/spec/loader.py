"""A YAML loader that keeps the line and column of every node, so problems name `file:line:col`.

Model files are also found by the name of a shipped model (`chess_nao`): the package copy under
``mmm_toolkit/models/`` is what a name resolves to, installed or not; the repository's top-level
``models/`` holds identical files for readers (a test keeps them equal).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from mmm_toolkit.errors import InputUnreadableError, Location

NodePath = tuple[str | int, ...]

#: What a model file is, for the messages of a file that is not one.
MODEL_FILE = "a model file (sections mmm, model, variables, ...)"

#: The extension of shipped model files.
MODEL_SUFFIX = ".yaml"

#: Most nodes one file may expand to; aliases can repeat a subtree exponentially often.
MAX_NODES = 200_000


@dataclass
class Document:
    """Plain data parsed from one YAML file, with the location of every node."""

    source: str
    data: dict[str, Any]
    locations: dict[NodePath, Location] = field(default_factory=dict)
    duplicate_keys: list[tuple[NodePath, Location]] = field(default_factory=list)

    def locate(self, path: Iterable[str | int]) -> Location:
        """Location of the deepest node on `path` that exists (the file itself at worst)."""
        parts = tuple(path)
        for end in range(len(parts), -1, -1):
            location = self.locations.get(parts[:end])
            if location is not None:
                return location
        return Location(self.source)


def _location(source: str, node: yaml.Node) -> Location:
    mark = node.start_mark
    return Location(source, mark.line + 1, mark.column + 1)


def _scalar(source: str, loader: yaml.SafeLoader, node: yaml.Node) -> Any:
    """A node as a Python value; an integer too long for Python to convert is located."""
    try:
        return loader.construct_object(node, deep=True)
    except ValueError:
        # Python converts integers of at most sys.get_int_max_str_digits() digits.
        digits = sum(c.isdigit() for c in str(getattr(node, "value", "")))
        raise InputUnreadableError(
            f"{_location(source, node)}: a whole number of {digits} digits is too long to read; "
            f"write one of at most {sys.get_int_max_str_digits()} digits"
        ) from None


class _Builder:
    """Turns a composed node tree into plain Python data while recording locations."""

    def __init__(self, source: str, loader: yaml.SafeLoader) -> None:
        self.source = source
        self.loader = loader
        self.locations: dict[NodePath, Location] = {}
        self.duplicates: list[tuple[NodePath, Location]] = []
        self._active: set[int] = set()
        self._built = 0

    def build(self, node: yaml.Node, path: NodePath) -> Any:
        self._built += 1
        if self._built > MAX_NODES:
            raise InputUnreadableError(
                f"{_location(self.source, node)}: the YAML expands to more than {MAX_NODES} "
                "values (aliases nested in aliases?); write a smaller file"
            )
        self.locations.setdefault(path, _location(self.source, node))
        if id(node) in self._active:
            raise InputUnreadableError(
                f"{_location(self.source, node)}: recursive YAML alias; write the value out instead"
            )
        self._active.add(id(node))
        try:
            if isinstance(node, yaml.MappingNode):
                return self._mapping(node, path)
            if isinstance(node, yaml.SequenceNode):
                return [self.build(item, (*path, i)) for i, item in enumerate(node.value)]
            return _scalar(self.source, self.loader, node)
        finally:
            self._active.discard(id(node))

    def _mapping(self, node: yaml.MappingNode, path: NodePath) -> dict[Any, Any]:
        result: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise InputUnreadableError(
                    f"{_location(self.source, key_node)}: a mapping key must be a plain value"
                )
            key = _scalar(self.source, self.loader, key_node)
            key_path = (*path, key if isinstance(key, str | int) else str(key))
            if key in result:
                self.duplicates.append((key_path, _location(self.source, key_node)))
                continue
            self.locations[key_path] = _location(self.source, key_node)
            result[key] = self.build(value_node, key_path)
        return result


def _reader_error(error: yaml.reader.ReaderError, text: str, source: str) -> InputUnreadableError:
    """A character YAML does not allow, located by line and column."""
    before = text[: error.position]
    line = before.count("\n") + 1
    column = error.position - (before.rfind("\n") + 1) + 1
    return InputUnreadableError(
        f"{source}:{line}:{column}: not valid YAML: the character #x{error.character:04x} "
        "is not allowed (a control character)"
    )


def parse_document(text: str, source: str, expected: str = "") -> Document:
    """Parse YAML text; raise InputUnreadableError when it is not a YAML mapping.

    `expected` names what the file should be, for the messages of an empty or list file.
    """
    expecting = f"; expected {expected}" if expected else ""
    try:
        # The reader checks every character in its constructor, before any parsing.
        loader = yaml.SafeLoader(text)
    except yaml.reader.ReaderError as error:
        raise _reader_error(error, text, source) from None
    try:
        root = loader.get_single_node()
        if root is None:
            raise InputUnreadableError(f"{source}: the file is empty{expecting}")
        builder = _Builder(source, loader)
        data = builder.build(root, ())
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        raise InputUnreadableError(f"{where}: not valid YAML: {error.problem}") from None
    except yaml.YAMLError as error:
        raise InputUnreadableError(f"{source}: not valid YAML: {error}") from None
    except RecursionError:
        raise InputUnreadableError(f"{source}: the YAML is nested too deeply") from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise InputUnreadableError(
            f"{source}: the top level is a {type(data).__name__}, not a mapping{expecting}"
        )
    return Document(source, data, builder.locations, builder.duplicates)


def read_text(path: str | Path) -> str:
    """Read a text file, turning every way it can be unreadable into InputUnreadableError."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputUnreadableError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputUnreadableError(f"{source}: is a directory, not a file") from None
    except OSError as error:
        raise InputUnreadableError(f"{source}: cannot be read ({error.strerror})") from None
    if b"\x00" in raw:
        raise InputUnreadableError(f"{source}: a binary file, not YAML text")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise InputUnreadableError(
            f"{source}: not UTF-8 text (byte {error.start}); save the file as UTF-8"
        ) from None


def load_document(path: str | Path, expected: str = "") -> Document:
    """Read and parse one YAML file; `expected` says what it should be (see parse_document)."""
    return parse_document(read_text(path), str(path), expected)


def shipped_directory() -> Path:
    """The package's directory of shipped models (a plain directory: the package is not zipped)."""
    return Path(str(resources.files("mmm_toolkit").joinpath("models")))


def shipped_names() -> list[str]:
    """The names of the shipped models, sorted."""
    return sorted(path.stem for path in shipped_directory().glob(f"*{MODEL_SUFFIX}"))


def resolve_model(reference: str | Path) -> Path:
    """A model file: `reference` itself when it exists, else the shipped model of that name.

    A reference with a directory part is a path only (read_text says it is missing).
    """
    path = Path(reference)
    if path.exists() or path.name != str(reference):
        return path
    shipped = shipped_directory() / f"{reference}{MODEL_SUFFIX}"
    if shipped.is_file():
        return shipped
    names = ", ".join(shipped_names()) or "none"
    raise InputUnreadableError(
        f"{reference}: no such file, nor a shipped model (shipped models: {names})"
    )


def load_model_document(reference: str | Path) -> Document:
    """Read and parse a model file, given by path or by the name of a shipped model."""
    return load_document(resolve_model(reference), MODEL_FILE)
