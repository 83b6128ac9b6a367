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


#: The table formats the toolkit reads and writes, by file extension.
TABLE_SUFFIXES = (".csv", ".parquet")


def table_suffix(path: str | Path) -> str:
    """The table format of a file name (`.csv`, `.parquet`); DataError for another."""
    suffix = Path(path).suffix.lower()
    if suffix not in TABLE_SUFFIXES:
        raise DataError(f"{path}: unknown data file type (use {' or '.join(TABLE_SUFFIXES)})")
    return suffix


def write_table(frame: pd.DataFrame, path: str | Path) -> None:
    """Write a table as CSV or Parquet (by the extension), without the index.

    CSV prints every float exactly (it reads back bit for bit). A table of numbers goes
    through Arrow's CSV writer, an order of magnitude faster than pandas' cell-by-cell
    formatting; one with text through pandas, because Arrow would quote every text cell.
    """
    file = Path(path)
    suffix = table_suffix(file)
    try:
        if suffix == ".parquet":
            frame.to_parquet(file, index=False)
        elif _numbers_only(frame):
            _write_csv_by_arrow(frame, file)
        else:
            frame.to_csv(file, index=False)
    except OSError as error:
        raise DataError(f"{file}: cannot write: {error}") from error


def _numbers_only(frame: pd.DataFrame) -> bool:
    """Numeric and boolean columns only, under names that need no quotes."""
    plain = all(not set(str(name)) & set(',"\r\n') for name in frame.columns)
    return plain and all(
        pd.api.types.is_numeric_dtype(dtype) or pd.api.types.is_bool_dtype(dtype)
        for dtype in frame.dtypes
    )


def _write_csv_by_arrow(frame: pd.DataFrame, file: Path) -> None:
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    options = pa_csv.WriteOptions(quoting_style="none", quoting_header="none")
    pa_csv.write_csv(pa.Table.from_pandas(frame, preserve_index=False), file, options)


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
