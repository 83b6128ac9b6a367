"""A tidy session file written row by row, each row on disk the moment it is complete."""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from contextlib import suppress
from pathlib import Path

from mmm_toolkit.errors import DataError


class RowWriter:
    """Appends rows to a CSV file (header once), each flushed and synced as it is written."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.rows_written = 0
        fresh = not path.exists() or path.stat().st_size == 0
        if not fresh:
            check_header(path, self.columns)
        self._file = path.open("a", encoding="utf-8", newline="")
        if fresh:
            self._write_line(self.columns)

    def write(self, row: dict[str, object]) -> None:
        unknown = set(row) - set(self.columns)
        if unknown:
            raise DataError(f"row has columns outside the file: {', '.join(sorted(unknown))}")
        self._write_line([_cell(row.get(c, math.nan)) for c in self.columns])
        self.rows_written += 1

    def _write_line(self, cells: Sequence[str]) -> None:
        # One write call per line: an interrupt cannot leave half a row in the file.
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(cells)
        self._file.write(buffer.getvalue())
        self._file.flush()
        with suppress(OSError):  # not every file supports fsync; the flush is what matters
            os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def _cell(value: object) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def check_header(path: Path, columns: Sequence[str]) -> None:
    """Raise DataError unless the CSV at `path` has exactly these columns."""
    with path.open(encoding="utf-8", newline="") as handle:
        header = next(csv.reader(handle), [])
    if header != list(columns):
        raise DataError(
            f"{path}: its columns are not those of this session ({len(header)} vs "
            f"{len(columns)}; first difference near "
            f"{next((h for h, c in zip(header, columns, strict=False) if h != c), '?')!r}); "
            "write to a new file"
        )
