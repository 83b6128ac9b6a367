"""Input values against the model's declarations: each input's type and range.

A value off its declaration does not stop a command (the data may be right and the model's
range too narrow): it is a warning naming the file, the column, the lines and the fix.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from mmm_toolkit.errors import Location, Problem, Severity, warn
from mmm_toolkit.files import cell_numbers
from mmm_toolkit.spec.model import ModelSpec, Variable, VariableType

#: Lines listed in one warning before "...".
_MAX_LINES_SHOWN = 5

Rule = Callable[[np.ndarray], np.ndarray]  # finite values -> mask of the values off the rule


def input_value_problems(
    table: pd.DataFrame, spec: ModelSpec, source: str, lines: Sequence[int]
) -> list[Problem]:
    """Warnings for input values off their declared type or range, one per input and rule.

    Columns are named `input.<name>` or `<name>`; `lines` are the file lines of the rows.
    Empty cells and text are left to the checks of the format.
    """
    problems = []
    for variable_id, variable in spec.variables.items():
        if not variable_id.startswith("input."):
            continue
        short = variable_id.partition(".")[2]
        name = variable_id if variable_id in table.columns else short
        if name not in table.columns:
            continue
        values = cell_numbers(table[name]).to_numpy(dtype=np.float64)
        for check, what, fix, rule in _rules(variable_id, variable):
            off = np.isfinite(values) & rule(np.nan_to_num(values))
            if off.any():
                problems.append(_problem(source, lines, name, values, off, check, what, fix))
    return problems


def warn_input_values(
    table: pd.DataFrame, spec: ModelSpec, source: str, lines: Sequence[int]
) -> None:
    """Show :func:`input_value_problems` as warnings (the command goes on)."""
    for problem in input_value_problems(table, spec, source, lines):
        warn(problem)


def _rules(variable_id: str, variable: Variable) -> list[tuple[str, str, str, Rule]]:
    """(check, what the values are not, fix, rule) for each declaration of the input."""
    where = f"'{variable_id}' in the model file"
    rules: list[tuple[str, str, str, Rule]] = []
    if variable.type is VariableType.BOOLEAN:
        rules.append(
            (
                "data.input-type",
                "not 0 or 1 (the input is boolean)",
                f"write 0/1, true/false or yes/no, or declare {where} as not boolean",
                lambda v: (v != 0) & (v != 1),
            )
        )
    elif variable.type is VariableType.INTEGER:
        rules.append(
            (
                "data.input-type",
                "not whole (the input is integer)",
                f"write whole numbers, or declare {where} as continuous",
                lambda v: v % 1 != 0,
            )
        )
    low, high = variable.range if variable.range is not None else (None, None)
    if low is not None or high is not None:
        shown = f"[{'' if low is None else f'{low:g}'}, {'' if high is None else f'{high:g}'}]"
        lo = -np.inf if low is None else low
        hi = np.inf if high is None else high
        rules.append(
            (
                "data.input-range",
                f"outside the declared range {shown}",
                f"correct the values, or widen the range of {where}",
                lambda v: (v < lo) | (v > hi),
            )
        )
    return rules


def _problem(
    source: str,
    lines: Sequence[int],
    name: str,
    values: np.ndarray,
    off: np.ndarray,
    check: str,
    what: str,
    fix: str,
) -> Problem:
    rows = [int(i) for i in np.flatnonzero(off)]
    shown = ", ".join(str(lines[i]) for i in rows[:_MAX_LINES_SHOWN])
    more = ", ..." if len(rows) > _MAX_LINES_SHOWN else ""
    first = values[rows[0]]
    message = (
        f"column '{name}': {first:g} and {len(rows) - 1} more value(s) are {what} "
        f"(lines {shown}{more})"
        if len(rows) > 1
        else f"column '{name}': {first:g} is {what}"
    )
    return Problem(Severity.WARNING, check, Location(source, lines[rows[0]]), message, fix)
