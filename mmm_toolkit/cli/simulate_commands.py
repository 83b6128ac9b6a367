"""`mmm simulate`: one trajectory of a model from a parameter file and an inputs table."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from mmm_toolkit import __version__
from mmm_toolkit.errors import DataError

if TYPE_CHECKING:
    import pandas as pd

    from mmm_toolkit.compile.model import CompiledModel, FloatArray

# The library (numpy, pandas, numba) is imported in the handler: every `mmm` call builds the
# whole parser, and start-up should stay fast for the commands that never simulate.


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="simulate a model over a timeline of inputs",
        description="Free run of a model over the rows of an inputs table (one row per step), "
        "with optional resets of the states to measured values.",
    )
    parser.add_argument("file", help="model file (YAML) or shipped model name")
    parser.add_argument("--variant", action="append", default=[], help="variant (repeatable)")
    values = parser.add_mutually_exclusive_group(required=True)
    values.add_argument(
        "--params", help="parameter values by id (YAML; `mmm params FILE --template` starts one)"
    )
    values.add_argument(
        "--use-initial", action="store_true", help="every parameter at its initial value"
    )
    parser.add_argument("--inputs", required=True, help="inputs table (CSV/Parquet), a row a step")
    parser.add_argument(
        "--session",
        type=int,
        help="of a tidy session file: simulate this session's data points (help and quit rows "
        "are left out); initial states and normalization may then come from a ground truth",
    )
    parser.add_argument("--initial-state", help="initial state values by id (YAML)")
    parser.add_argument("--resets", help="table of state values to impose before steps (CSV)")
    parser.add_argument(
        "--normalization",
        help="divisor per normalized input (YAML); default: the maxima of the inputs table",
    )
    parser.add_argument(
        "-o",
        "--output",
        required=True,
        help="trajectory to write: .csv (exact floats) or .parquet (much faster for long runs)",
    )
    parser.set_defaults(func=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from mmm_toolkit.api import load_model
    from mmm_toolkit.data.inputs import warn_input_values
    from mmm_toolkit.files import (
        check_inputs,
        parameter_theta,
        read_parameters,
        read_table,
        row_lines,
        step_rows,
        table_suffix,
        write_table,
    )
    from mmm_toolkit.simulate import input_matrix, reset_array, simulate

    output = Path(args.output)
    table_suffix(output)  # before the work: a long run should not end in a name it cannot use
    loaded = load_model(args.file, args.variant)
    model = loaded.compile()
    theta = (
        model.nominal
        if args.use_initial
        else parameter_theta(model, read_parameters(args.params), loaded.base_parameter_ids())
    )
    table = read_table(args.inputs, "an inputs table")
    lines = None
    if args.session is not None:
        table, lines = session_points(table, args.session, args.inputs)
    check_inputs(model, table, args.inputs, lines)
    warn_input_values(table, loaded.spec, args.inputs, lines or row_lines(table))
    inputs = input_matrix(model, table)
    resets = (
        step_rows(
            read_table(args.resets, "a resets table"), len(inputs), args.resets, model.state_ids
        )
        if args.resets
        else {}
    )
    reset_values, reset_mask = reset_array(model, resets, len(inputs))
    result = simulate(
        model,
        theta,
        inputs,
        initial=_initial_state(args, model),
        reset_values=reset_values,
        reset_mask=reset_mask,
        normalization=_normalization(args, model, inputs),
    )
    frame = result.frame()
    for column, input_id in enumerate(model.inputs.ids):
        frame.insert(1 + column, input_id, inputs[:, column])
    write_table(frame, output)
    _write_meta(args, output, result.normalization, len(frame), int(np.count_nonzero(reset_mask)))
    print(f"{output}: {len(frame)} steps, {len(frame.columns) - 1} variables")
    return 0


def _initial_state(args: argparse.Namespace, model: CompiledModel) -> FloatArray:
    from mmm_toolkit.files import check_ids, read_numbers
    from mmm_toolkit.simulate import state_vector

    if not args.initial_state:
        return state_vector(model, None)
    section = ("initial_states", args.session) if args.session is not None else ()
    numbers = read_numbers(args.initial_state, "an initial state", section)
    check_ids(numbers, model.state_ids, "a state")
    return state_vector(model, numbers.values)


def _normalization(
    args: argparse.Namespace, model: CompiledModel, inputs: FloatArray
) -> dict[str, float]:
    from mmm_toolkit.files import check_ids, check_positive, read_numbers
    from mmm_toolkit.simulate import participant_maxima

    if not args.normalization:
        return participant_maxima(model, inputs)
    numbers = read_numbers(args.normalization, "a normalization", ("normalization",))
    inputs_ids = set(model.inputs.ids) | {i.partition(".")[2] for i in model.inputs.ids}
    check_ids(numbers, inputs_ids, "an input")
    check_positive(numbers, "the divisor")
    return numbers.values


def session_points(
    table: pd.DataFrame, session: int, source: str
) -> tuple[pd.DataFrame, list[int]]:
    """The data points of one session of a tidy session table, and their lines in the file."""
    from mmm_toolkit.data.sessions import DATA_POINT_KINDS

    if "session" not in table.columns:
        raise DataError(f"{source}: --session needs a 'session' column (the tidy format)")
    rows = table[table["session"] == session]
    # Help and quit rows are records, not data points (see data.sessions.data_points).
    points = rows[rows["kind"].isin(DATA_POINT_KINDS)] if "kind" in rows.columns else rows
    if points.empty:
        known = ", ".join(str(s) for s in sorted(table["session"].unique()))
        raise DataError(f"{source}: no data points of session {session} (sessions: {known})")
    return points.reset_index(drop=True), [int(i) + 2 for i in points.index]


def _write_meta(
    args: argparse.Namespace, output: Path, normalization: dict[str, float], steps: int, resets: int
) -> None:
    """What produced the trajectory, so that it can be reproduced (no randomness involved)."""
    from mmm_toolkit.files import write_yaml

    meta = {
        "tool": f"mmm-toolkit {__version__}",
        "model": str(args.file),
        "variants": list(args.variant),
        "parameters": "initial values" if args.use_initial else str(args.params),
        "inputs": str(args.inputs),
        "session": args.session,
        "initial_state": args.initial_state,
        "resets": args.resets,
        "steps": steps,
        "reset_steps": resets,
        "normalization": normalization,
        "normalization_source": args.normalization or "maxima of the inputs table",
    }
    path = output.with_name(output.stem + ".meta.yaml")
    write_yaml(path, meta, header=f"How {output.name} was made (mmm simulate).")
