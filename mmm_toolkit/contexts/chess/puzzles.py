"""Lichess chess puzzles: loading, checking, difficulty levels, selection, hints and attempts.

A puzzle follows the lichess puzzle CSV convention: ``FEN`` is the position *before* the
opponent's set-up move, ``Moves`` starts with that set-up move and then alternates player /
opponent, ending with a player move.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from importlib import resources
from pathlib import Path

import chess
import numpy as np

from mmm_toolkit.errors import ContextError, InputUnreadableError, describe

REQUIRED_COLUMNS = ("PuzzleId", "FEN", "Moves", "Rating")
LICHESS_COLUMNS = (
    "PuzzleId",
    "FEN",
    "Moves",
    "Rating",
    "RatingDeviation",
    "Popularity",
    "NbPlays",
    "Themes",
    "GameUrl",
    "OpeningTags",
)

# (level, lowest rating, highest rating), both ends inclusive. The study's bands as written in
# the reference semantics (1240-1440, ...) and as measured in the sample data (1241-1439, ...)
# differ by a point at some ends; these bands contain both.
RATING_BANDS: tuple[tuple[int, int, int], ...] = (
    (0, 600, 800),
    (1, 920, 1120),
    (2, 1240, 1440),
    (3, 1560, 1760),
    (4, 1880, 2080),
    (5, 2200, 2400),
)
LEVELS: tuple[int, ...] = tuple(level for level, _, _ in RATING_BANDS)

SHIPPED_PUZZLES = "data/puzzles.csv"


def level_for_rating(rating: int) -> int | None:
    """The difficulty level whose rating band contains `rating`, or None (unrated)."""
    for level, low, high in RATING_BANDS:
        if low <= rating <= high:
            return level
    return None


@dataclass(frozen=True)
class Puzzle:
    """One puzzle; `moves` are UCI strings, the first one being the opponent's set-up move."""

    id: str
    fen: str
    moves: tuple[str, ...]
    rating: int
    themes: tuple[str, ...] = ()
    # Derived from the rating so that a puzzle can never disagree with the band table.
    level: int | None = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "level", level_for_rating(self.rating))

    @property
    def n_half_moves(self) -> int:
        """Half-moves after the set-up move (the study's N)."""
        return len(self.moves) - 1

    @property
    def n_player_moves(self) -> int:
        """Moves the player has to find: ceil(N / 2)."""
        return len(self.moves) // 2

    def board_at(self, half_moves: int) -> chess.Board:
        """The position after the first `half_moves` entries of `moves` (0 = the FEN)."""
        board = chess.Board(self.fen)
        for uci in self.moves[:half_moves]:
            board.push_uci(uci)
        return board

    def start_board(self) -> chess.Board:
        """The position the player sees: after the opponent's set-up move."""
        return self.board_at(1)


# --- checking -------------------------------------------------------------------------------


def _fen_problem(fen: str) -> str | None:
    try:
        board = chess.Board(fen)
    except ValueError as error:
        return f"FEN {describe(fen)} is invalid: {error}"
    status = board.status()
    if status != chess.STATUS_VALID:
        flags = ", ".join((flag.name or "").lower() for flag in chess.Status if flag in status)
        return f"FEN {describe(fen)} is not a legal position ({flags})"
    return None


def _moves_problem(fen: str, moves: Sequence[str]) -> str | None:
    if len(moves) < 2:
        return "Moves needs the set-up move and at least one solution move"
    if len(moves) % 2 != 0:
        # An even count after the set-up move would end on an opponent move.
        return (
            f"{len(moves) - 1} half-moves after the set-up move: the solution must end with "
            "a player move, so it needs an odd number"
        )
    board = chess.Board(fen)
    for number, uci in enumerate(moves, start=1):
        try:
            move = chess.Move.from_uci(uci)
        except chess.InvalidMoveError:
            return f"move {number} {describe(uci)} is not a UCI move"
        if not board.is_legal(move):
            return f"move {number} {uci!r} is illegal in position {board.fen()}"
        board.push(move)
    return None


def check_puzzle(puzzle: Puzzle) -> str | None:
    """Why `puzzle` is unusable (bad FEN, illegal move, wrong length), or None when it is fine."""
    return _fen_problem(puzzle.fen) or _moves_problem(puzzle.fen, puzzle.moves)


@dataclass(frozen=True)
class InvalidPuzzle:
    """A row that is not a usable puzzle; `line` is its 1-based line in the file."""

    id: str
    line: int
    reason: str


@dataclass(frozen=True)
class PuzzleFile:
    """The result of reading a puzzle file: the valid puzzles and the rejected rows."""

    source: str
    puzzles: tuple[Puzzle, ...]
    invalid: tuple[InvalidPuzzle, ...]

    def count_by_level(self) -> dict[int, int]:
        """Valid puzzles per level, every level present."""
        counts = dict.fromkeys(LEVELS, 0)
        for puzzle in self.puzzles:
            if puzzle.level is not None:
                counts[puzzle.level] += 1
        return counts

    @property
    def unrated(self) -> int:
        """Valid puzzles whose rating is outside every band."""
        return sum(1 for puzzle in self.puzzles if puzzle.level is None)


def _row_to_puzzle(row: Mapping[str, str]) -> Puzzle | str:
    puzzle_id = row["PuzzleId"]
    if not puzzle_id:
        return "PuzzleId is empty"
    try:
        rating = int(row["Rating"])
    except ValueError:
        return f"Rating {describe(row['Rating'])} is not an integer"
    puzzle = Puzzle(
        id=puzzle_id,
        fen=row["FEN"],
        moves=tuple(row["Moves"].split()),
        rating=rating,
        themes=tuple(row.get("Themes", "").split()),
    )
    return check_puzzle(puzzle) or puzzle


def _read_table(text: str, source: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the non-blank rows with their line numbers."""
    if "\x00" in text:
        raise InputUnreadableError(f"{source}: binary data, not a puzzle CSV file")
    reader = csv.reader(io.StringIO(text.removeprefix("\ufeff")))
    try:
        header = [name.strip() for name in next(reader, [])]
        rows = [(reader.line_num, cells) for cells in reader if any(c.strip() for c in cells)]
    except csv.Error as error:
        raise InputUnreadableError(f"{source}: not a CSV file ({error})") from error
    if not header:
        raise InputUnreadableError(f"{source}: empty file, expected a lichess puzzle CSV header")
    missing = [name for name in REQUIRED_COLUMNS if name not in header]
    if missing:
        names = ", ".join(repr(name) for name in missing)
        plural = "s" if len(missing) > 1 else ""
        raise InputUnreadableError(
            f"{source}: not a lichess puzzle file: missing required column{plural} {names}"
        )
    return header, rows


def parse_puzzles(text: str, source: str = "<text>") -> PuzzleFile:
    """Read lichess puzzle CSV text; bad rows become `InvalidPuzzle`s.

    Only a text that is no puzzle table at all (binary, empty, no required column) raises
    InputUnreadableError.
    """
    header, rows = _read_table(text, source)
    puzzles: list[Puzzle] = []
    invalid: list[InvalidPuzzle] = []
    first_line: dict[str, int] = {}
    for line, cells in rows:
        # Missing trailing cells read as empty; extra cells are ignored.
        row = {name: (cells[i].strip() if i < len(cells) else "") for i, name in enumerate(header)}
        result = _row_to_puzzle(row)
        puzzle_id = row["PuzzleId"]
        if isinstance(result, Puzzle) and puzzle_id in first_line:
            result = f"duplicate PuzzleId (first on line {first_line[puzzle_id]})"
        if isinstance(result, Puzzle):
            first_line[puzzle_id] = line
            puzzles.append(result)
        else:
            invalid.append(InvalidPuzzle(puzzle_id, line, result))
    return PuzzleFile(source, tuple(puzzles), tuple(invalid))


def load_puzzles(path: str | Path) -> PuzzleFile:
    """Read a lichess puzzle CSV file; raises InputUnreadableError when it cannot be read."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as error:
        raise InputUnreadableError(f"{path}: no such file") from error
    except UnicodeDecodeError as error:
        raise InputUnreadableError(f"{path}: not a UTF-8 text file") from error
    except OSError as error:
        raise InputUnreadableError(f"{path}: cannot be read ({error.strerror})") from error
    return parse_puzzles(text, str(path))


def shipped_puzzles() -> PuzzleFile:
    """The puzzle set shipped with the toolkit (at least 12 puzzles per level, all valid).

    Twelve is the most a 30-puzzle training session needs of one level.
    """
    resource = resources.files(__package__ or "mmm_toolkit.contexts.chess") / SHIPPED_PUZZLES
    return parse_puzzles(resource.read_text(encoding="utf-8"), f"<shipped {SHIPPED_PUZZLES}>")


# --- selection ------------------------------------------------------------------------------


class PuzzlePool:
    """Puzzles per level, drawn at random without repeats within one session."""

    def __init__(self, puzzles: Iterable[Puzzle]) -> None:
        by_level: dict[int, list[Puzzle]] = {level: [] for level in LEVELS}
        seen: set[str] = set()
        for puzzle in puzzles:
            # Unrated puzzles have no level to be drawn at; duplicates would allow repeats.
            if puzzle.level is not None and puzzle.id not in seen:
                seen.add(puzzle.id)
                by_level[puzzle.level].append(puzzle)
        self._by_level = {level: tuple(found) for level, found in by_level.items()}
        self._used: set[str] = set()

    def puzzles(self, level: int) -> tuple[Puzzle, ...]:
        """The pool of one level in file order (the study's `Puzzle number` indexes it)."""
        self._check_level(level)
        return self._by_level[level]

    def remaining(self, level: int) -> int:
        """Puzzles of `level` not yet drawn in this session."""
        return sum(1 for puzzle in self.puzzles(level) if puzzle.id not in self._used)

    def draw(self, level: int, rng: np.random.Generator) -> Puzzle:
        """A uniformly random puzzle of `level` not drawn before in this session."""
        candidates = [p for p in self.puzzles(level) if p.id not in self._used]
        if not candidates:
            size = len(self._by_level[level])
            raise ContextError(
                f"no puzzle left at level {level}: all {size} were drawn in this session"
                if size
                else f"the puzzle pool has no puzzle at level {level}"
            )
        puzzle = candidates[int(rng.integers(len(candidates)))]
        self._used.add(puzzle.id)
        return puzzle

    def new_session(self) -> None:
        """Start a new session: every puzzle can be drawn again."""
        self._used.clear()

    def _check_level(self, level: int) -> None:
        if level not in self._by_level:
            raise ContextError(
                f"unknown difficulty level {level} (levels are {LEVELS[0]}..{LEVELS[-1]})"
            )


# --- hints ----------------------------------------------------------------------------------

# Themes that say nothing about how to solve the puzzle (phase, length, evaluation, source).
GENERIC_THEMES = frozenset(
    {
        "opening",
        "middlegame",
        "endgame",
        "pawnEndgame",
        "knightEndgame",
        "bishopEndgame",
        "rookEndgame",
        "queenEndgame",
        "queenRookEndgame",
        "oneMove",
        "short",
        "long",
        "veryLong",
        "advantage",
        "crushing",
        "equality",
        "master",
        "masterVsMaster",
        "superGM",
        "mate",
    }
)

# Names the camelCase splitting in `theme_name` would get wrong.
_THEME_NAMES = {
    "anastasiaMate": "Anastasia's mate",
    "attackingF2F7": "Attack on f2 or f7",
    "bodenMate": "Boden's mate",
    "capturingDefender": "Capture the defender",
    "mate": "Checkmate",
    "mateIn5": "Mate in 5 or more",  # lichess's tag for every longer mate too
    "underPromotion": "Underpromotion",
    "xRayAttack": "X-ray attack",
}


def theme_name(theme: str) -> str:
    """A readable name of a lichess theme key, e.g. 'backRankMate' -> 'Back rank mate'."""
    if theme in _THEME_NAMES:
        return _THEME_NAMES[theme]
    words = re.sub(r"(?<=[a-z])(?=[A-Z0-9])", " ", theme).lower()
    return words[:1].upper() + words[1:]


def puzzle_theme(puzzle: Puzzle) -> str:
    """The readable name of the first theme that helps solving, falling back to 'Checkmate'."""
    for theme in puzzle.themes:
        if theme not in GENERIC_THEMES:
            return theme_name(theme)
    return theme_name("mate") if "mate" in puzzle.themes else "Find the strongest move"


HINT_LEVELS = ("theme", "piece", "move")


def _solution_position(puzzle: Puzzle, move_index: int) -> tuple[chess.Board, chess.Move]:
    if not 0 <= move_index < puzzle.n_player_moves:
        raise ValueError(
            f"move_index {move_index} out of range: puzzle {puzzle.id} has "
            f"{puzzle.n_player_moves} player moves"
        )
    half_move = 1 + 2 * move_index
    return puzzle.board_at(half_move), chess.Move.from_uci(puzzle.moves[half_move])


def hint(puzzle: Puzzle, move_index: int, level: int) -> str:
    """Hint `level` (0 theme, 1 piece, 2 move) for the player's move `move_index` (0-based)."""
    if level not in range(len(HINT_LEVELS)):
        raise ValueError(f"hint level {level} out of range 0..{len(HINT_LEVELS) - 1}")
    board, move = _solution_position(puzzle, move_index)
    if level == 0:
        return f"Theme: {puzzle_theme(puzzle)}."
    if level == 1:
        piece = board.piece_at(move.from_square)
        name = chess.piece_name(piece.piece_type) if piece else "piece"
        return f"Move your {name} on {chess.square_name(move.from_square)}."
    return f"Play {board.san(move)}."


# --- attempts -------------------------------------------------------------------------------


class Outcome(StrEnum):
    CORRECT = "correct"
    WRONG = "wrong"  # legal but not the solution: counted as a wrong attempt
    ILLEGAL = "illegal"  # rejected, not counted
    UNPARSEABLE = "unparseable"  # rejected, not counted


@dataclass(frozen=True)
class AttemptResult:
    """What became of one typed move; `move` and `reply` are UCI, `reply` the opponent's."""

    outcome: Outcome
    message: str
    move: str | None = None
    reply: str | None = None
    solved: bool = False


_UCI_SHAPE = re.compile(r"[a-h][1-8][a-h][1-8][qrbn]?", re.IGNORECASE)


class PuzzleProgress:
    """One player working on one puzzle: typed moves, wrong attempts, hints and revealed moves.

    A legal move other than the solution counts as one wrong attempt of the current move and is
    not played. Illegal or unparseable input is rejected without counting. Any checkmating move
    is accepted, as lichess does (it matters for a mate in one with several mates).
    """

    def __init__(self, puzzle: Puzzle) -> None:
        reason = check_puzzle(puzzle)
        if reason:
            raise ContextError(f"puzzle {puzzle.id}: {reason}")
        self.puzzle = puzzle
        self._board = puzzle.start_board()
        self._next = 1  # index in puzzle.moves of the player's next solution move
        self._completed_wrong: list[int] = []
        self._current_wrong = 0
        self._theme_given = False
        self._move_rung = 0  # piece / move hints given for the current move
        self._n_hints = 0
        self._revealed = 0
        self._solved = False

    # -- state --

    @property
    def board(self) -> chess.Board:
        """A copy of the current position."""
        return self._board.copy()

    @property
    def solved(self) -> bool:
        return self._solved

    @property
    def move_index(self) -> int:
        """Player moves completed so far (the index of the move being looked for)."""
        return len(self._completed_wrong)

    @property
    def wrong_attempts(self) -> tuple[int, ...]:
        """Wrong tries per completed player move: the study's `n_wrong_attempts` list."""
        return tuple(self._completed_wrong)

    @property
    def current_wrong_attempts(self) -> int:
        """Wrong tries at the move being looked for (not yet in `wrong_attempts`)."""
        return self._current_wrong

    @property
    def total_wrong_attempts(self) -> int:
        """The model input: the sum of `wrong_attempts`."""
        return sum(self._completed_wrong)

    @property
    def n_hints(self) -> int:
        return self._n_hints

    @property
    def moves_revealed(self) -> int:
        return self._revealed

    @property
    def proportion_of_moves_revealed(self) -> float:
        """Moves revealed by a hint divided by ceil(N / 2)."""
        return self._revealed / self.puzzle.n_player_moves

    # -- actions --

    def try_move(self, text: str) -> AttemptResult:
        """Judge a move typed in UCI (`g5g8`) or SAN (`Rg8+`) and play it when correct."""
        self._require_unsolved()
        parsed = self._parse(text)
        if isinstance(parsed, AttemptResult):
            return parsed
        expected = chess.Move.from_uci(self.puzzle.moves[self._next])
        if parsed == expected or self._is_mate(parsed):
            return self._play_correct(parsed)
        self._current_wrong += 1
        return AttemptResult(
            Outcome.WRONG,
            f"{self._board.san(parsed)} is not the solution; try again",
            move=parsed.uci(),
        )

    def next_hint(self) -> str:
        """The next rung of the ladder: the theme (once per puzzle), then the piece, then the move.

        Asking again once the move is revealed repeats it without counting a new hint.
        """
        self._require_unsolved()
        if not self._theme_given:
            self._theme_given = True
            level = 0
        elif self._move_rung < 2:
            self._move_rung += 1
            level = self._move_rung
            if level == 2:
                self._revealed += 1
        else:
            return hint(self.puzzle, self.move_index, 2)
        self._n_hints += 1
        return hint(self.puzzle, self.move_index, level)

    # -- helpers --

    def _require_unsolved(self) -> None:
        if self._solved:
            raise ContextError(f"puzzle {self.puzzle.id} is already solved")

    def _parse(self, text: str) -> chess.Move | AttemptResult:
        cleaned = text.strip()
        if not cleaned:
            return AttemptResult(Outcome.UNPARSEABLE, "no move given")
        try:
            if _UCI_SHAPE.fullmatch(cleaned):
                return self._board.parse_uci(cleaned.lower())
            # Annotations like '!' or '?' are common when typing SAN; python-chess rejects them.
            return self._board.parse_san(cleaned.rstrip("!?"))
        except chess.IllegalMoveError:
            check = " (your king is in check)" if self._board.is_check() else ""
            return AttemptResult(Outcome.ILLEGAL, f"{cleaned!r} is not a legal move here{check}")
        except chess.AmbiguousMoveError:
            return AttemptResult(
                Outcome.UNPARSEABLE, f"{cleaned!r} is ambiguous: say which piece moves"
            )
        except chess.InvalidMoveError:
            return AttemptResult(
                Outcome.UNPARSEABLE, f"{cleaned!r} is not a move in UCI (e2e4) or SAN (e4, Nf3)"
            )

    def _is_mate(self, move: chess.Move) -> bool:
        self._board.push(move)
        mate = self._board.is_checkmate()
        self._board.pop()
        return mate

    def _play_correct(self, move: chess.Move) -> AttemptResult:
        san = self._board.san(move)
        self._board.push(move)
        self._completed_wrong.append(self._current_wrong)
        self._current_wrong = 0
        self._move_rung = 0
        self._next += 1
        if self._board.is_checkmate() or self._next >= len(self.puzzle.moves):
            self._solved = True
            return AttemptResult(
                Outcome.CORRECT, f"{san} is correct: solved", move.uci(), solved=True
            )
        reply = chess.Move.from_uci(self.puzzle.moves[self._next])
        reply_san = self._board.san(reply)
        self._board.push(reply)
        self._next += 1
        return AttemptResult(
            Outcome.CORRECT,
            f"{san} is correct; the opponent replies {reply_san}",
            move.uci(),
            reply.uci(),
        )
