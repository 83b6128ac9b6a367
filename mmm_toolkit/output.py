"""Writing outputs safely: a temporary file in the same folder, renamed into place when complete.

A write that fails (a full disk, a bug, an interrupt) leaves an existing output as it was and
no temporary file behind; readers never see a half-written file.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

from mmm_toolkit.errors import OutputError


def _mode(target: Path) -> int:
    """The permissions the output gets: those of the file it replaces, else the umask's."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _cannot(target: Path, error: OSError) -> OutputError:
    return OutputError(f"{target}: cannot be written ({error.strerror or error})")


def write_atomically(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call `write(temporary)` on a new file beside `path`, then rename it to `path`.

    An OSError (an unwritable folder, a directory in the way) becomes OutputError; any other
    exception propagates. Either way the temporary file is removed and `path` is untouched.
    """
    target = Path(path)
    try:
        handle, name = tempfile.mkstemp(
            dir=target.parent, prefix=f".{target.name}.", suffix=".part"
        )
    except OSError as error:
        raise _cannot(target, error) from None
    os.close(handle)
    temporary = Path(name)
    try:
        write(temporary)
        temporary.chmod(_mode(target))
        os.replace(temporary, target)
    except OSError as error:
        raise _cannot(target, error) from None
    finally:
        temporary.unlink(missing_ok=True)
    return target


def write_text_atomically(path: str | Path, text: str) -> Path:
    """Write a UTF-8 text file by :func:`write_atomically`."""
    return write_atomically(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))
