"""Plug-ins: what installed packages add to the toolkit through entry points.

A package declares, in its pyproject.toml,

    [project.entry-points."mmm_toolkit.commands"]
    NAME = "package.module:register"    # register(subparsers) adds its `mmm` commands

    [project.entry-points."mmm_toolkit.checks"]
    NAME = "package.module:check"       # check(context) yields validation Problems

The chess context registers its `mmm chess` group this way; the core imports no plug-in.
A context in Python is found by name instead: :func:`load_context` imports
``mmm_toolkit.contexts.<name>.simulation`` when a model's context asks for it.
"""

from __future__ import annotations

import re
from importlib import import_module
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING

from mmm_toolkit.errors import ContextError, Location, Problem, Severity, warn

if TYPE_CHECKING:
    from mmm_toolkit.participants import Environment
    from mmm_toolkit.protocol import Protocol

COMMANDS_GROUP = "mmm_toolkit.commands"
CHECKS_GROUP = "mmm_toolkit.checks"
_CONTEXT_NAME = re.compile(r"[a-z_][a-z0-9_]*")


def declared(group: str) -> list[EntryPoint]:
    """The entry points of `group`, one per name (the first found wins), in name order."""
    by_name: dict[str, EntryPoint] = {}
    for entry in entry_points(group=group):
        by_name.setdefault(entry.name, entry)
    return [by_name[name] for name in sorted(by_name)]


def loaded(group: str) -> list[object]:
    """The objects the entry points of `group` name; one that does not load is left out,
    with a warning naming it (a broken plug-in must not stop the rest of the toolkit)."""
    objects = []
    for entry in declared(group):
        try:
            objects.append(entry.load())
        except Exception as error:  # any error of foreign code: the plug-in is skipped
            warn(
                Problem(
                    Severity.WARNING,
                    "plugin.not-loaded",
                    Location(f"entry point {entry.name} = {entry.value}"),
                    f"plug-in of {group} not loaded ({type(error).__name__}: {error})",
                    "reinstall or uninstall the package that declares it",
                )
            )
    return objects


def load_context(name: str) -> tuple[Environment, Protocol]:
    """The environment and default protocol of `mmm_toolkit.contexts.<name>.simulation`."""
    if not _CONTEXT_NAME.fullmatch(name):
        raise ContextError(f"'{name}' is not a context name (lower-case letters, digits, _)")
    module_name = f"mmm_toolkit.contexts.{name}.simulation"
    try:
        module = import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is None or not module_name.startswith(error.name):
            raise
        raise ContextError(
            f"context '{name}' has no simulated participants ({module_name} not found)"
        ) from None
    factory, protocol = (
        getattr(module, "environment", None),
        getattr(module, "default_protocol", None),
    )
    if not (callable(factory) and callable(protocol)):
        raise ContextError(f"{module_name} lacks environment() and default_protocol()")
    return factory(), protocol()
