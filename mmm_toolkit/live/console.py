"""Lines typed in a terminal and text written back, for live sessions."""

from __future__ import annotations

import io
import os
import select
from typing import IO, Protocol, TextIO


class LineReader(Protocol):
    """Where the typed lines come from."""

    def read_line(self, timeout: float | None = None) -> str | None:
        """The next line without its end; None if `timeout` seconds pass; EOFError at the end."""

    def discard_pending(self) -> None:
        """Drop a line being typed (its start must not become the answer to a question)."""


def _fileno(stream: IO[str]) -> int | None:
    try:
        return stream.fileno() if os.name == "posix" else None
    except (OSError, ValueError, io.UnsupportedOperation):
        return None


class StreamReader:
    """Lines from a text stream; on a POSIX file descriptor a read can time out.

    The descriptor is read directly (select + os.read with our own buffer): the stream's buffer
    would hide lines from select.
    """

    def __init__(self, stream: IO[str]) -> None:
        self._stream = stream
        self._fd = _fileno(stream)
        self._pending = b""

    def read_line(self, timeout: float | None = None) -> str | None:
        if self._fd is None:
            line = self._stream.readline()
            if not line:
                raise EOFError
            return line.rstrip("\r\n")
        return self._read_fd(self._fd, timeout)

    def _read_fd(self, fd: int, timeout: float | None) -> str | None:
        while b"\n" not in self._pending:
            ready, _, _ = select.select([fd], [], [], None if timeout is None else max(timeout, 0))
            if not ready:
                return None
            chunk = os.read(fd, 4096)
            if not chunk:
                if not self._pending:
                    raise EOFError
                chunk = b"\n"  # end of input after an unterminated line: take it as a line
            self._pending += chunk
        line, _, self._pending = self._pending.partition(b"\n")
        return line.decode("utf-8", "replace").rstrip("\r")

    def discard_pending(self) -> None:
        self._pending = b""
        if self._fd is not None and os.isatty(self._fd):
            import termios

            termios.tcflush(self._fd, termios.TCIFLUSH)


class Console:
    """Text out, lines in."""

    def __init__(self, reader: LineReader, out: TextIO) -> None:
        self.reader = reader
        self.out = out

    def say(self, text: str = "") -> None:
        self.out.write(text + "\n")
        self.out.flush()

    def ask(self, prompt: str, timeout: float | None = None) -> str | None:
        self.out.write(prompt)
        self.out.flush()
        return self.reader.read_line(timeout)

    def read(self, prompt: str) -> str:
        line = self.ask(prompt)
        assert line is not None  # no timeout given
        return line
