"""Robot adapters behind one small interface: speak, gesture, reward animation.

A session talks to its robot only through :class:`Robot`. Adapters never raise from
``say``, ``gesture`` or ``reward``: a robot that fails, hangs or disconnects is reported through
the adapter's ``log`` callable and the session goes on. :func:`make_robot` builds an adapter by
name; a missing optional dependency or a bad option is a :class:`~mmm_toolkit.errors.RobotError`
at that point, before the session starts.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Collection, Mapping
from typing import Protocol, TextIO

from mmm_toolkit.errors import RobotError

Log = Callable[[str], None]


class Robot(Protocol):
    """What a session may ask of a robot."""

    def say(self, text: str) -> None:
        """Speak ``text``."""

    def gesture(self, name: str) -> None:
        """Play the gesture called ``name`` (e.g. ``nod``, ``wave``)."""

    def reward(self) -> None:
        """Play the reward animation."""

    def close(self) -> None:
        """Release the connection; the robot is not used afterwards."""


def log_to_stderr(message: str) -> None:
    """The default log of an adapter: one line on stderr."""
    print(f"robot failure: {message}", file=sys.stderr, flush=True)


class ConsoleRobot:
    """A robot that writes what it would do to a text stream, one line per action."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream

    def _write(self, line: str) -> None:
        # Resolved per call so that a redirected sys.stdout (pytest's capsys, the CLI) is honoured.
        print(line, file=self._stream or sys.stdout, flush=True)

    def say(self, text: str) -> None:
        self._write(f"robot: {text}")

    def gesture(self, name: str) -> None:
        self._write(f"robot gesture: {name}")

    def reward(self) -> None:
        self._write("robot: reward")

    def close(self) -> None:
        """Nothing to release."""


ROBOT_NAMES = ("console", "naoqi")


def make_robot(name: str, *, log: Log | None = None, **options: str) -> Robot:
    """The adapter called ``name`` (one of :data:`ROBOT_NAMES`) with its string ``options``.

    ``console`` takes no options; ``naoqi`` takes those of
    :func:`mmm_toolkit.control.naoqi_robot.naoqi_settings`.
    """
    if name == "console":
        check_options(name, options, allowed=())
        return ConsoleRobot()
    if name == "naoqi":
        # Imported here so that only this adapter needs the optional ``qi`` package.
        from mmm_toolkit.control.naoqi_robot import make_naoqi_robot

        return make_naoqi_robot(log=log or log_to_stderr, **options)
    raise RobotError(f"unknown robot {name!r} (fix: use one of {', '.join(ROBOT_NAMES)})")


def check_options(name: str, options: Mapping[str, str], allowed: Collection[str]) -> None:
    """Raise :class:`RobotError` for an option of robot ``name`` that is not in ``allowed``."""
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        accepted = ", ".join(allowed) if allowed else "none"
        raise RobotError(
            f"robot {name!r} has no option {', '.join(unknown)} (fix: accepted options: {accepted})"
        )
