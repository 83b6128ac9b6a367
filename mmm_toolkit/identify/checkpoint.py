"""Finished chunks of a stage's starts on disk, each under a fingerprint of its inputs.

A chunk is stored as ``<directory>/<stage>/<chunk number>.npz``: its StartResults and the
fingerprint (sha256) of everything its result depends on. A file whose fingerprint differs
from the inputs of the run at hand is stale and never reused; it is recomputed and replaced.
Files are written to a temporary name and renamed, so a fit killed while writing leaves
either the whole chunk or nothing.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import fields, is_dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from mmm_toolkit.errors import OutputError
from mmm_toolkit.identify.optimize import StartResults

_FIELDS = ("start", "z", "cost", "iterations", "evaluations")
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def fingerprint(*values: object) -> str:
    """sha256 (hex) of values made of arrays, numbers, strings, enums, dataclasses,
    mappings, sequences and plain objects (their attributes), in a canonical order."""
    digest = hashlib.sha256()
    for value in values:
        _feed(digest, value)
    return digest.hexdigest()


def _feed(digest: Any, value: object) -> None:
    if isinstance(value, np.ndarray | np.generic):
        array = np.ascontiguousarray(value)
        digest.update(f"array {array.dtype.str} {array.shape}:".encode())
        digest.update(array.tobytes())
    elif value is None or isinstance(value, str | bytes | bool | int | float | Enum):
        # repr of a float round-trips exactly; the type keeps 1 and 1.0 and "1" apart
        digest.update(f"{type(value).__name__} {value!r};".encode())
    elif is_dataclass(value) and not isinstance(value, type):
        digest.update(f"{type(value).__qualname__}(".encode())
        for field in fields(value):
            digest.update(f"{field.name}=".encode())
            _feed(digest, getattr(value, field.name))
        digest.update(b")")
    elif isinstance(value, Mapping):
        digest.update(f"mapping {len(value)}{{".encode())
        for key in sorted(value, key=repr):
            _feed(digest, key)
            _feed(digest, value[key])
        digest.update(b"}")
    elif isinstance(value, list | tuple):
        digest.update(f"sequence {len(value)}[".encode())
        for item in value:
            _feed(digest, item)
        digest.update(b"]")
    elif hasattr(value, "__dict__"):
        digest.update(f"{type(value).__qualname__}".encode())
        _feed(digest, vars(value))
    else:
        raise TypeError(f"cannot fingerprint a {type(value).__qualname__}")


class StageCheckpoints:
    """The checkpoint files of one stage."""

    def __init__(self, directory: Path, stage: str) -> None:
        self.folder = Path(directory) / (_UNSAFE.sub("_", stage) or "_")

    def path(self, chunk: int) -> Path:
        return self.folder / f"{chunk}.npz"

    def load(self, chunk: int, key: str) -> StartResults | None:
        """The chunk's results if a checkpoint with this fingerprint is there, else None."""
        path = self.path(chunk)
        try:
            with np.load(path, allow_pickle=False) as stored:
                if str(stored["fingerprint"]) != key:
                    return None
                return StartResults(*(np.array(stored[name]) for name in _FIELDS))
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            return None  # missing or unreadable: the chunk is run again

    def save(self, chunk: int, key: str, results: StartResults) -> None:
        path = self.path(chunk)
        temporary = None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(
                dir=self.folder, prefix=f".{chunk}.", suffix=".tmp", delete=False
            ) as handle:
                temporary = Path(handle.name)
                arrays = {name: getattr(results, name) for name in _FIELDS}
                np.savez(handle, fingerprint=np.array(key), **arrays)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(temporary, path)
        except OSError as error:
            if temporary is not None:
                temporary.unlink(missing_ok=True)
            raise OutputError(
                f"{path}: cannot write the checkpoint ({error.strerror or error}); "
                "give an output folder you can write to"
            ) from error
