"""`mmm chess play`: a live puzzle session for a real person, recorded as tidy session data.

:mod:`mmm_toolkit.contexts.chess.commands` makes the `chess` group and passes its sub-commands
here.
"""

from __future__ import annotations

import argparse
import secrets
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mmm_toolkit import __version__
from mmm_toolkit.errors import ContextError, OutputError

if TYPE_CHECKING:
    from typing import TypeAlias

    from mmm_toolkit.contexts.chess.puzzles import PuzzleFile
    from mmm_toolkit.contexts.chess.terminal import Resume
    from mmm_toolkit.protocol import Protocol, SessionPlan

    # Not subscriptable at run time: the alias exists for the type checker only.
    Subparsers: TypeAlias = argparse._SubParsersAction[argparse.ArgumentParser]

#: The shipped model, by name: found from any directory.
DEFAULT_MODEL = "chess_nao"
EXIT_INTERRUPTED = 130


def register(chess_commands: Subparsers) -> None:
    """Add `play` to the sub-commands of the `chess` group."""
    parser = chess_commands.add_parser(
        "play",
        help="play a live puzzle session",
        description=(
            "A live session of chess puzzles in the terminal, following the study's protocol: "
            "questionnaires in the middle and at the end of each puzzle, every 200 s without "
            "one, and before each hint; Nao's rewards. Every answered questionnaire is written "
            "to the output CSV at once, so an interrupted session loses nothing already answered."
        ),
    )
    _add_arguments(parser)
    parser.set_defaults(func=run_play)


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--participant", required=True, help="participant id")
    parser.add_argument("--session", required=True, type=int, help="session number (from 1)")
    parser.add_argument("--puzzles", type=Path, help="lichess puzzle CSV (default: shipped set)")
    parser.add_argument(
        "--model",
        default=DEFAULT_MODEL,
        help=f"model file or shipped model name (default: {DEFAULT_MODEL})",
    )
    parser.add_argument("--variant", action="append", default=[], help="model variant")
    parser.add_argument(
        "--protocol", type=Path, help="protocol file (default: the study's training sessions)"
    )
    parser.add_argument("--seed", type=int, help="seed of puzzle choice and reward positions")
    parser.add_argument("--unicode", action="store_true", help="chess piece symbols on the board")
    parser.add_argument("-o", "--output", required=True, type=Path, help="session CSV to write")
    parser.add_argument(
        "--append", action="store_true", help="continue an existing output file instead of refusing"
    )


def run_play(args: argparse.Namespace) -> int:
    # Imported here so that the rest of the CLI starts without python-chess.
    from mmm_toolkit.api import load_model
    from mmm_toolkit.contexts.chess import terminal
    from mmm_toolkit.live.rows import RowWriter

    out: Path = args.output
    _check_output(out, args.append)
    if args.session < 1:
        raise ContextError(f"session {args.session}: sessions are numbered from 1")
    protocol = _protocol(args.protocol)
    loaded = load_model(args.model, args.variant)
    puzzles = _puzzles(args.puzzles)
    meta_file = terminal.meta_path(out)
    earlier = terminal.earlier_runs(terminal.read_meta(meta_file), args.participant, args.session)
    rows = terminal.read_session_rows(out, args.participant, args.session) if out.exists() else []
    resume = terminal.resume_point(rows)
    seed = _seed(args.seed, earlier)
    plan, draw_rng = _plan(protocol, args.session, seed)
    if resume.next_puzzle >= len(plan.episodes):
        raise ContextError(f"{out}: session {args.session} already has all its puzzles")

    from mmm_toolkit.contexts.chess.puzzles import PuzzlePool

    played = terminal.played_puzzles(earlier)
    pool = PuzzlePool(p for p in puzzles.puzzles if p.id not in played)
    for line in terminal.shortfalls(pool, plan.episodes[resume.next_puzzle :]):
        _warn(f"too few puzzles, the session may end early: {line}")
    questionnaires = terminal.build_questionnaires(loaded.spec, protocol)
    settings = terminal.SessionSettings(
        participant=args.participant,
        session=args.session,
        episodes=plan.episodes,
        questionnaires=questionnaires,
        timer_seconds=plan.data_points.timer_seconds,
        mid_points=plan.data_points.mid,
        end_points=plan.data_points.end,
        offering_rewards=any(e.rewarded for e in plan.episodes),
        resume=resume,
        unicode=args.unicode,
    )
    writer = RowWriter(out, terminal.session_columns(questionnaires))
    run = _run_entry(args, seed, loaded.source, puzzles.source, protocol.name, resume)
    record = terminal.SessionRecord(meta_file, run)
    console = terminal.default_console()
    console.say(
        f"Chess puzzles with Nao: participant {args.participant}, session {args.session}"
        + (f", continuing at puzzle {resume.next_puzzle + 1}" if resume.next_puzzle else "")
        + "."
    )
    outcome = "crashed"  # what the record says if the session raises
    try:
        session = terminal.ChessSession(
            settings, pool, draw_rng, console, writer, time.monotonic, record.puzzle_started
        )
        outcome = session.run()
    finally:
        writer.close()
        record.finish(outcome, writer.rows_written)
    console.say(f"{writer.rows_written} rows written to {out} (record: {meta_file}).")
    return EXIT_INTERRUPTED if outcome == terminal.SessionOutcome.INTERRUPTED else 0


def _check_output(out: Path, append: bool) -> None:
    if out.suffix.lower() != ".csv":
        raise OutputError(f"{out}: a live session is written as CSV; name the file *.csv")
    if out.exists() and not append:
        raise OutputError(f"{out} exists; pass --append to continue it, or choose another file")
    if append and out.exists() and not out.is_file():
        raise OutputError(f"{out} is not a file")


def _protocol(path: Path | None) -> Protocol:
    from mmm_toolkit.contexts.chess.terminal import training_protocol
    from mmm_toolkit.protocol import load_protocol

    return training_protocol() if path is None else load_protocol(path)


def _puzzles(path: Path | None) -> PuzzleFile:
    from mmm_toolkit.contexts.chess.puzzles import load_puzzles, shipped_puzzles

    puzzles = shipped_puzzles() if path is None else load_puzzles(path)
    for bad in puzzles.invalid:
        _warn(f"{puzzles.source}:{bad.line}: puzzle {bad.id or '?'} left out: {bad.reason}")
    return puzzles


def _seed(given: int | None, earlier: list[dict[str, Any]]) -> int:
    """The given seed, else the one of the session's earlier run (same plan), else a new one."""
    recorded = [run["seed"] for run in earlier if isinstance(run.get("seed"), int)]
    if given is not None:
        if recorded and given != recorded[-1]:
            _warn(
                f"seed {given} differs from the session's earlier {recorded[-1]}: "
                "rewards may not follow one per group across the two runs"
            )
        return given
    return recorded[-1] if recorded else secrets.randbelow(2**32)


def _plan(protocol: Protocol, session: int, seed: int) -> tuple[SessionPlan, Any]:
    """The session plan and the puzzle-draw generator, two independent streams of `seed`."""
    import numpy as np

    from mmm_toolkit.protocol import expand_session

    plan_seed, draw_seed = np.random.SeedSequence(seed).spawn(2)
    try:
        plan = expand_session(protocol, session, np.random.default_rng(plan_seed))
    except KeyError as error:
        raise ContextError(str(error.args[0])) from None
    return plan, np.random.default_rng(draw_seed)


def _run_entry(
    args: argparse.Namespace,
    seed: int,
    model: str,
    puzzles: str,
    protocol: str,
    resume: Resume,
) -> dict[str, Any]:
    return {
        "participant": args.participant,
        "session": args.session,
        "seed": seed,
        "model": str(Path(model).resolve()),
        "variants": list(args.variant),
        "puzzles": str(args.puzzles.resolve()) if args.puzzles else puzzles,
        "protocol": str(args.protocol.resolve()) if args.protocol else protocol,
        "started": datetime.now().astimezone().isoformat(timespec="seconds"),
        "tool_version": __version__,
        "first_index": resume.next_index,
        "first_puzzle": resume.next_puzzle,
    }


def _warn(message: str) -> None:
    print(f"mmm chess play: warning: {message}", file=sys.stderr)
