"""Entry points declared in a test, seen by `importlib.metadata` as if a package declared them.

The checkout's own entry points (pyproject.toml) are written as a dist-info directory on the
path of every test run and of its child processes (:func:`serve_checkout_entry_points`), so the
tests see the plug-ins the checkout declares even when the environment's installed metadata is
older (an editable install reads pyproject.toml only when it is installed).
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
import tomllib
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from importlib.metadata import Distribution, DistributionFinder
from pathlib import Path
from typing import Any


def _entry_points_text(groups: Mapping[str, Mapping[str, str]]) -> str:
    sections = (
        f"[{group}]\n" + "".join(f"{key} = {value}\n" for key, value in entries.items())
        for group, entries in groups.items()
    )
    return "\n".join(sections)


def _metadata_text(name: str) -> str:
    return f"Metadata-Version: 2.1\nName: {name}\nVersion: 0\n"


class DeclaredDistribution(Distribution):
    """A distribution made of its name and an entry_points.txt, nothing else."""

    def __init__(self, name: str, groups: Mapping[str, Mapping[str, str]]) -> None:
        self._name = name
        self._entry_points = _entry_points_text(groups)

    def read_text(self, filename: str) -> str | None:
        if filename == "METADATA":
            return _metadata_text(self._name)
        return self._entry_points if filename == "entry_points.txt" else None

    def locate_file(self, path: Any) -> Path:
        return Path(str(path))


class DeclaredFinder(DistributionFinder):
    """A meta path finder that finds no modules, only its one distribution."""

    def __init__(self, distribution: DeclaredDistribution) -> None:
        self.distribution = distribution

    def find_spec(self, *_args: object) -> None:
        return None

    def find_distributions(
        self, context: DistributionFinder.Context | None = None
    ) -> Iterator[Distribution]:
        name = None if context is None else context.name
        if name in (None, self.distribution.metadata["Name"]):
            yield self.distribution


def install(name: str, groups: Mapping[str, Mapping[str, str]]) -> DeclaredFinder:
    """Make `groups` ({group: {name: "module:object"}}) visible; undo with `uninstall`."""
    finder = DeclaredFinder(DeclaredDistribution(name, groups))
    sys.meta_path.insert(0, finder)
    return finder


def uninstall(finder: DeclaredFinder) -> None:
    sys.meta_path.remove(finder)


@contextmanager
def declared(name: str, groups: Mapping[str, Mapping[str, str]]) -> Iterator[None]:
    finder = install(name, groups)
    try:
        yield
    finally:
        uninstall(finder)


def pyproject_entry_points(pyproject: Path) -> dict[str, dict[str, str]]:
    """The `[project.entry-points]` tables of a pyproject.toml."""
    with pyproject.open("rb") as handle:
        project = tomllib.load(handle)["project"]
    groups: dict[str, dict[str, str]] = project.get("entry-points", {})
    return groups


def serve_checkout_entry_points(pyproject: Path) -> None:
    """Put a dist-info of the checkout's entry points first on the path, here and for child
    processes (PYTHONPATH); it is removed at exit."""
    folder = Path(tempfile.mkdtemp(prefix="mmm-entry-points-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    name = "mmm_toolkit_checkout"
    info = folder / f"{name}-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(_metadata_text(name), encoding="utf-8")
    groups = pyproject_entry_points(pyproject)
    (info / "entry_points.txt").write_text(_entry_points_text(groups), encoding="utf-8")
    sys.path.insert(0, str(folder))
    path = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(folder), *([path] if path else [])])
