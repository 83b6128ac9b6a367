"""Commands on interaction data: ``mmm data import-study`` and ``mmm data check``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

if TYPE_CHECKING:
    import pandas as pd

from mmm_toolkit.errors import DataError, Problem, Severity

# pandas and the importer are imported inside the handlers: every `mmm` call builds the
# whole parser, and most commands never touch data.


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the command group ``data`` with its sub-commands."""
    parser = subparsers.add_parser("data", help="import and check interaction data")
    commands = parser.add_subparsers(dest="data_command", metavar="SUBCOMMAND")
    parser.set_defaults(func=lambda _: _usage(parser))

    study = commands.add_parser(
        "import-study",
        help="convert a participant's Reply_<pid>_<n>.xlsx workbooks to a tidy data file",
    )
    study.add_argument("directory", type=Path, help="directory holding the workbooks")
    study.add_argument("--participant", required=True, help="participant id <pid>")
    study.add_argument(
        "-o", "--output", required=True, type=Path, help="tidy file to write (.csv or .parquet)"
    )
    study.set_defaults(func=run_import_study)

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


def normalization_path(output: Path) -> Path:
    """Where the normalization of a tidy file goes: ``<stem>.normalization.yaml`` beside it."""
    return output.with_name(f"{output.stem}.normalization.yaml")


def _normalization_yaml(divisors: dict[str, float], participant: str, source: Path) -> str:
    header = (
        f"# Input normalization of participant {participant} (Nao chess study).\n"
        "# The model divides each input by its divisor: the participant's maximum over all\n"
        "# Performance rows of all sessions (Quit rows included); a maximum of 0 becomes 1.\n"
        f"# Written by `mmm data import-study` from {source}.\n"
    )
    # Whole numbers as ints: "n_hints: 2" reads better than "2.0" and loads as the same value.
    values = {k: int(v) if float(v).is_integer() else v for k, v in divisors.items()}
    return header + yaml.safe_dump(values, sort_keys=False)


def run_import_study(args: argparse.Namespace) -> int:
    """Import the workbooks, write the tidy file and its normalization, print a summary."""
    from mmm_toolkit.contexts.chess.study_import import import_study, study_normalization
    from mmm_toolkit.data.sessions import DATA_POINT_KINDS, SUFFIXES, write_sessions
    from mmm_toolkit.output import write_text_atomically

    output: Path = args.output
    if output.suffix.lower() not in SUFFIXES:
        raise DataError(f"{output}: unknown data file type (use .csv or .parquet)")
    df = import_study(args.directory, args.participant)
    write_sessions(df, output)
    norm = normalization_path(output)
    text = _normalization_yaml(study_normalization(df), args.participant, args.directory)
    write_text_atomically(norm, text)
    kinds = df["kind"]
    print(
        f"{args.participant}: {df['session'].nunique()} sessions, "
        f"{int(kinds.isin(DATA_POINT_KINDS).sum())} data points, "
        f"{int((kinds == 'help').sum())} help rows, {int((kinds == 'quit').sum())} quit rows "
        f"-> {output} (normalization: {norm})"
    )
    return 0


def _model_problems(
    df: pd.DataFrame, source: str, model_file: str, variants: list[str]
) -> list[Problem]:
    """Every input the model reads and every variable it measures must be in the data."""
    from mmm_toolkit.api import load_model
    from mmm_toolkit.data.sessions import check_against_model

    model = load_model(model_file, variants).compile()
    return check_against_model(df, source, model.inputs.read_ids, model.measured_ids)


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
