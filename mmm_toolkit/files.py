"""Small input files beside a model: parameter sets, states, normalizations, step tables.

Every reader names the file (and the line where it can) in its errors.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from mmm_toolkit.errors import DataError, InputUnreadableError, ParameterError
from mmm_toolkit.spec.loader import Document, NodePath, load_document


def _numbers(document: Document, mapping: Any, path: NodePath, what: str) -> dict[str, float]:
    if not isinstance(mapping, dict):
        location = document.locate(path)
        raise ParameterError(f"{location}: {what} must be a mapping of id: number")
    result = {}
    for key, value in mapping.items():
        location = document.locate((*path, key))
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(
                f"{location}: the value of '{key}' must be a number, not {value!r}"
            )
        if not math.isfinite(value):
            raise ParameterError(f"{location}: the value of '{key}' must be finite")
        result[str(key)] = float(value)
    return result


def read_parameter_file(path: str | Path) -> dict[str, float]:
    """Parameter values by id: a flat mapping, or `parameters:` (and `thresholds:`) sections."""
    document = load_document(path)
    data = document.data
    if "parameters" not in data:
        return _numbers(document, data, (), "a parameter file")
    values = _numbers(document, data["parameters"], ("parameters",), "'parameters'")
    if "thresholds" in data:
        values.update(_numbers(document, data["thresholds"], ("thresholds",), "'thresholds'"))
    return values


def read_mapping_file(
    path: str | Path, what: str, section: tuple[str | int, ...] = ()
) -> dict[str, float]:
    """A mapping of id: number, such as an initial state or a normalization.

    With `section`, a file that has that section (e.g. a ground truth's `normalization` or
    `initial_states: {1: ...}`) is read there; a flat file is read whole.
    """
    document = load_document(path)
    node: Any = document.data
    if section and isinstance(node, dict) and section[0] in node:
        for index, key in enumerate(section):
            if not isinstance(node, dict) or key not in node:
                where = document.locate(section[:index])
                raise ParameterError(f"{where}: {what}: no entry '{key}' under this section")
            node = node[key]
        return _numbers(document, node, section, what)
    return _numbers(document, node, (), what)


def write_yaml(path: str | Path, data: dict[str, Any], header: str = "") -> None:
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    Path(path).write_text(comment + text, encoding="utf-8")


def read_table(path: str | Path) -> pd.DataFrame:
    """A CSV (or Parquet) table; unreadable files raise InputUnreadableError."""
    source = str(path)
    file = Path(path)
    if not file.is_file():
        raise InputUnreadableError(f"{source}: no such file")
    try:
        if file.suffix.lower() == ".parquet":
            return pd.read_parquet(file)
        return pd.read_csv(file)
    except (
        pd.errors.ParserError,
        pd.errors.EmptyDataError,
        UnicodeDecodeError,
        ValueError,
    ) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputUnreadableError(f"{source}: not a readable table ({first})") from None
    except OSError as error:
        raise InputUnreadableError(f"{source}: cannot be read ({error})") from None


def step_rows(table: pd.DataFrame, n_steps: int, source: str) -> dict[int, dict[str, float]]:
    """Per-step values from a table: row i is step i+1, or a `step` column (1-based) says which.

    Empty cells impose nothing; a row with no value is no reset.
    """
    if "step" in table.columns:
        steps = pd.to_numeric(table["step"], errors="coerce")
        if steps.isna().any() or not (steps == steps.round()).all():
            raise DataError(f"{source}: the 'step' column must hold whole step numbers")
        indices = steps.astype(int).to_numpy() - 1
        values = table.drop(columns=["step"])
    else:
        if len(table) != n_steps:
            raise DataError(
                f"{source}: {len(table)} rows for {n_steps} steps; add a 'step' column to give "
                "only some steps"
            )
        indices = np.arange(len(table))
        values = table
    numeric = values.apply(pd.to_numeric, errors="coerce")
    bad = numeric.isna() & values.notna()
    if bad.to_numpy().any():
        row, column = np.argwhere(bad.to_numpy())[0]
        raise DataError(
            f"{source}:{row + 2}: column '{values.columns[column]}' holds a non-number "
            f"{values.iat[row, column]!r}"
        )
    result: dict[int, dict[str, float]] = {}
    for index, (_, row_values) in zip(indices, numeric.iterrows(), strict=True):
        present = {str(k): float(v) for k, v in row_values.items() if not pd.isna(v)}
        if present:
            result[int(index)] = present
    return result


def read_range_file(path: str | Path, what: str) -> dict[str, tuple[float, float]]:
    """A mapping of id: [low, high] (finite numbers, low <= high), such as input ranges."""
    document = load_document(path)
    if not isinstance(document.data, dict):
        raise ParameterError(f"{document.locate(())}: {what} must be a mapping of id: [low, high]")
    result = {}
    for key, value in document.data.items():
        location = document.locate((key,))
        if not (
            isinstance(value, list)
            and len(value) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            and all(math.isfinite(v) for v in value)
        ):
            raise ParameterError(
                f"{location}: the range of '{key}' must be [low, high] with two finite numbers"
            )
        if value[0] > value[1]:
            raise ParameterError(f"{location}: the range of '{key}' runs from high to low")
        result[str(key)] = (float(value[0]), float(value[1]))
    return result
