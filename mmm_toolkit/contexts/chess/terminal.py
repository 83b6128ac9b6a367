"""A live chess puzzle session in a terminal, recorded in the tidy session format.

The person solves the protocol's puzzles by typing moves (UCI ``e2e4`` or SAN ``Nf3``) and the
commands ``hint``, ``skip``, ``quit``, ``board`` and ``help``. The questionnaires follow the
study (``shared/data/README.md`` §1.4):

- ``mid``: after the human move at half-move index floor(N/2) - 1 rounded down to even;
- ``end``: when the puzzle is solved or skipped, with the Yes/No requests for an easier or a
  harder game;
- ``timer``: whenever ``timer_seconds`` of puzzle time pass without a questionnaire;
- ``help``: the one-question page before each hint; ``quit``: when the person quits.

Rows have the columns, kinds and labels (``Step p.j[.puzzle_end|.quit|.help.h]``) of
:mod:`mmm_toolkit.contexts.chess.study_import`, so a live file and an imported study file are
interchangeable. As in the study, ``n_wrong_attempts`` sums the wrong tries of the completed
moves, help rows carry no inputs, and a reward is announced before the end questionnaire of the
puzzle it belongs to (its row has ``reward_given`` 1). Unlike the study, the puzzle clock also
stops during the help page: ``time_to_solve`` excludes every questionnaire. ``time`` is the
session's elapsed time.

Every row is written and flushed the moment it is complete. An interruption (Ctrl-C, end of
input) keeps the answers already given: a questionnaire cut short is written with its missing
answers empty, then a ``quit`` row closes the session.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from enum import StrEnum
from importlib import resources
from pathlib import Path
from typing import Any

import chess
import numpy as np
import yaml

from mmm_toolkit.contexts.chess.puzzles import Outcome as AttemptOutcome
from mmm_toolkit.contexts.chess.puzzles import Puzzle, PuzzlePool, PuzzleProgress
from mmm_toolkit.contexts.chess.study_import import (
    INPUT_IDS,
    VARIABLE_IDS,
    regular_mid_moves,
)
from mmm_toolkit.control.policies import Policy, SessionView
from mmm_toolkit.data.sessions import REQUIRED_COLUMNS
from mmm_toolkit.errors import DataError, InputUnreadableError
from mmm_toolkit.live.console import Console as LiveConsole
from mmm_toolkit.live.console import StreamReader
from mmm_toolkit.live.questionnaire import (
    Question,
    ask_question,
    record_answer,
    state_question,
)
from mmm_toolkit.live.rows import RowWriter
from mmm_toolkit.protocol import Episode, RowKind, load_protocol
from mmm_toolkit.protocol import Protocol as StudyProtocol
from mmm_toolkit.spec.model import ModelSpec

PROTOCOL_RESOURCE = "data/training_protocol.yaml"
Clock = Callable[[], float]

# The study's wording of its two Yes/No requests; a model has no question for an action.
ACTION_TEXTS = {
    "action.ask_easier_game": "Ask Nao for an easier game.",
    "action.ask_harder_game": "Ask Nao for a more difficult game.",
}
TIMER_NOTE = "a few questions before you go on."
REWARD_MESSAGE = "Great job! Here is a reward for you: a gold star! *"
COMMANDS = (
    ("<move>", "a move in UCI (e2e4, e7e8q) or SAN (e4, Nf3, exd5, O-O)"),
    ("hint", "a hint: first the theme, then the piece to move, then the move"),
    ("skip", "give up this puzzle and go to the next one"),
    ("quit", "end the session"),
    ("board", "show the board again"),
    ("help", "show these commands"),
)


# --- input ------------------------------------------------------------------------------------


class Console(LiveConsole):
    """Text out, lines in, and Nao's lines."""

    def nao(self, text: str) -> None:
        self.say(f"Nao: {text}")


# --- board ------------------------------------------------------------------------------------


def render_board(board: chess.Board, orientation: bool, unicode: bool = False) -> str:
    """The position with rank and file labels, `orientation` (a chess colour) at the bottom."""
    files = list(range(8)) if orientation == chess.WHITE else list(range(7, -1, -1))
    ranks = list(range(7, -1, -1)) if orientation == chess.WHITE else list(range(8))
    labels = "    " + " ".join(chess.FILE_NAMES[f] for f in files)
    lines = [labels]
    for rank in ranks:
        cells = []
        for file in files:
            piece = board.piece_at(chess.square(file, rank))
            cells.append("." if piece is None else _glyph(piece, unicode))
        lines.append(f"  {rank + 1} {' '.join(cells)} {rank + 1}")
    lines.append(labels)
    return "\n".join(lines)


def _glyph(piece: chess.Piece, unicode: bool) -> str:
    return str(piece.unicode_symbol() if unicode else piece.symbol())


def color_name(color: bool) -> str:
    return "White" if color == chess.WHITE else "Black"


# --- questionnaires ---------------------------------------------------------------------------


def _study_order(ids: Sequence[str]) -> list[str]:
    """The study's questionnaire order for the ids it asked; any others after, as given."""
    known = list(VARIABLE_IDS.values())
    return sorted(ids, key=lambda i: known.index(i) if i in known else len(known))


def build_questionnaires(spec: ModelSpec, protocol: StudyProtocol) -> dict[RowKind, list[Question]]:
    """What is asked at each row kind: the protocol's ids that the model has, texts from it."""
    kinds: tuple[RowKind, ...] = ("mid", "end", "timer", "help", "quit")
    measured = [i for i, v in spec.variables.items() if v.measured]
    questionnaires: dict[RowKind, list[Question]] = {}
    for kind in kinds:
        asked = protocol.questionnaire(kind)
        states = measured if asked.states == "measured" else asked.states
        ids = [i for i in states if i in measured]
        questions = [state_question(spec, i) for i in _study_order(ids)]
        questions += [_action_question(spec, a) for a in asked.actions if a in spec.variables]
        questionnaires[kind] = questions
    return questionnaires


def _action_question(spec: ModelSpec, action_id: str) -> Question:
    text = ACTION_TEXTS.get(action_id, spec.variables[action_id].concept)
    return Question(action_id, text, scale=None)


def session_columns(questionnaires: dict[RowKind, list[Question]]) -> list[str]:
    """The tidy columns; for the study's questions, those of the study importer."""
    questions = {q.id: q for qs in questionnaires.values() for q in qs}
    states = _study_order([i for i, q in questions.items() if q.scale is not None])
    actions = [i for i, q in questions.items() if q.scale is None]
    answers = [c for i in states for c in questions[i].columns]
    return [*REQUIRED_COLUMNS, "label", *INPUT_IDS, *answers, *actions]


# --- output -----------------------------------------------------------------------------------


def opponent_move(board: chess.Board, player: chess.Color) -> str | None:
    """The last move on `board` in SAN when the opponent of `player` made it, else None."""
    if board.turn != player or not board.move_stack:
        return None
    before = board.copy()
    move = before.pop()
    return before.san(move)


# --- the puzzle in play -----------------------------------------------------------------------


class PuzzleClock:
    """Puzzle time: the clock since the puzzle started, without the paused stretches."""

    def __init__(self, clock: Clock) -> None:
        self._clock = clock
        self._start = clock()
        self._paused = 0.0
        self._since: float | None = None

    def elapsed(self) -> float:
        now = self._clock() if self._since is None else self._since
        return now - self._start - self._paused

    @contextmanager
    def paused(self) -> Iterator[None]:
        self._since = self._clock()
        try:
            yield
        finally:
            self._paused += self._clock() - self._since
            self._since = None


@dataclass
class PuzzleRun:
    """The puzzle being played and what the questionnaires need to know about it."""

    counter: int  # the study's p: puzzle counter within the session
    episode: Episode
    puzzle: Puzzle
    progress: PuzzleProgress
    clock: PuzzleClock
    mid_after: int  # human moves completed at the regular mid point (0: none)
    questionnaires: int = 0  # the study's j: full questionnaires answered in this puzzle
    help_pages: int = 0
    last_questionnaire: float = 0.0  # puzzle time
    revealed: set[int] = field(default_factory=set)  # moves whose solution was shown

    @property
    def color(self) -> bool:
        return bool(self.puzzle.start_board().turn)


class SessionOutcome(StrEnum):
    """How a session ended."""

    COMPLETED = "completed"
    QUIT = "quit"
    INTERRUPTED = "interrupted"
    END_OF_INPUT = "end_of_input"
    OUT_OF_PUZZLES = "out_of_puzzles"


@dataclass(frozen=True)
class Resume:
    """Where a session continues in an existing file (all zero for a new session)."""

    next_index: int = 0
    next_puzzle: int = 0
    time_offset: float = 0.0


@dataclass
class SessionSettings:
    participant: str
    session: int
    episodes: Sequence[Episode]  # the whole plan; play starts at resume.next_puzzle
    questionnaires: dict[RowKind, list[Question]]
    timer_seconds: float | None = 200.0
    mid_points: bool = True
    end_points: bool = True
    offering_rewards: bool = True
    resume: Resume = Resume()
    unicode: bool = False
    # A robot's policy chooses the puzzles and rewards instead of `episodes` (mmm control).
    policy: Policy | None = None


class _Stop(Exception):
    """The person quit: the session ends."""


class ChessSession:
    """One session: plays the planned puzzles and writes a row per questionnaire."""

    def __init__(
        self,
        settings: SessionSettings,
        pool: PuzzlePool,
        rng: np.random.Generator,
        console: Console,
        writer: RowWriter,
        clock: Clock,
        on_puzzle: Callable[[int, Puzzle], None] | None = None,
    ) -> None:
        self.settings = settings
        self._pool = pool
        self._rng = rng
        self._console = console
        self._writer = writer
        self._clock = clock
        self._on_puzzle = on_puzzle
        self._start = clock()
        self._run: PuzzleRun | None = None
        self._closed = False  # a quit row has been written
        self._index = settings.resume.next_index
        self._rows: list[dict[str, object]] = []
        self._episodes: list[Episode] = []
        self._view = SessionView(settings.session, self._rows, self._episodes, self._session_time)

    # -- the session --

    def run(self) -> SessionOutcome:
        """Play until the plan ends, the person quits or the input is interrupted."""
        try:
            return self._play()
        except KeyboardInterrupt:
            return self._interrupted(SessionOutcome.INTERRUPTED, "Session interrupted.")
        except EOFError:
            return self._interrupted(SessionOutcome.END_OF_INPUT, "Input ended.")

    def _play(self) -> SessionOutcome:
        episodes = self.settings.episodes
        self._console.say(f"Type a move, or one of: {', '.join(c for c, _ in COMMANDS[1:])}.")
        for episode in self._planned():
            self._episodes.append(episode)
            puzzle = self._draw(episode)
            if puzzle is None:
                return SessionOutcome.OUT_OF_PUZZLES
            try:
                self._play_puzzle(self._begin(episode, puzzle), len(episodes))
            except _Stop:
                return SessionOutcome.QUIT
        self._console.nao("That was the last puzzle of this session. Thank you for playing!")
        return SessionOutcome.COMPLETED

    def _planned(self) -> Iterator[Episode]:
        """The plan's episodes from the resume point, or the policy's one by one."""
        policy = self.settings.policy
        if policy is None:
            yield from self.settings.episodes[self.settings.resume.next_puzzle :]
            return
        while (episode := policy.next_episode(self._view)) is not None:
            yield episode

    def _draw(self, episode: Episode) -> Puzzle | None:
        if self._pool.remaining(episode.difficulty) == 0:
            self._console.say(
                f"No puzzle of level {episode.difficulty} is left in the puzzle file: "
                "the session ends here."
            )
            return None
        return self._pool.draw(episode.difficulty, self._rng)

    def _interrupted(self, outcome: SessionOutcome, message: str) -> SessionOutcome:
        run = self._run
        if run is not None and not self._closed:
            self._write(run, "quit", self._label(run, "quit"), self._inputs(run), {})
        with suppress(OSError, ValueError):  # the terminal may be gone already
            self._console.say("")
            self._console.say(f"{message} {self._writer.rows_written} rows saved.")
        return outcome

    # -- one puzzle --

    def _begin(self, episode: Episode, puzzle: Puzzle) -> PuzzleRun:
        mid = regular_mid_moves(puzzle.n_half_moves) if self.settings.mid_points else 0
        run = PuzzleRun(
            episode.index, episode, puzzle, PuzzleProgress(puzzle), PuzzleClock(self._clock), mid
        )
        self._run = run
        if self._on_puzzle is not None:
            self._on_puzzle(episode.index, puzzle)
        return run

    def _play_puzzle(self, run: PuzzleRun, total: int) -> None:
        self._console.say("")
        of = f" of {total}" if self.settings.policy is None else ""
        self._console.say(f"=== Puzzle {run.counter + 1}{of} (level {run.episode.difficulty}) ===")
        self._show_board(run)
        while not run.progress.solved:
            command = self._next_line(run).strip()
            if command.lower() == "skip":
                self._console.nao("Okay, let's skip this one.")
                self._end(run, skipped=True)
                return
            self._command(run, command)
        self._end(run, skipped=False)

    def _show_board(self, run: PuzzleRun) -> None:
        """The position, after the opponent's last move (every drawing says which it was)."""
        board = run.progress.board
        last = opponent_move(board, run.color)
        if last is not None:
            self._console.say(f"{color_name(not run.color)} played {last}.")
        self._console.say(render_board(board, run.color, self.settings.unicode))
        self._console.say(
            f"You play {color_name(run.color)}. {color_name(run.progress.board.turn)} to move."
        )

    def _next_line(self, run: PuzzleRun) -> str:
        """The next typed line; a timer questionnaire comes first when its time is up."""
        while True:
            line = self._console.ask("move> ", self._timer_timeout(run))
            if line is None:
                self._console.say("")
                # A half-typed move must not become the first answer.
                self._console.reader.discard_pending()
            if line is None or self._timer_timeout(run) == 0.0:
                self._console.nao(f"You have been thinking for a while: {TIMER_NOTE}")
                self._point(run, "timer")
                self._show_board(run)
            if line is not None:
                return line

    def _timer_timeout(self, run: PuzzleRun) -> float | None:
        if self.settings.timer_seconds is None:
            return None
        waited = run.clock.elapsed() - run.last_questionnaire
        return max(self.settings.timer_seconds - waited, 0.0)

    def _command(self, run: PuzzleRun, command: str) -> None:
        word = command.lower()
        if word == "quit":
            self._quit(run)
        elif word == "hint":
            self._hint(run)
        elif word in ("help", "?"):
            self._console.say("\n".join(f"  {name:7} {what}" for name, what in COMMANDS))
        elif word == "board":
            self._show_board(run)
        elif command:
            self._move(run, command)

    def _move(self, run: PuzzleRun, text: str) -> None:
        result = run.progress.try_move(text)
        if result.outcome is AttemptOutcome.WRONG:
            n = run.progress.current_wrong_attempts
            self._console.say(f"{result.message} (wrong attempt {n} at this move).")
            return
        if result.outcome is not AttemptOutcome.CORRECT:
            self._console.say(f"{result.message}: not counted. Type 'help' for the commands.")
            return
        self._console.say(result.message + ".")
        if not result.solved:
            self._show_board(run)
            if run.progress.move_index == run.mid_after:
                self._point(run, "mid")
                self._show_board(run)  # the questions have pushed it off the screen

    def _hint(self, run: PuzzleRun) -> None:
        progress = run.progress
        if progress.move_index in run.revealed:  # repeated for free, so no help page
            self._console.nao(f"{progress.next_hint()} (already shown)")
            return
        self._help_page(run)
        before = progress.moves_revealed
        text = progress.next_hint()
        if progress.moves_revealed > before:
            run.revealed.add(progress.move_index)
        self._console.nao(f"{text} (hint {progress.n_hints} in this puzzle)")

    def _end(self, run: PuzzleRun, skipped: bool) -> None:
        reward = self._rewarded(run, skipped)
        if not skipped:
            self._console.nao("Well done, you solved it!")
        if reward:
            self._console.nao(REWARD_MESSAGE)
        if self.settings.end_points:
            self._point(run, "end", reward=reward, skipped=skipped)
        self._run = None

    def _rewarded(self, run: PuzzleRun, skipped: bool) -> bool:
        """As the plan says, or as the policy decides now (never a skipped puzzle)."""
        decide = (
            None
            if self.settings.policy is None
            else self.settings.policy.reward_decision(self._view)
        )
        if decide is None:
            return run.episode.rewarded and not skipped
        return decide(self._inputs(run, skipped=skipped), not skipped) and not skipped

    def _quit(self, run: PuzzleRun) -> None:
        self._console.nao("Okay, we stop here. A few last questions first.")
        label = self._label(run, "quit")
        self._questionnaire(run, "quit", label, self._inputs(run))
        self._closed = True
        self._console.nao("Thank you for playing!")
        raise _Stop

    # -- questionnaires and rows --

    def _point(
        self, run: PuzzleRun, kind: RowKind, reward: bool = False, skipped: bool = False
    ) -> None:
        """A data point: the inputs at this moment, then the questions."""
        inputs = self._inputs(run, reward=reward, skipped=skipped)
        self._questionnaire(run, kind, self._label(run, kind), inputs)
        run.questionnaires += 1
        run.last_questionnaire = run.clock.elapsed()

    def _help_page(self, run: PuzzleRun) -> None:
        if not self.settings.questionnaires["help"]:
            return
        label = self._label(run, "help")
        self._questionnaire(run, "help", label, dict.fromkeys(INPUT_IDS, math.nan))
        run.help_pages += 1

    def _questionnaire(
        self, run: PuzzleRun, kind: RowKind, label: str, inputs: dict[str, float]
    ) -> None:
        """Ask the kind's questions with the puzzle clock stopped and write the row.

        Interrupted, it writes the answers given so far (if any) before passing the
        interruption on: nothing answered is lost.
        """
        questions = self.settings.questionnaires[kind]
        answers: dict[str, float] = {}
        time = self._session_time()
        with run.clock.paused():
            try:
                self._ask_all(kind, questions, answers)
            except (KeyboardInterrupt, EOFError):
                if answers:
                    self._write(run, kind, label, inputs, answers, time)
                    self._closed = self._closed or kind == "quit"
                raise
        self._write(run, kind, label, inputs, answers, time)

    def _ask_all(
        self, kind: RowKind, questions: Sequence[Question], answers: dict[str, float]
    ) -> None:
        if not questions:
            return
        intro = "Before the hint, one question:" if kind == "help" else "Some questions:"
        self._console.say("")
        self._console.say(f"--- {intro} ---")
        for number, question in enumerate(questions, 1):
            value = ask_question(self._console, question, number, len(questions))
            record_answer(question, value, answers)
        self._console.say("--- thank you ---")

    def _label(self, run: PuzzleRun, kind: RowKind) -> str:
        """The study's sheet name for this row."""
        base = f"Step {run.counter}.{run.questionnaires}"
        suffix = {"end": ".puzzle_end", "quit": ".quit", "help": f".help.{run.help_pages}"}
        return base + suffix.get(kind, "")

    def _inputs(
        self, run: PuzzleRun, reward: bool = False, skipped: bool = False
    ) -> dict[str, float]:
        progress = run.progress
        return {
            "input.n_hints": float(progress.n_hints),
            "input.n_wrong_attempts": float(progress.total_wrong_attempts),
            "input.puzzle_difficulty": float(run.episode.difficulty),
            "input.proportion_of_moves_revealed": progress.proportion_of_moves_revealed,
            "input.time_to_solve": round(run.clock.elapsed(), 3),
            "input.nao_helping": 1.0,
            "input.nao_offering_rewards": float(self.settings.offering_rewards),
            "input.reward_given": float(reward),
            "input.skipped_puzzle": float(skipped),
        }

    def _session_time(self) -> float:
        return round(self.settings.resume.time_offset + self._clock() - self._start, 3)

    def _write(
        self,
        run: PuzzleRun,
        kind: RowKind,
        label: str,
        inputs: dict[str, float],
        answers: dict[str, float],
        time: float | None = None,
    ) -> None:
        row: dict[str, object] = {
            "participant": self.settings.participant,
            "session": self.settings.session,
            "index": self._index,
            "episode": run.counter,
            "kind": kind,
            "time": self._session_time() if time is None else time,
            "label": label,
            **inputs,
            **answers,
        }
        self._writer.write(row)
        self._rows.append(row)
        self._index += 1


# --- setting a session up ---------------------------------------------------------------------


def training_protocol() -> StudyProtocol:
    """The study's two training sessions (``data/training_protocol.yaml``)."""
    resource = resources.files("mmm_toolkit.contexts.chess").joinpath(PROTOCOL_RESOURCE)
    with resources.as_file(resource) as path:
        return load_protocol(path)


def resume_point(rows: Sequence[dict[str, object]]) -> Resume:
    """Where a session continues after its rows already in a file (index, episode, time)."""
    if not rows:
        return Resume()
    return Resume(
        next_index=max(_as_int(r["index"]) for r in rows) + 1,
        next_puzzle=max(_as_int(r["episode"]) for r in rows) + 1,
        time_offset=max(float(str(r["time"])) for r in rows),
    )


def _as_int(value: object) -> int:
    return int(float(str(value)))


def read_session_rows(path: Path, participant: str, session: int) -> list[dict[str, object]]:
    """The rows of one participant's session in a CSV file written by this module.

    A row of the participant without whole session, index and episode numbers and a finite time
    is located (a file without these columns is left to the check of its columns).
    """
    expected = "expected a session CSV written by `mmm chess play`; write to a new file"
    rows: list[dict[str, object]] = []
    try:
        with path.open(encoding="utf-8", newline="") as handle:
            reader = csv.DictReader(handle)
            for row in reader:
                if row.get("participant") != participant:
                    continue
                numbers = _row_numbers(row)
                if numbers is None:
                    raise DataError(
                        f"{path}:{reader.line_num}: no whole session, index and episode "
                        f"numbers, or no finite time, in this row; {expected}"
                    )
                if numbers == session:
                    rows.append(dict(row))
    except (UnicodeDecodeError, csv.Error) as error:
        raise InputUnreadableError(f"{path}: not readable ({error}); {expected}") from None
    return rows


def _row_numbers(row: dict[str, str]) -> int | None:
    """The session of a row whose counters are whole and time finite, else None."""
    try:
        session, *_ = (_as_int(row[name]) for name in ("session", "index", "episode"))
        return session if math.isfinite(float(row["time"])) else None
    except (KeyError, TypeError, ValueError, OverflowError):
        return None


def planned_levels(episodes: Sequence[Episode]) -> dict[int, int]:
    """How many puzzles of each level the plan needs."""
    counts: dict[int, int] = {}
    for episode in episodes:
        counts[episode.difficulty] = counts.get(episode.difficulty, 0) + 1
    return counts


def shortfalls(pool: PuzzlePool, episodes: Sequence[Episode]) -> list[str]:
    """A line per level at which the pool has fewer puzzles than the plan needs."""
    return [
        f"level {level}: {pool.remaining(level)} puzzles for {needed} planned"
        for level, needed in sorted(planned_levels(episodes).items())
        if pool.remaining(level) < needed
    ]


def default_console() -> Console:
    """The process's terminal: standard input and output."""
    return Console(StreamReader(sys.stdin), sys.stdout)


# --- the sidecar record -----------------------------------------------------------------------


def meta_path(out: Path) -> Path:
    """``<out>.meta.yaml``: how the rows of `out` were produced, one entry per run."""
    return out.with_name(out.name + ".meta.yaml")


def read_meta(path: Path) -> dict[str, Any]:
    """The sidecar's content; an empty record if there is none yet."""
    if not path.is_file():
        return {"runs": []}
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as error:
        raise DataError(f"{path}: cannot read the session record: {error}") from error
    if not isinstance(data, dict) or not isinstance(data.get("runs"), list):
        raise DataError(f"{path}: not a session record (a mapping with a 'runs' list)")
    return data


def earlier_runs(meta: dict[str, Any], participant: str, session: int) -> list[dict[str, Any]]:
    """The recorded runs of one participant's session, oldest first."""
    return [
        run
        for run in meta["runs"]
        if isinstance(run, dict)
        and run.get("participant") == participant
        and run.get("session") == session
    ]


def played_puzzles(runs: Sequence[dict[str, Any]]) -> set[str]:
    """Ids of the puzzles shown in these runs: a continued session must not repeat them."""
    return {str(entry["id"]) for run in runs for entry in run.get("puzzles_played") or []}


class SessionRecord:
    """Keeps the sidecar up to date: the run's settings, each puzzle shown, how it ended.

    The file is replaced atomically at every change, so it is complete after a crash too.
    """

    def __init__(self, path: Path, run: dict[str, Any]) -> None:
        self.path = path
        self.meta = read_meta(path)
        self.run: dict[str, Any] = {**run, "puzzles_played": [], "ended": "running"}
        self.meta["runs"].append(self.run)
        self._save()

    def puzzle_started(self, counter: int, puzzle: Puzzle) -> None:
        entry = {"puzzle": counter, "id": puzzle.id, "level": puzzle.level, "fen": puzzle.fen}
        self.run["puzzles_played"].append(entry)
        self._save()

    def finish(self, outcome: str, rows_written: int) -> None:
        """Record how the run ended (a SessionOutcome, or "crashed") and its row count."""
        self.run["ended"] = str(outcome)
        self.run["rows_written"] = rows_written
        self._save()

    def _save(self) -> None:
        temporary = self.path.with_name(self.path.name + ".tmp")
        temporary.write_text(yaml.safe_dump(self.meta, sort_keys=False), encoding="utf-8")
        os.replace(temporary, self.path)


# --- a controlled session (mmm control --live) ------------------------------------------------


def controlled_session(
    spec: ModelSpec,
    protocol: StudyProtocol,
    policy: Policy,
    *,
    participant: str,
    session: int,
    out: Path,
    seed: int,
    console: Console | None = None,
    clock: Clock | None = None,
) -> tuple[SessionOutcome, int]:
    """A live session whose puzzles and rewards `policy` chooses; (outcome, rows written).

    The protocol gives the questionnaires and data points; the puzzles are the shipped ones,
    drawn with `seed`.
    """
    from mmm_toolkit.contexts.chess.puzzles import shipped_puzzles

    questionnaires = build_questionnaires(spec, protocol)
    rules = protocol.data_points
    settings = SessionSettings(
        participant=participant,
        session=session,
        episodes=(),
        questionnaires=questionnaires,
        timer_seconds=rules.timer_seconds,
        mid_points=rules.mid,
        end_points=rules.end,
        policy=policy,
    )
    pool = PuzzlePool(shipped_puzzles().puzzles)
    writer = RowWriter(out, session_columns(questionnaires))
    try:
        chess_session = ChessSession(
            settings,
            pool,
            np.random.default_rng(seed),
            console or default_console(),
            writer,
            clock or time.monotonic,
        )
        outcome = chess_session.run()
    finally:
        writer.close()
    return outcome, writer.rows_written
