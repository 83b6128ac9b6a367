"""`mmm chess import-study DIR --participant PID -o FILE`: the Nao chess study's workbooks as
tidy session data, with the participant's input normalization beside it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from mmm_toolkit.errors import DataError

if TYPE_CHECKING:
    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]


def register(chess_commands: Subparsers) -> None:
    """Add `import-study` to the sub-commands of the `chess` group."""
    study = chess_commands.add_parser(
        "import-study",
        help="convert a participant's Reply_<pid>_<n>.xlsx workbooks to a tidy data file",
    )
    study.add_argument("directory", type=Path, help="directory holding the workbooks")
    study.add_argument("--participant", required=True, help="participant id <pid>")
    study.add_argument(
        "-o", "--output", required=True, type=Path, help="tidy file to write (.csv or .parquet)"
    )
    study.set_defaults(func=run_import_study)


def normalization_path(output: Path) -> Path:
    """Where the normalization of a tidy file goes: ``<stem>.normalization.yaml`` beside it."""
    return output.with_name(f"{output.stem}.normalization.yaml")


def _normalization_yaml(divisors: dict[str, float], participant: str, source: Path) -> str:
    header = (
        f"# Input normalization of participant {participant} (Nao chess study).\n"
        "# The model divides each input by its divisor: the participant's maximum over all\n"
        "# Performance rows of all sessions (Quit rows included); a maximum of 0 becomes 1.\n"
        f"# Written by `mmm chess import-study` from {source}.\n"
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
