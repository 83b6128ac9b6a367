"""The live terminal session: a scripted person on a fake clock, the CLI, and a real pty."""

from __future__ import annotations

import io
import math
import os
import pty
import select
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.contexts.chess.puzzles import PuzzlePool, parse_puzzles
from mmm_toolkit.contexts.chess.study_import import COLUMNS
from mmm_toolkit.contexts.chess.terminal import (
    ChessSession,
    Console,
    SessionOutcome,
    SessionSettings,
    build_questionnaires,
    render_board,
    session_columns,
    training_protocol,
)
from mmm_toolkit.data.sessions import read_sessions, validate_sessions
from mmm_toolkit.errors import Severity
from mmm_toolkit.live.questionnaire import Question, parse_scale_answer, parse_yes_no
from mmm_toolkit.live.rows import RowWriter
from mmm_toolkit.protocol import Episode

REPO = Path(__file__).resolve().parents[2]
MODEL = REPO / "models" / "chess_nao.yaml"
HEADER = "PuzzleId,FEN,Moves,Rating,RatingDeviation,Popularity,NbPlays,Themes,GameUrl,OpeningTags"
# From the lichess sample: one puzzle at each of levels 0, 1 and 2.
FORK = (  # level 0, White: Ng6+ Kg8 Nxe7+
    "08sUm,r1r4k/4qpp1/n3B2p/1pppP2P/2nP1N2/P2R2P1/2Q2P2/R5K1 b - - 0 31,"
    "f7e6 f4g6 h8g8 g6e7,676,,95,,crushing fork middlegame short,,"
)
LEVEL_1 = (
    "017qa,3rr1k1/p1n2pp1/1p1q3p/2pBR3/8/5N1P/PP2QPP1/4R1K1 b - - 0 21,"
    "c7d5 e5e8 d8e8 e2e8,1004,,77,,crushing kingsideAttack middlegame short,,"
)
LEVEL_2 = (
    "01StK,1r4k1/5pp1/2Bp3p/q2P4/8/1Pb5/P2Q2PP/1K1R4 w - - 0 27,"
    "d2d3 b8b3 a2b3 a5a1 b1c2 a1b2,1326,,78,,endgame long mate mateIn3 sacrifice,,"
)
SECOND_FORK = (  # level 0, another one for sessions that need two
    "02aw9,4n1k1/Q4p2/3p3p/p1pP1qp1/8/Pr4P1/6PP/5R1K w - - 0 37,"
    "f1f5 b3b1 f5f1 b1f1,641,,80,,backRankMate endgame mate mateIn2 short,,"
)
INTERRUPT = "<Ctrl-C>"
ANSWER_SECONDS = 5.0


class FakeClock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@dataclass
class Typed:
    """A line the person types after `seconds` of thinking."""

    text: str
    seconds: float = ANSWER_SECONDS


class ScriptedReader:
    """Plays the script on the fake clock; a read with a timeout gives up like a terminal.

    A line whose thinking time outlasts a timeout is put aside: the person answers the
    questions that interrupt them (the following lines), then goes on thinking and types it.
    """

    def __init__(self, script: Sequence[Typed | str], clock: FakeClock) -> None:
        self.steps = [s if isinstance(s, Typed) else Typed(s) for s in script]
        self.clock = clock
        self.discarded = 0
        self._aside: Typed | None = None

    def read_line(self, timeout: float | None = None) -> str | None:
        if timeout is not None and self._aside is not None:
            self.steps.insert(0, self._aside)
            self._aside = None
        if not self.steps:
            raise EOFError
        step = self.steps.pop(0)
        if timeout is not None and step.seconds > timeout:
            self.clock.now += timeout
            self._aside = Typed(step.text, step.seconds - timeout)
            return None
        self.clock.now += step.seconds
        if step.text == INTERRUPT:
            raise KeyboardInterrupt
        return step.text

    def discard_pending(self) -> None:
        self.discarded += 1


@dataclass
class Played:
    outcome: SessionOutcome
    rows: pd.DataFrame
    screen: str
    reader: ScriptedReader
    path: Path


def _answers(*values: int | str) -> list[Typed]:
    return [Typed(str(v)) for v in values]


SEVEN = _answers(5, 3, 4, 5, 6, 7, 8)  # raw answers of a full mid/timer/quit page


def play(
    tmp_path: Path,
    script: Sequence[Typed | str],
    episodes: Sequence[Episode],
    puzzles: Sequence[str] = (FORK, LEVEL_1, LEVEL_2),
) -> Played:
    clock = FakeClock()
    reader = ScriptedReader(script, clock)
    out = io.StringIO()
    spec = load_model(MODEL).spec
    questionnaires = build_questionnaires(spec, training_protocol())
    settings = SessionSettings("P01", 1, episodes, questionnaires)
    pool = PuzzlePool(parse_puzzles("\n".join([HEADER, *puzzles])).puzzles)
    path = tmp_path / "session.csv"
    writer = RowWriter(path, session_columns(questionnaires))
    session = ChessSession(
        settings, pool, np.random.default_rng(0), Console(reader, out), writer, clock
    )
    outcome = session.run()
    writer.close()
    return Played(outcome, read_sessions(path), out.getvalue(), reader, path)


def _errors(rows: pd.DataFrame) -> list[str]:
    problems = validate_sessions(rows, "session.csv")
    return [p.as_text() for p in problems if p.severity is Severity.ERROR]


# --- a whole scripted session -----------------------------------------------------------------

EPISODES = [
    Episode(0, 0, 0, rewarded=True),
    Episode(1, 0, 2, rewarded=True),  # skipped: the planned reward is not given
    Episode(2, 0, 1, rewarded=False),
]
MAIN_SCRIPT: list[Typed | str] = [
    # puzzle 0, the fork (White): an illegal move, nonsense, a wrong move, then Ng6+ in SAN
    Typed("e2e4", 4),
    Typed("hello", 2),
    Typed("Qb3", 3),
    Typed("Ng6+", 10),
    # mid questionnaire; the second answer is given twice wrong before it is valid
    Typed("5"),
    Typed("11"),
    Typed("x"),
    *_answers(3, 4, 5, 6, 7, 8),
    # three hints, each after its help page; the fourth repeats the move without a page
    Typed("hint", 3),
    Typed("2"),
    Typed("hint", 3),
    Typed("3"),
    Typed("hint", 3),
    Typed("4"),
    Typed("hint", 1),
    Typed("g6e7", 6),  # the second move in UCI: solved
    *_answers(1, 2, 3, 4, 5, 6, 7, "y", ""),
    # puzzle 1 (level 2): 250 s of thinking, so a timer page at 200 s, then a skip
    Typed("skip", 250),
    *SEVEN,  # the timer page
    *_answers(9, 2, 1, 0, 9, 8, 7, "n", "n"),  # the end page of the skipped puzzle
    # puzzle 2 (level 1): quit at once
    Typed("quit", 7),
    *SEVEN,
]


@pytest.fixture
def session(tmp_path: Path) -> Played:
    return play(tmp_path, MAIN_SCRIPT, EPISODES)


def test_session_rows_follow_the_protocol(session: Played) -> None:
    rows = session.rows
    assert session.outcome is SessionOutcome.QUIT
    assert list(rows["kind"]) == ["mid", "help", "help", "help", "end", "timer", "end", "quit"]
    assert list(rows["episode"]) == [0, 0, 0, 0, 0, 1, 1, 2]
    assert list(rows["index"]) == list(range(8))
    assert list(rows["label"]) == [
        "Step 0.0",
        "Step 0.1.help.0",
        "Step 0.1.help.1",
        "Step 0.1.help.2",
        "Step 0.1.puzzle_end",
        "Step 1.0",
        "Step 1.1.puzzle_end",
        "Step 2.0.quit",
    ]
    assert not session.reader.steps  # every scripted line was read


def test_file_has_the_study_importers_shape_and_validates(session: Played) -> None:
    assert list(session.rows.columns) == COLUMNS
    assert _errors(session.rows) == []


def test_inputs_are_cumulative_and_reset_per_puzzle(session: Played) -> None:
    rows = session.rows.set_index("label")
    mid, end = rows.loc["Step 0.0"], rows.loc["Step 0.1.puzzle_end"]
    # Qb3 counted once; e2e4 (illegal) and 'hello' (unparseable) not at all.
    assert mid["input.n_wrong_attempts"] == 1 and mid["input.n_hints"] == 0
    assert end["input.n_wrong_attempts"] == 1
    assert end["input.n_hints"] == 3  # theme, piece, move; the repeat is free
    assert end["input.proportion_of_moves_revealed"] == 0.5
    assert end["input.reward_given"] == 1 and end["input.skipped_puzzle"] == 0
    timer, skipped = rows.loc["Step 1.0"], rows.loc["Step 1.1.puzzle_end"]
    assert timer["input.n_hints"] == 0 and timer["input.puzzle_difficulty"] == 2
    assert skipped["input.skipped_puzzle"] == 1
    assert skipped["input.reward_given"] == 0  # planned, but never after a skip
    quit_row = rows.loc["Step 2.0.quit"]
    assert quit_row["input.puzzle_difficulty"] == 1 and quit_row["input.reward_given"] == 0
    help_inputs = rows.loc["Step 0.1.help.0", [c for c in COLUMNS if c.startswith("input.")]]
    assert help_inputs.isna().all()  # as the importer: help rows carry no inputs


def test_time_to_solve_excludes_the_questionnaires(session: Played) -> None:
    rows = session.rows.set_index("label")
    # Thinking before the mid point: 4 + 2 + 3 + 10 s; the 9 answers (5 s each) do not count.
    assert rows.loc["Step 0.0", "input.time_to_solve"] == pytest.approx(19.0)
    # Then 4 hint lines (3+3+3+1 s) and the final move (6 s); the help pages do not count.
    assert rows.loc["Step 0.1.puzzle_end", "input.time_to_solve"] == pytest.approx(35.0)
    assert rows.loc["Step 1.0", "input.time_to_solve"] == pytest.approx(200.0)
    assert rows.loc["Step 1.1.puzzle_end", "input.time_to_solve"] == pytest.approx(250.0)
    # The session clock counts everything: puzzle 0 took 35 s + 9 + 3 + 9 answers.
    assert rows.loc["Step 0.0", "time"] == pytest.approx(19.0)
    assert rows.loc["Step 1.0", "time"] == pytest.approx(35.0 + 21 * ANSWER_SECONDS + 200.0)


def test_answers_are_mapped_and_raw_kept(session: Played) -> None:
    rows = session.rows.set_index("label")
    mid = rows.loc["Step 0.0"]
    assert mid["belief.game_difficulty:raw"] == 5 and mid["belief.game_difficulty"] == 0
    # '11' and 'x' were refused; the 3 that followed is the answer.
    assert mid["goal.change_game_difficulty:raw"] == 3
    assert mid["goal.change_game_difficulty"] == pytest.approx(-0.4)
    assert mid["emotion.bored:raw"] == 8 and mid["emotion.bored"] == pytest.approx(0.6)
    assert pd.isna(rows.loc["Step 0.0", "action.ask_easier_game"])
    end = rows.loc["Step 0.1.puzzle_end"]
    assert end["action.ask_easier_game"] == 1 and end["action.ask_harder_game"] == 0
    assert end["belief.game_difficulty"] == pytest.approx(-0.8)
    help_page = rows.loc["Step 0.1.help.1"]
    assert help_page["goal.get_help:raw"] == 3 and help_page["goal.get_help"] == pytest.approx(-0.4)
    assert help_page[[c for c in COLUMNS if c.endswith(":raw")]].notna().sum() == 1
    assert rows.loc["Step 2.0.quit", "emotion.bored:raw"] == 8


def test_screen_says_what_happened(session: Played) -> None:
    screen = session.screen
    assert "You play White. White to move." in screen
    assert "'e2e4' is not a legal move here: not counted" in screen
    assert "Qb3 is not the solution; try again (wrong attempt 1 at this move)." in screen
    assert "Ng6+ is correct; the opponent replies Kg8." in screen
    assert "Please type a whole number from 0 to 10." in screen
    assert screen.count("Before the hint, one question:") == 3
    assert "Nao: Theme: Fork. (hint 1 in this puzzle)" in screen
    assert "Nao: Move your knight on g6. (hint 2 in this puzzle)" in screen
    assert "Nao: Play Nxe7+. (already shown)" in screen
    assert screen.count("Nao: Great job!") == 1  # puzzle 1's reward is lost to the skip
    assert "You play Black. Black to move." in screen
    assert session.reader.discarded == 1  # the timer dropped the half-typed line


# --- interruptions ----------------------------------------------------------------------------


def test_interrupt_during_a_questionnaire_keeps_its_answers(tmp_path: Path) -> None:
    script = [Typed("Ng6+", 8), *_answers(5, 3, 4), Typed(INTERRUPT)]
    played = play(tmp_path, script, EPISODES)
    assert played.outcome is SessionOutcome.INTERRUPTED
    rows = played.rows
    assert list(rows["kind"]) == ["mid", "quit"]
    mid = rows.iloc[0]
    assert mid["goal.quit_game:raw"] == 4 and math.isnan(mid["goal.get_help:raw"])
    assert rows.iloc[1]["input.time_to_solve"] == pytest.approx(8.0)
    assert _errors(rows) == []
    assert "Session interrupted. 2 rows saved." in played.screen


def test_end_of_input_at_the_move_prompt_closes_with_a_quit_row(tmp_path: Path) -> None:
    played = play(tmp_path, [Typed("Qb3", 12)], EPISODES)
    assert played.outcome is SessionOutcome.END_OF_INPUT
    quit_row = played.rows.iloc[-1]
    assert quit_row["kind"] == "quit" and quit_row["label"] == "Step 0.0.quit"
    assert quit_row["input.time_to_solve"] == pytest.approx(12.0)
    # The wrong try belongs to a move not completed: like the study, not yet counted.
    assert quit_row["input.n_wrong_attempts"] == 0
    assert quit_row[[c for c in COLUMNS if c.endswith(":raw")]].isna().all()


def test_an_interrupted_quit_page_is_the_last_row(tmp_path: Path) -> None:
    script = [Typed("quit", 3), *_answers(1, 2), Typed(INTERRUPT)]
    played = play(tmp_path, script, EPISODES)
    assert list(played.rows["kind"]) == ["quit"]
    assert played.rows.iloc[0]["goal.change_game_difficulty:raw"] == 2


def test_the_session_ends_when_a_level_runs_out(tmp_path: Path) -> None:
    episodes = [Episode(0, 0, 0, False), Episode(1, 0, 0, False)]
    script = [Typed("Ng6+"), *SEVEN, Typed("Nxe7+"), *_answers(5, 5, 5, 5, 5, 5, 5, "", "")]
    played = play(tmp_path, script, episodes, puzzles=[FORK])
    assert played.outcome is SessionOutcome.OUT_OF_PUZZLES
    assert list(played.rows["kind"]) == ["mid", "end"]
    assert "No puzzle of level 0 is left" in played.screen


# --- pieces -----------------------------------------------------------------------------------


def test_board_is_shown_from_the_players_side() -> None:
    import chess

    board = chess.Board()
    white = render_board(board, chess.WHITE).splitlines()
    black = render_board(board, chess.BLACK).splitlines()
    assert white[0].split() == list("abcdefgh") and white[1].startswith("  8 r n b q k")
    assert black[0].split() == list("hgfedcba") and black[1].startswith("  1 R N B K Q")


def test_answer_parsing() -> None:
    assert parse_scale_answer(" 10 ", (0, 10)) == 10
    assert [parse_scale_answer(t, (0, 10)) for t in ("11", "-1", "5.5", "", "five")] == [None] * 5
    assert [parse_yes_no(t) for t in ("y", "YES", "n", "", "1", "0", "maybe")] == [
        1,
        1,
        0,
        0,
        1,
        0,
        None,
    ]


def test_questions_come_from_the_model() -> None:
    spec = load_model(MODEL).spec
    questionnaires = build_questionnaires(spec, training_protocol())
    belief = questionnaires["mid"][0]
    assert belief == Question(
        "belief.game_difficulty",
        "the difficulty of the game is:",
        (0, 10),
        "too easy",
        "too difficult",
    )
    assert [q.id for q in questionnaires["help"]] == ["goal.get_help"]
    assert [q.id for q in questionnaires["end"][-2:]] == [
        "action.ask_easier_game",
        "action.ask_harder_game",
    ]
    assert len(questionnaires["quit"]) == len(questionnaires["timer"]) == 7


# --- the command --------------------------------------------------------------------------------


def _cli(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, lines: Sequence[str], *extra: str) -> int:
    monkeypatch.setattr(sys, "stdin", io.StringIO("".join(f"{line}\n" for line in lines)))
    puzzles = tmp_path / "puzzles.csv"
    puzzles.write_text("\n".join([HEADER, FORK, SECOND_FORK]) + "\n")
    args = ["chess", "play", "--participant", "P07", "--session", "1", "--model", str(MODEL)]
    args += ["--puzzles", str(puzzles), "-o", str(tmp_path / "s.csv"), *extra]
    return main(args)


def test_cli_continues_a_session_with_append(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    quit_now = ["quit", "5", "5", "5", "5", "5", "5", "5"]
    assert _cli(tmp_path, monkeypatch, quit_now, "--seed", "11") == 0
    assert _cli(tmp_path, monkeypatch, quit_now) == 1  # refuses to overwrite
    assert "exists; pass --append" in capsys.readouterr().err
    assert _cli(tmp_path, monkeypatch, quit_now, "--append") == 0
    rows = read_sessions(tmp_path / "s.csv")
    assert list(rows["index"]) == [0, 1] and list(rows["episode"]) == [0, 1]
    assert list(rows["kind"]) == ["quit", "quit"]
    meta = yaml.safe_load((tmp_path / "s.csv.meta.yaml").read_text())
    first, second = meta["runs"]
    assert first["seed"] == second["seed"] == 11  # the continuation keeps the plan's seed
    assert {first["participant"], second["participant"]} == {"P07"}
    assert first["ended"] == second["ended"] == "quit"
    ids = [run["puzzles_played"][0]["id"] for run in meta["runs"]]
    assert sorted(ids) == ["02aw9", "08sUm"]  # no puzzle is shown twice in a session
    assert {"model", "puzzles", "started", "tool_version"} <= set(first)


# --- a real terminal --------------------------------------------------------------------------


class Pty:
    """A child process on a pseudo-terminal, read with select and a deadline."""

    def __init__(self, argv: Sequence[str], cwd: Path) -> None:
        pid, fd = pty.fork()
        if pid == 0:  # the child: never returns into pytest
            try:
                os.chdir(cwd)
                os.execv(argv[0], list(argv))
            finally:
                os._exit(127)
        self.pid, self.fd = pid, fd
        self.screen = b""
        self._seen = 0

    def expect(self, text: str, timeout: float = 30.0) -> None:
        """Read until `text` appears after what was already matched."""
        needle, deadline = text.encode(), time.monotonic() + timeout
        while needle not in self.screen[self._seen :]:
            if not self._read(deadline - time.monotonic()):
                tail = self.screen[-600:].decode(errors="replace")
                raise AssertionError(f"{text!r} did not appear; the screen ends with:\n{tail}")
        self._seen = self.screen.index(needle, self._seen) + len(needle)

    def send(self, data: bytes) -> None:
        os.write(self.fd, data)

    def finish(self, timeout: float = 30.0) -> int:
        """Read to the end of output and return the exit status."""
        deadline = time.monotonic() + timeout
        while self._read(deadline - time.monotonic()):
            pass
        for _ in range(100):
            done, status = os.waitpid(self.pid, os.WNOHANG)
            if done:
                return os.waitstatus_to_exitcode(status)
            time.sleep(0.05)
        raise AssertionError("the session did not exit")

    def kill(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass
        os.close(self.fd)

    def _read(self, timeout: float) -> bool:
        """One chunk; False at the end of output or when the time is up."""
        if timeout <= 0 or not select.select([self.fd], [], [], timeout)[0]:
            return False
        try:
            chunk = os.read(self.fd, 4096)
        except OSError:  # EIO: the child closed the terminal
            return False
        self.screen += chunk
        return bool(chunk)


@pytest.mark.skipif(sys.platform == "win32", reason="needs a POSIX pseudo-terminal")
def test_ctrl_c_in_a_real_terminal_keeps_the_answered_rows(tmp_path: Path) -> None:
    puzzles = tmp_path / "puzzles.csv"
    puzzles.write_text("\n".join([HEADER, FORK]) + "\n")
    out = tmp_path / "live.csv"
    argv = [sys.executable, "-m", "mmm_toolkit.cli.main", "chess", "play"]
    argv += ["--participant", "T1", "--session", "1", "--model", str(MODEL), "--seed", "3"]
    argv += ["--puzzles", str(puzzles), "-o", str(out)]
    child = Pty(argv, REPO)
    try:
        child.expect("White to move.")
        child.expect("move> ")
        child.send(b"Qb3\r")
        child.expect("wrong attempt 1 at this move")
        child.send(b"Ng6+\r")
        for answer in (b"5", b"42", b"3", b"4", b"5", b"6", b"7", b"8"):
            child.expect("0-10> ")
            child.send(answer + b"\r")
        child.expect("--- thank you ---")
        child.expect("move> ")
        child.send(b"\x03")
        child.expect("Session interrupted. 2 rows saved.")
        status = child.finish()
    finally:
        child.kill()
    screen = child.screen.decode(errors="replace")
    assert "Traceback" not in screen
    assert status == 130
    rows = read_sessions(out)
    assert list(rows["kind"]) == ["mid", "quit"]
    assert rows.iloc[0]["input.n_wrong_attempts"] == 1
    assert list(rows.iloc[0][[c for c in COLUMNS if c.endswith(":raw")]]) == [5, 3, 4, 5, 6, 7, 8]
    assert _errors(rows) == []
    meta = yaml.safe_load(out.with_name("live.csv.meta.yaml").read_text())
    assert meta["runs"][0]["ended"] == "interrupted" and meta["runs"][0]["seed"] == 3


# --- every opponent move is announced ----------------------------------------------------------


def _boards(screen: str) -> list[str]:
    """The line said just before each drawing of the board (framed by its file letters, above
    and below), without the prompt it may follow."""
    lines = screen.splitlines()
    frames = [i for i, line in enumerate(lines) if line.strip() == "a b c d e f g h"]
    return [lines[i - 1].removeprefix("move> ") for i in frames[::2]]


def test_every_drawing_of_the_board_names_the_opponent_move_before_it(tmp_path: Path) -> None:
    # The fork (moves f7e6 f4g6 h8g8 g6e7): Black's set-up f7xe6 is fxe6, Black's reply to
    # Ng6+ is the king's Kg8; the board is drawn after the reply and again after the mid page.
    script = [Typed("Ng6+", 8), *SEVEN, Typed("board", 2), Typed(INTERRUPT)]
    played = play(tmp_path, script, EPISODES)
    before = _boards(played.screen)
    assert before == [
        "Black played fxe6.",
        "Black played Kg8.",
        "Black played Kg8.",
        "Black played Kg8.",
    ]


def test_the_opponent_move_of_a_board(tmp_path: Path) -> None:
    import chess

    from mmm_toolkit.contexts.chess.terminal import opponent_move

    board = chess.Board()
    assert opponent_move(board, chess.WHITE) is None  # nothing played yet
    board.push_san("e4")
    assert opponent_move(board, chess.BLACK) == "e4"
    assert opponent_move(board, chess.WHITE) is None  # the player's own move
    board.push_san("Nf6")
    assert opponent_move(board, chess.WHITE) == "Nf6"
