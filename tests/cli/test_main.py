"""The error boundary of `mmm`: library errors, interrupts and bugs become exit codes."""

from __future__ import annotations

import argparse

import pytest

from mmm_toolkit.cli import main as cli
from mmm_toolkit.errors import InputUnreadableError


def _command(error: BaseException) -> argparse.Namespace:
    def handler(_: argparse.Namespace) -> int:
        raise error

    return argparse.Namespace(func=handler, command="schema")


def test_a_bug_is_one_line_and_exit_70(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("MMM_DEBUG", raising=False)
    assert cli.dispatch(_command(ZeroDivisionError("boom"))) == cli.INTERNAL_ERROR
    error = capsys.readouterr().err
    assert error.count("\n") == 1
    assert "internal error (ZeroDivisionError: boom)" in error and "Traceback" not in error


def test_debug_shows_the_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MMM_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        cli.dispatch(_command(ZeroDivisionError("boom")))


def test_library_errors_keep_their_exit_code(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.dispatch(_command(InputUnreadableError("x.yaml: no such file"))) == 2
    assert capsys.readouterr().err == "mmm schema: x.yaml: no such file\n"


def test_interrupt_is_exit_130(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.dispatch(_command(KeyboardInterrupt())) == 130
    assert "interrupted" in capsys.readouterr().err


def test_no_command_prints_help_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 2
    assert "usage: mmm" in capsys.readouterr().err
