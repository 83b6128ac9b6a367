"""Plug-ins: what installed packages add to the toolkit through entry points.

A package declares, in its pyproject.toml,

    [project.entry-points."mmm_toolkit.commands"]
    NAME = "package.module:register"    # register(subparsers) adds its `mmm` commands

    [project.entry-points."mmm_toolkit.checks"]
    NAME = "package.module:check"       # check(context) yields validation Problems

The chess context registers its `mmm chess` group this way; the core imports no plug-in.
"""

from __future__ import annotations

from importlib.metadata import EntryPoint, entry_points

from mmm_toolkit.errors import Location, Problem, Severity, warn

COMMANDS_GROUP = "mmm_toolkit.commands"
CHECKS_GROUP = "mmm_toolkit.checks"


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
