"""What the Markdown reports share: numbers and tables."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np


def number(value: float | None, digits: int = 4) -> str:
    """`digits` significant digits; "-" for a missing or NaN value, "inf" for an infinite one."""
    if value is None or not np.isfinite(value):
        return "inf" if value is not None and np.isinf(value) else "-"
    return format(float(value), f".{digits}g")


def table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    """A pipe table, its lines; cells with | or line breaks escaped."""

    def cell(value: object) -> str:
        return str(value).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return lines
