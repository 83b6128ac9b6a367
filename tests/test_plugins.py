"""Plug-ins: commands and checks declared as entry points, and a core that knows no context."""

from __future__ import annotations

import argparse
import ast
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import REPO_ROOT, TINY_MODEL
from entry_points import declared, pyproject_entry_points

from mmm_toolkit.cli.main import main
from mmm_toolkit.errors import Problem
from mmm_toolkit.plugins import CHECKS_GROUP, COMMANDS_GROUP
from mmm_toolkit.validate.checks import Context, plugin_checks

PACKAGE = REPO_ROOT / "mmm_toolkit"
CORE = [p for p in PACKAGE.rglob("*.py") if "contexts" not in p.relative_to(PACKAGE).parts]


def register_hello(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """A plug-in command: `mmm hello` exits 7."""
    subparsers.add_parser("hello").set_defaults(func=lambda _args: 7)


def check_no_emotions(ctx: Context) -> Iterator[Problem]:
    """A plug-in check: every emotion is an error."""
    for variable_id in ctx.spec.variables:
        if variable_id.startswith("emotion."):
            yield ctx.problem("plugin.no-emotions", ("variables", variable_id), "no emotions")


def test_the_checkout_declares_the_chess_commands_as_an_entry_point() -> None:
    groups = pyproject_entry_points(REPO_ROOT / "pyproject.toml")
    assert groups[COMMANDS_GROUP] == {"chess": "mmm_toolkit.contexts.chess.commands:register"}


def test_a_declared_command_is_added_to_mmm() -> None:
    with declared("hello-plugin", {COMMANDS_GROUP: {"hello": "test_plugins:register_hello"}}):
        assert main(["hello"]) == 7
    with pytest.raises(SystemExit):  # without the plug-in, argparse knows no such command
        main(["hello"])


def test_a_plugin_that_does_not_load_is_left_out_with_a_warning(
    capsys: pytest.CaptureFixture[str],
) -> None:
    broken = {COMMANDS_GROUP: {"broken": "no_such_module_anywhere:register"}}
    with declared("broken-plugin", broken):
        assert main(["chess", "puzzles", str(REPO_ROOT / "no.csv")]) == 2
    err = capsys.readouterr().err.splitlines()
    expected = (
        "mmm: entry point broken = no_such_module_anywhere:register: warning [plugin.not-loaded]"
    )
    assert err[0].startswith(expected)
    assert "ModuleNotFoundError" in err[0] and "fix:" in err[0]
    assert err[1].startswith("mmm chess: ")  # the chess plug-in still ran


def test_a_declared_check_runs_in_validation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_MODEL, encoding="utf-8")
    plugin_checks.cache_clear()
    try:
        checks = {CHECKS_GROUP: {"no-emotions": "test_plugins:check_no_emotions"}}
        with declared("check-plugin", checks):
            assert main(["validate", str(path)]) == 1
        out = capsys.readouterr().out
        assert "error [plugin.no-emotions] no emotions" in out
    finally:
        plugin_checks.cache_clear()
    assert main(["validate", str(path)]) == 0


def test_the_core_imports_no_context() -> None:
    for path in CORE:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            for name in names:
                assert not name.startswith(("mmm_toolkit.contexts", "chess")), (path, name)


def test_the_core_has_no_puzzle_words_but_the_former_column_name() -> None:
    found = [
        (path.relative_to(PACKAGE).as_posix(), line.strip())
        for path in CORE
        for line in path.read_text(encoding="utf-8").splitlines()
        if re.search("puzzle", line, re.IGNORECASE)
    ]
    assert found == [
        ("data/sessions.py", "it ``puzzle``, its name before, are read with a note)"),
        ("data/sessions.py", 'FORMER_EPISODE_COLUMN = "puzzle"'),
    ]


def test_no_private_argparse_actions() -> None:
    """Commands are added through register(subparsers) only. The CLI reference alone reads
    the built parser's actions: argparse has no public way to list sub-commands."""
    readers = {PACKAGE / "cli" / "reference.py"}
    for path in set(PACKAGE.rglob("*.py")) - readers:
        assert "._actions" not in path.read_text(encoding="utf-8"), path
