"""Commands on interaction data: ``mmm data check``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

from mmm_toolkit.errors import DataError, Problem, Severity

# pandas is imported inside the handlers: every `mmm` call builds the
# whole parser, and most commands never touch data.


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the command group ``data`` with its sub-commands."""
    parser = subparsers.add_parser("data", help="check interaction data")
    commands = parser.add_subparsers(dest="data_command", metavar="SUBCOMMAND")
    parser.set_defaults(func=lambda _: _usage(parser))

    check = commands.add_parser("check", help="validate a tidy data file (.csv or .parquet)")
    check.add_argument("file", type=Path)
    check.add_argument(
        "--scale",
        nargs=2,
        type=float,
        metavar=("LO", "HI"),
        default=(0.0, 10.0),
        help="answer scale of the raw columns (default 0 10)",
    )
    check.add_argument(
        "--model", help="also check the data against this model (file or shipped name)"
    )
    check.add_argument(
        "--variant", action="append", default=[], help="variant of --model (repeatable)"
    )
    check.set_defaults(func=run_check)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _model_problems(
    df: pd.DataFrame, source: str, model_file: str, variants: list[str]
) -> list[Problem]:
    """Every input the model reads and every variable it measures must be in the data; input
    values off their declared type or range are warnings."""
    from mmm_toolkit.api import load_model
    from mmm_toolkit.data.inputs import input_value_problems
    from mmm_toolkit.data.sessions import check_against_model
    from mmm_toolkit.files import row_lines

    loaded = load_model(model_file, variants)
    model = loaded.compile()
    return [
        *check_against_model(df, source, model.inputs.read_ids, model.measured_ids),
        *input_value_problems(df, loaded.spec, source, row_lines(df)),
    ]


def run_check(args: argparse.Namespace) -> int:
    """Print every problem of a tidy file; exit 1 if any is an error (2: unreadable file)."""
    from mmm_toolkit.data.sessions import Scale, read_sessions, validate_sessions

    try:
        scale = Scale(*args.scale)
    except ValueError as error:
        raise DataError(str(error)) from error
    df = read_sessions(args.file)
    problems = validate_sessions(df, str(args.file), scale)
    if args.model:
        problems += _model_problems(df, str(args.file), args.model, args.variant)
    for problem in problems:
        print(problem.as_text())
    n_errors = sum(p.severity is Severity.ERROR for p in problems)
    n_warnings = len(problems) - n_errors
    print(f"{args.file}: {len(df)} rows, {n_errors} error(s), {n_warnings} warning(s)")
    return 1 if n_errors else 0
