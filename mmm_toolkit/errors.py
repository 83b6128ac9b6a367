"""The typed exception hierarchy of the library; the CLI maps each class to an exit code."""

from __future__ import annotations

import difflib
import re
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from enum import StrEnum

#: A run of this many characters without a space is cut in messages (a huge id or cell).
_LONGEST_WORD = 120
_WORD = re.compile(rf"\S{{{_LONGEST_WORD + 1},}}")


def shorten_words(text: str) -> str:
    """`text` with every over-long run of non-space characters cut in its middle."""
    half = _LONGEST_WORD // 2 - 2
    return _WORD.sub(lambda m: f"{m[0][:half]}...{m[0][-half:]}", text)


def suggestion(word: str, candidates: Iterable[str]) -> str:
    """' (did you mean ...?)' with the closest of `candidates`, or nothing."""
    close = difflib.get_close_matches(word, list(candidates), n=2, cutoff=0.8)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"


@dataclass(frozen=True)
class Location:
    """A place in an input file; line and column are 1-based, 0 when unknown."""

    file: str
    line: int = 0
    column: int = 0

    def __str__(self) -> str:
        if self.line <= 0:
            return self.file
        if self.column <= 0:
            return f"{self.file}:{self.line}"
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True)
class Problem:
    """One finding of validation: where, what check, what is wrong and how to fix it."""

    severity: Severity
    check: str
    location: Location
    message: str
    fix: str = ""
    path: tuple[str | int, ...] = field(default=())

    def as_text(self) -> str:
        text = f"{self.location}: {self.severity.value} [{self.check}] {self.message}"
        return shorten_words(f"{text} (fix: {self.fix})" if self.fix else text)

    def as_dict(self) -> dict[str, object]:
        return {
            "severity": self.severity.value,
            "check": self.check,
            "file": self.location.file,
            "line": self.location.line,
            "column": self.location.column,
            "path": ".".join(str(p) for p in self.path),
            "message": self.message,
            "fix": self.fix,
        }


def describe(value: object, limit: int = 40) -> str:
    """A value as a message shows it: its repr, cut to `limit` characters (a cell can be huge)."""
    text = repr(value.item() if hasattr(value, "item") and callable(value.item) else value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def summary(problems: list[Problem]) -> str:
    """One line for many problems: the first error, and how many more there are."""
    errors = [p for p in problems if p.severity is Severity.ERROR] or problems
    if not errors:
        return "invalid input"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return errors[0].as_text() + more


class MMMWarning(UserWarning):
    """A finding in the input that does not stop the command; the CLI prints it on one line.

    Made by :func:`warn` from a Problem: the place, the check, the message and the fix.
    """


def warn(problem: Problem) -> None:
    """Report a problem that does not stop the command (a warning) through `warnings`."""
    warnings.warn(MMMWarning(problem.as_text()), stacklevel=3)


class MMMError(Exception):
    """Base class of every error the toolkit raises on purpose."""

    exit_code = 1

    def one_line(self) -> str:
        """The message as the command line prints it: a single line."""
        lines = (line.strip() for line in str(self).splitlines())
        return shorten_words("; ".join(line for line in lines if line))


class ProblemsError(MMMError):
    """An input with located problems; carries every one, and prints the first on one line."""

    problems: list[Problem]

    def one_line(self) -> str:
        return summary(self.problems)


class InputUnreadableError(MMMError):
    """A file that cannot be read at all: missing, binary, not YAML, not a mapping."""

    exit_code = 2


class SpecError(ProblemsError):
    """A model file with problems; carries every problem found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        super().__init__(summary(problems))


class OutputError(MMMError):
    """An output that cannot be written: an unsupported format or an unwritable path."""


class VariantError(MMMError):
    """An unknown variant name or an overlay that cannot be applied."""


class CompileError(MMMError):
    """A valid spec that the compiler cannot lower (should be rare: validation catches most)."""


class ParameterError(MMMError):
    """A parameter file or vector that does not fit the compiled model."""


class DataError(MMMError):
    """Interaction data that is missing, malformed or does not fit the model."""


class DependencyError(MMMError):
    """An optional dependency that a command needs is not installed."""


class ContextError(MMMError):
    """A problem in a context plug-in's own input (for example a file only the plug-in reads)."""


class RobotError(MMMError):
    """A robot adapter that cannot be made: an unknown name, option or option value."""
