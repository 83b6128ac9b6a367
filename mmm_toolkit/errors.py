"""The typed exception hierarchy of the library; the CLI maps each class to an exit code."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum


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
        return f"{text} (fix: {self.fix})" if self.fix else text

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


class MMMError(Exception):
    """Base class of every error the toolkit raises on purpose."""

    exit_code = 1


class InputUnreadableError(MMMError):
    """A file that cannot be read at all: missing, binary, not YAML, not a mapping."""

    exit_code = 2


class SpecError(MMMError):
    """A model file with problems; carries every problem found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        errors = [p for p in problems if p.severity is Severity.ERROR]
        first = errors[0].as_text() if errors else "invalid model"
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        super().__init__(first + more)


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


class ContextError(MMMError):
    """A problem in a context plug-in's input (for example an invalid puzzle file)."""


class RobotError(MMMError):
    """A robot adapter that cannot be made: an unknown name, option or option value."""
