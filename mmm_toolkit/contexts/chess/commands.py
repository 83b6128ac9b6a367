"""Commands of the chess context plug-in: the `mmm chess` group (`puzzles`, `play`,
`import-study`).

Registered through the ``mmm_toolkit.commands`` entry point in pyproject.toml: the core CLI
does not know this module.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mmm_toolkit.contexts.chess.puzzles import PuzzleFile


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `chess` command group: `puzzles` here, `play` and `import-study` from theirs."""
    from mmm_toolkit.contexts.chess import import_command, play_command

    chess_parser = subparsers.add_parser(
        "chess",
        help="chess context: puzzle files, live sessions, the study's workbooks",
        description="Commands of the chess context.",
    )
    chess_parser.set_defaults(func=lambda _args: _usage(chess_parser))
    commands = chess_parser.add_subparsers(dest="chess_command", metavar="SUBCOMMAND")
    puzzles = commands.add_parser(
        "puzzles",
        help="check a lichess puzzle CSV file and count its puzzles per difficulty level",
        description=(
            "Check every puzzle of a lichess puzzle CSV file (FEN, legal moves, solution "
            "length, rating) and count the valid ones per difficulty level. Exit 1 when a "
            "puzzle is invalid, 2 when the file cannot be read."
        ),
    )
    puzzles.add_argument("file", type=Path, metavar="FILE", help="lichess puzzle CSV file")
    puzzles.add_argument("--json", action="store_true", help="print the report as JSON")
    puzzles.set_defaults(func=_puzzles)
    play_command.register(commands)
    import_command.register(commands)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _puzzles(args: argparse.Namespace) -> int:
    # Imported here so that the rest of the CLI starts without loading python-chess.
    from mmm_toolkit.contexts.chess.puzzles import load_puzzles

    report = load_puzzles(args.file)
    print(_as_json(report) if args.json else _as_text(report))
    return 1 if report.invalid else 0


def _as_json(report: PuzzleFile) -> str:
    document = {
        "levels": {str(level): n for level, n in report.count_by_level().items()},
        "unrated": report.unrated,
        "invalid": [{"id": bad.id, "reason": bad.reason} for bad in report.invalid],
    }
    return json.dumps(document, indent=2)


def _as_text(report: PuzzleFile) -> str:
    from mmm_toolkit.contexts.chess.puzzles import RATING_BANDS

    counts = report.count_by_level()
    total = len(report.puzzles) + len(report.invalid)
    lines = [f"{report.source}: {total} puzzles, {len(report.puzzles)} valid"]
    lines += [f"  level {lv} ({low}-{high}): {counts[lv]}" for lv, low, high in RATING_BANDS]
    lines.append(f"  unrated: {report.unrated}")
    lines.append(f"  invalid: {len(report.invalid)}")
    lines += [f"    {bad.id or '?'} (line {bad.line}): {bad.reason}" for bad in report.invalid]
    return "\n".join(lines)
