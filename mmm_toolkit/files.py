"""Small input files beside a model: parameter sets, states, normalizations, step tables.

Every reader names the file (and the line, or the row and column, where it can) in its errors.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
import yaml

from mmm_toolkit.errors import (
    DataError,
    InputUnreadableError,
    Location,
    ParameterError,
    Problem,
    Severity,
    describe,
    suggestion,
    warn,
)
from mmm_toolkit.output import write_atomically, write_text_atomically
from mmm_toolkit.spec.loader import Document, NodePath, load_document

if TYPE_CHECKING:
    from mmm_toolkit.compile.model import CompiledModel

#: Ids listed in one note before "and N more".
_IDS_SHOWN = 5
PARAMETER_FILE = "a parameter file (a mapping of parameter id: number)"
#: The sections of a parameter file that hold values (a flat file has none).
PARAMETER_SECTIONS = ("parameters", "thresholds")
#: The section by which a simulated participant's ground truth (truth.yaml) is known: it keeps
#: its record (seed, normalization, initial states, ...) beside the parameter sections.
TRUTH_SECTION = "participant"


@dataclass(frozen=True)
class NumberFile:
    """Numbers by id read from one YAML file, and where each id is written."""

    source: str
    values: dict[str, float]
    locations: dict[str, Location]

    def where(self, key: str) -> Location:
        return self.locations.get(key, Location(self.source))


def finite_number(value: Any) -> float | None:
    """The value as a finite float, or None when it is not a number or not finite."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the largest float
        return None
    return number if math.isfinite(number) else None


def _numbers(document: Document, mapping: Any, path: NodePath, what: str) -> NumberFile:
    if not isinstance(mapping, dict):
        location = document.locate(path)
        raise ParameterError(f"{location}: {what} must be a mapping of id: number")
    for key_path, location in document.duplicate_keys:
        if key_path[:-1] == path:
            raise ParameterError(
                f"{location}: '{key_path[-1]}' is given twice; remove one of the two"
            )
    values, locations = {}, {}
    for key, value in mapping.items():
        location = document.locate((*path, key))
        number = finite_number(value)
        if number is None:
            kind = "a finite number" if isinstance(value, int | float) else "a number"
            raise ParameterError(
                f"{location}: the value of '{key}' must be {kind}, not {describe(value)}"
            )
        values[str(key)] = number
        locations[str(key)] = location
    return NumberFile(document.source, values, locations)


def read_parameters(path: str | Path) -> NumberFile:
    """Parameter values by id: a flat mapping, or `parameters:` (and `thresholds:`) sections."""
    document = load_document(path, PARAMETER_FILE)
    data = document.data
    if "parameters" not in data:
        return _numbers(document, data, (), "a parameter file")
    _check_sections(document)
    values = _numbers(document, data["parameters"], ("parameters",), "'parameters'")
    if "thresholds" not in data:
        return values
    thresholds = _numbers(document, data["thresholds"], ("thresholds",), "'thresholds'")
    for key in set(values.values) & set(thresholds.values):
        raise ParameterError(f"{thresholds.where(key)}: '{key}' is given in both sections")
    return NumberFile(
        document.source,
        {**values.values, **thresholds.values},
        {**values.locations, **thresholds.locations},
    )


def _check_sections(document: Document) -> None:
    """Every top-level key of a parameter file with sections is a known section (a ground
    truth's record aside)."""
    if TRUTH_SECTION in document.data:
        return
    for key in document.data:
        if key not in PARAMETER_SECTIONS:
            raise ParameterError(
                f"{document.locate((key,))}: unknown section '{key}' in a parameter file"
                f"{suggestion(str(key), PARAMETER_SECTIONS)}; the values go under "
                "'parameters' and 'thresholds' (fix: move them there, or remove the section)"
            )


def read_parameter_file(path: str | Path) -> dict[str, float]:
    """The values of :func:`read_parameters`."""
    return read_parameters(path).values


def read_numbers(path: str | Path, what: str, section: tuple[str | int, ...] = ()) -> NumberFile:
    """A mapping of id: number, such as an initial state or a normalization.

    With `section`, a file that has that section (e.g. a ground truth's `normalization` or
    `initial_states: {1: ...}`) is read there; a flat file is read whole.
    """
    document = load_document(path, f"{what} (a mapping of id: number)")
    node: Any = document.data
    if section and isinstance(node, dict) and section[0] in node:
        for index, key in enumerate(section):
            if not isinstance(node, dict) or key not in node:
                where = document.locate(section[:index])
                raise ParameterError(f"{where}: {what}: no entry '{key}' under this section")
            node = node[key]
        return _numbers(document, node, section, what)
    return _numbers(document, node, (), what)


def read_mapping_file(
    path: str | Path, what: str, section: tuple[str | int, ...] = ()
) -> dict[str, float]:
    """The values of :func:`read_numbers`."""
    return read_numbers(path, what, section).values


# --- numbers that must fit the model ---------------------------------------------------------


def parameter_theta(
    model: CompiledModel, numbers: NumberFile, base_ids: Collection[str] = ()
) -> np.ndarray:
    """theta from a parameter file: every id known, every estimated one given, inside bounds.

    `base_ids` are the parameters of the model without its variants: a file for the base
    model is read under a variant that removes some of them, which are ignored with a note.
    A value outside the model's bounds is an error, not a warning: the bounds are the values
    the researcher admits, so such a file is for another version of the model or mistyped.
    """
    known = {p.id: p for p in model.parameters}
    numbers = _without_removed(model, numbers, set(base_ids) - set(known))
    for key in numbers.values:
        if key not in known:
            raise ParameterError(
                f"{numbers.where(key)}: '{key}' is not a parameter of model '{model.name}'"
                f"{suggestion(key, known)}"
            )
    missing = [pid for pid in model.estimated_ids if pid not in numbers.values]
    if missing:
        more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        raise ParameterError(
            f"{numbers.source}: no value for the estimated parameter '{missing[0]}'{more} of "
            f"model '{model.name}'; add them (`mmm params` lists every id)"
        )
    for key, value in numbers.values.items():
        info = known[key]
        if info.estimate and not info.lower <= value <= info.upper:
            raise ParameterError(
                f"{numbers.where(key)}: '{key}' = {value:g} lies outside its bounds "
                f"[{info.lower:g}, {info.upper:g}] in the model; correct the value, or widen "
                "the bounds in the model"
            )
    return model.parameter_vector(numbers.values)


def _without_removed(model: CompiledModel, numbers: NumberFile, removed: set[str]) -> NumberFile:
    """`numbers` without the ids the model's variants removed, and a note naming them."""
    ignored = [key for key in numbers.values if key in removed]
    if not ignored:
        return numbers
    variants = ", ".join(model.variant_names)
    shown = ", ".join(f"'{key}'" for key in ignored[:_IDS_SHOWN])
    more = f" and {len(ignored) - _IDS_SHOWN} more" if len(ignored) > _IDS_SHOWN else ""
    warn(
        Problem(
            Severity.WARNING,
            "params.removed-by-variant",
            numbers.where(ignored[0]),
            f"{len(ignored)} parameter(s) of the base model are not in the model with "
            f"variant(s) {variants} and are ignored: {shown}{more}",
            "remove them from the file, or write a file for the variant(s) with `mmm params "
            f"MODEL {' '.join(f'--variant {v}' for v in model.variant_names)} --template`",
        )
    )
    kept = {k: v for k, v in numbers.values.items() if k not in removed}
    return NumberFile(numbers.source, kept, {k: numbers.locations[k] for k in kept})


def check_ids(numbers: NumberFile, allowed: Collection[str], what: str) -> None:
    """Every id of the file is one of `allowed` (`what` names them, e.g. 'a state')."""
    for key in numbers.values:
        if key not in allowed:
            raise ParameterError(
                f"{numbers.where(key)}: '{key}' is not {what} of the model"
                f"{suggestion(key, allowed)}"
            )


def check_positive(numbers: NumberFile, what: str) -> None:
    for key, value in numbers.values.items():
        if value <= 0:
            raise ParameterError(
                f"{numbers.where(key)}: {what} of '{key}' must be positive, not {value:g}"
            )


# --- tables ----------------------------------------------------------------------------------


def write_yaml(path: str | Path, data: dict[str, Any], header: str = "") -> None:
    """A YAML output with `header` as comment lines, written atomically."""
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    write_text_atomically(path, comment + text)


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
    suffix = table_suffix(path)

    def write(temporary: Path) -> None:
        if suffix == ".parquet":
            frame.to_parquet(temporary, index=False)
        elif _numbers_only(frame):
            _write_csv_by_arrow(frame, temporary)
        else:
            frame.to_csv(temporary, index=False)

    write_atomically(path, write)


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


def read_table(path: str | Path, what: str = "a table") -> pd.DataFrame:
    """A CSV (or Parquet) table; unreadable files raise InputUnreadableError saying `what`."""
    return read_frame(path, what, pd.read_csv)


def read_frame(
    path: str | Path, what: str, read_csv: Callable[[Path], pd.DataFrame]
) -> pd.DataFrame:
    """A table by `read_csv`, or Parquet for a `.parquet` file; InputUnreadableError saying
    that the file was expected to be `what` when it cannot be read."""
    source = str(path)
    file = Path(path)
    parquet = file.suffix.lower() == ".parquet"
    expected = f"expected {what} as {'Parquet' if parquet else 'CSV with a header row'}"
    if not file.is_file():
        raise InputUnreadableError(f"{source}: no such file")
    try:
        return pd.read_parquet(file) if parquet else read_csv(file)
    except pd.errors.EmptyDataError:
        raise InputUnreadableError(f"{source}: the file is empty; {expected}") from None
    except UnicodeDecodeError as error:
        raise InputUnreadableError(
            f"{source}: not UTF-8 text (byte {error.start}); {expected}"
        ) from None
    except (pd.errors.ParserError, ValueError, OSError) as error:
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputUnreadableError(f"{source}: not readable ({first}); {expected}") from None


#: Words a table cell may hold for a boolean (any case, around spaces ignored): 1 or 0.
BOOLEAN_WORDS = {"true": 1.0, "yes": 1.0, "false": 0.0, "no": 0.0}
#: How a fix names what a number cell may hold.
NUMBER_CELL = "a number (decimal point '.'; a boolean as 0/1, true/false or yes/no)"


def cell_numbers(column: pd.Series) -> pd.Series:
    """A column as float64 (vectorized): the BOOLEAN_WORDS as 1 and 0, other text that is not
    a number NaN."""
    if pd.api.types.is_bool_dtype(column) or pd.api.types.is_numeric_dtype(column):
        return column.astype("float64")
    words = column.astype("string").str.strip().str.lower().map(BOOLEAN_WORDS)
    numbers = pd.to_numeric(column.where(words.isna(), words), errors="coerce")
    return numbers.astype("float64")


def _numeric(values: pd.DataFrame, source: str, lines: Sequence[int]) -> pd.DataFrame:
    """The cells as numbers; text that is not one, or a number that is not finite, is located.

    Empty cells stay NaN; the BOOLEAN_WORDS are 1 and 0.
    """
    numeric = pd.DataFrame({name: cell_numbers(values[name]) for name in values.columns})
    bad = (numeric.isna() & values.notna()) | np.isinf(numeric)
    if bad.to_numpy().any():
        row, column = np.argwhere(bad.to_numpy())[0]
        raise DataError(
            f"{source}:{lines[row]}: column '{values.columns[column]}' holds "
            f"{describe(values.iat[row, column])}, not a finite number (fix: write "
            f"{NUMBER_CELL}, or leave the cell empty if unknown)"
        )
    return numeric


def row_lines(table: pd.DataFrame) -> list[int]:
    """The line of each row in a CSV file read whole: the header is line 1."""
    return [int(i) + 2 for i in range(len(table))]


def step_rows(
    table: pd.DataFrame,
    n_steps: int,
    source: str,
    columns: Collection[str] | None = None,
) -> dict[int, dict[str, float]]:
    """Per-step values from a table: row i is step i+1, or a `step` column (1-based) says which.

    Empty cells impose nothing; a row with no value is no reset. `columns`, when given, are
    the only value columns allowed.
    """
    lines = row_lines(table)
    values = table.drop(columns=["step"]) if "step" in table.columns else table
    for name in values.columns:
        if columns is not None and str(name) not in columns:
            raise DataError(
                f"{source}:1: column '{name}' is not a state of the model"
                f"{suggestion(str(name), columns)}"
            )
    if "step" in table.columns:
        steps = _numeric(table[["step"]], source, lines)["step"]
        for row, step in enumerate(steps):
            if not (step == round(step) and 1 <= step <= n_steps):
                raise DataError(
                    f"{source}:{lines[row]}: step {describe(table['step'].iat[row])} is not "
                    f"a whole step number in 1..{n_steps}"
                )
        indices = steps.astype(int).to_numpy() - 1
    else:
        if len(table) != n_steps:
            raise DataError(
                f"{source}: {len(table)} rows for {n_steps} steps; add a 'step' column to give "
                "only some steps"
            )
        indices = np.arange(len(table))
    numeric = _numeric(values, source, lines)
    result: dict[int, dict[str, float]] = {}
    for index, (_, row_values) in zip(indices, numeric.iterrows(), strict=True):
        present = {str(k): float(v) for k, v in row_values.items() if not pd.isna(v)}
        if present:
            result[int(index)] = present
    return result


def check_inputs(
    model: CompiledModel, table: pd.DataFrame, source: str, lines: Sequence[int] | None = None
) -> None:
    """The inputs table fits the model: a column per input it reads, finite numbers in it.

    `lines` are the file lines of the rows (default: the rows of a whole CSV file). Only
    keep_last inputs may have empty cells (perceptual access holds the last captured value).
    """
    lines = row_lines(table) if lines is None else lines
    if table.empty:
        raise DataError(f"{source}: the table has no rows; give one row per step")
    table_inputs = model.inputs
    for column, input_id in enumerate(table_inputs.ids):
        short = input_id.partition(".")[2]
        name = input_id if input_id in table.columns else short
        if name not in table.columns:
            if table_inputs.read[column]:
                raise DataError(
                    f"{source}:1: no column '{input_id}' (or '{short}'), an input model "
                    f"'{model.name}' reads; add the column"
                )
            continue
        numeric = _numeric(table[[name]], source, lines)[name]
        if not table_inputs.keep_last[column] and numeric.isna().any():
            row = int(np.flatnonzero(numeric.isna().to_numpy())[0])
            raise DataError(
                f"{source}:{lines[row]}: column '{name}' is empty; only inputs with "
                "access: keep_last may have gaps"
            )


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
