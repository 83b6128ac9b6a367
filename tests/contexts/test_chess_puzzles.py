"""The chess context plug-in: puzzle files, levels, selection, hints and attempt tracking."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import chess
import numpy as np
import pytest

from mmm_toolkit.cli.main import main
from mmm_toolkit.contexts.chess.compose import is_forced_mate, mate_line_problem, mating_moves
from mmm_toolkit.contexts.chess.puzzles import (
    LEVELS,
    RATING_BANDS,
    Outcome,
    Puzzle,
    PuzzlePool,
    PuzzleProgress,
    check_puzzle,
    hint,
    level_for_rating,
    load_puzzles,
    parse_puzzles,
    shipped_puzzles,
    theme_name,
)
from mmm_toolkit.contexts.chess.study_import import HALF_MOVES_BY_LEVEL
from mmm_toolkit.contexts.chess.terminal import planned_levels, shortfalls, training_protocol
from mmm_toolkit.errors import ContextError, InputUnreadableError
from mmm_toolkit.protocol import expand_session

SAMPLE = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "lichess_sample.csv"
HEADER = "PuzzleId,FEN,Moves,Rating,RatingDeviation,Popularity,NbPlays,Themes,GameUrl,OpeningTags"

# Set-up a7a6, then Re8+ Rxe8 Rxe8#: a back-rank mate in 2 with a single solution.
BACK_RANK = Puzzle(
    id="t0001",
    fen="3r2k1/p4ppp/8/8/8/8/4RPPP/4R1K1 b - - 0 1",
    moves=("a7a6", "e2e8", "d8e8", "e1e8"),
    rating=700,
    themes=("backRankMate", "mate", "mateIn2", "middlegame", "short"),
)
# Set-up c7c6, then Ra8# (Rb8# mates too, which lichess accepts).
TWO_MATES = Puzzle(
    id="t0002",
    fen="7k/2p3pp/8/8/8/8/6PP/RR4K1 b - - 0 1",
    moves=("c7c6", "a1a8"),
    rating=1000,
    themes=("backRankMate", "mate", "mateIn1", "oneMove"),
)


def _csv(tmp_path: Path, *rows: str, header: str = HEADER) -> Path:
    path = tmp_path / "puzzles.csv"
    path.write_text("\n".join((header, *rows)) + "\n", encoding="utf-8")
    return path


def _row(puzzle: Puzzle, *, rating: str | None = None) -> str:
    themes = " ".join(puzzle.themes)
    shown = str(puzzle.rating) if rating is None else rating
    return f"{puzzle.id},{puzzle.fen},{' '.join(puzzle.moves)},{shown},,90,,{themes},,"


# --- levels ---------------------------------------------------------------------------------


def test_rating_bands_contain_both_published_variants() -> None:
    assert [level for level, _, _ in RATING_BANDS] == list(LEVELS) == [0, 1, 2, 3, 4, 5]
    for rating, level in [(600, 0), (800, 0), (1240, 2), (1241, 2), (1439, 2), (1440, 2)]:
        assert level_for_rating(rating) == level
    for rating in (599, 801, 919, 1200, 2401, 3000):
        assert level_for_rating(rating) is None


def test_puzzle_level_follows_rating() -> None:
    assert BACK_RANK.level == 0
    assert TWO_MATES.level == 1
    assert BACK_RANK.n_half_moves == 3
    assert BACK_RANK.n_player_moves == 2


# --- shipped set and sample -----------------------------------------------------------------


def test_shipped_set_is_valid_and_covers_every_level() -> None:
    shipped = shipped_puzzles()
    assert shipped.invalid == ()
    # A training session needs up to 12 puzzles of one level (see the session test below).
    assert all(n >= 12 for n in shipped.count_by_level().values())
    assert shipped.unrated == 0
    assert all(re.fullmatch(r"mmm\d{4}", p.id) for p in shipped.puzzles)


def test_shipped_set_supports_a_full_session_of_each_training_schedule() -> None:
    protocol = training_protocol()
    puzzles = shipped_puzzles().puzzles
    for spec in protocol.sessions:
        for seed in range(3):
            rng = np.random.default_rng(seed)
            plan = expand_session(protocol, spec.session, rng)
            assert len(plan.episodes) == protocol.max_episodes == 30
            assert max(planned_levels(plan.episodes).values()) == 12
            pool = PuzzlePool(puzzles)
            assert shortfalls(pool, plan.episodes) == []
            drawn = [pool.draw(episode.difficulty, rng) for episode in plan.episodes]
            assert [p.level for p in drawn] == [e.difficulty for e in plan.episodes]
            assert len({p.id for p in drawn}) == len(drawn), f"a repeat in session {spec.session}"


def _position_keys(board: chess.Board) -> set[str]:
    """The position with the side to move, and its colour-mirrored and left-right images."""
    keys = set()
    for colour in (board, board.mirror()):
        for image in (colour, colour.transform(chess.flip_horizontal)):
            keys.add(f"{image.board_fen()} {'w' if image.turn else 'b'}")
    return keys


def test_shipped_set_positions_are_all_different() -> None:
    seen: dict[str, str] = {}
    for puzzle in shipped_puzzles().puzzles:
        keys = _position_keys(puzzle.start_board())
        clash = sorted({seen[key] for key in keys if key in seen})
        assert not clash, f"{puzzle.id} repeats or mirrors {', '.join(clash)}"
        seen.update(dict.fromkeys(keys, puzzle.id))


def test_shipped_set_half_moves_match_the_level_table() -> None:
    allowed = HALF_MOVES_BY_LEVEL
    for puzzle in shipped_puzzles().puzzles:
        assert puzzle.level is not None
        assert puzzle.n_half_moves in allowed[puzzle.level], puzzle.id


def test_shipped_set_lines_are_forced_mates() -> None:
    # The pure-Python proofs of the mates in 5 and 6, and of the uniqueness of every non-final
    # move of the mates in 3 and 4, take minutes; they were made when the set was composed and
    # are made again with MMM_CHESS_FULL_CHECK=1. (The mates in 5 and 6 were checked for
    # uniqueness with Stockfish then, which is no dependency of the tests.) The default run
    # proves the mates in up to 4 along their lines and the mates in 2 unique, in 1-2 s.
    full = bool(os.environ.get("MMM_CHESS_FULL_CHECK"))
    deepest, unique_up_to = (6, 4) if full else (4, 2)
    for puzzle in shipped_puzzles().puzzles:
        assert "mate" in puzzle.themes
        # Lichess tags every mate in 5 or more as mateIn5.
        assert f"mateIn{min(puzzle.n_player_moves, 5)}" in puzzle.themes
        if puzzle.n_player_moves <= deepest:
            unique = puzzle.n_player_moves <= unique_up_to
            assert mate_line_problem(puzzle, unique=unique) is None, puzzle.id


def test_sample_file_has_five_puzzles_per_level() -> None:
    if not SAMPLE.is_file():
        pytest.skip(f"shared sample data not found at {SAMPLE}")
    sample = load_puzzles(SAMPLE)
    assert sample.invalid == ()
    assert sample.count_by_level() == dict.fromkeys(LEVELS, 5)
    assert sample.unrated == 0


# --- invalid puzzles ------------------------------------------------------------------------


def test_each_invalid_puzzle_is_reported_with_its_reason(tmp_path: Path) -> None:
    good = _row(BACK_RANK)
    rows = [
        good,
        good.replace("t0001,3r2k1/p4ppp", "bad-fen,3r2k1/p4ppX"),
        good.replace("t0001", "no-king").replace("4R1K1", "4R3"),
        good.replace("t0001", "illegal").replace("e1e8", "e1d2"),
        good.replace("t0001", "parity").replace(" e1e8", ""),
        good.replace("t0001", "not-uci").replace("e1e8", "Rxe8"),
        _row(BACK_RANK, rating="high").replace("t0001", "rating"),
        good,
        good.replace("t0001", ""),
    ]
    report = load_puzzles(_csv(tmp_path, *rows))
    reasons = {bad.id: bad.reason for bad in report.invalid}
    assert [p.id for p in report.puzzles] == ["t0001"]
    assert "FEN" in reasons["bad-fen"] and "invalid" in reasons["bad-fen"]
    assert "missing_king" in reasons["no-king"]
    assert reasons["illegal"] == (
        "move 4 'e1d2' is illegal in position 4r1k1/5ppp/p7/8/8/8/5PPP/4R1K1 w - - 0 3"
    )
    assert "2 half-moves" in reasons["parity"] and "odd" in reasons["parity"]
    assert reasons["not-uci"] == "move 4 'Rxe8' is not a UCI move"
    assert reasons["rating"] == "Rating 'high' is not an integer"
    assert "duplicate PuzzleId (first on line 2)" in reasons["t0001"]
    assert reasons[""] == "PuzzleId is empty"
    assert [bad.line for bad in report.invalid] == list(range(3, 11))


def test_check_puzzle_accepts_a_good_puzzle() -> None:
    assert check_puzzle(BACK_RANK) is None
    assert check_puzzle(TWO_MATES) is None


def test_optional_columns_may_be_missing_or_extra(tmp_path: Path) -> None:
    path = _csv(
        tmp_path,
        f"x1,{BACK_RANK.fen},{' '.join(BACK_RANK.moves)},1300,extra",
        header="PuzzleId,FEN,Moves,Rating,Extra",
    )
    report = load_puzzles(path)
    assert report.invalid == ()
    assert report.puzzles[0].themes == ()
    assert report.count_by_level()[2] == 1


def test_missing_required_column_names_file_and_column(tmp_path: Path) -> None:
    path = _csv(tmp_path, "x1,8/8/8/8/8/8/8/8 w - - 0 1,700", header="PuzzleId,FEN,Rating")
    with pytest.raises(InputUnreadableError, match=r"puzzles\.csv.*'Moves'"):
        load_puzzles(path)


def test_unreadable_files_raise_input_unreadable(tmp_path: Path) -> None:
    with pytest.raises(InputUnreadableError, match="no such file"):
        load_puzzles(tmp_path / "absent.csv")
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    with pytest.raises(InputUnreadableError, match=r"binary\.csv"):
        load_puzzles(binary)
    with pytest.raises(InputUnreadableError, match="empty"):
        parse_puzzles("", "empty.csv")


# --- CLI ------------------------------------------------------------------------------------


def test_cli_valid_file_exits_0_with_json_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _csv(tmp_path, _row(BACK_RANK), _row(TWO_MATES).replace(",1000,", ",3000,"))
    assert main(["chess", "puzzles", str(path), "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document == {
        "levels": {"0": 1, "1": 0, "2": 0, "3": 0, "4": 0, "5": 0},
        "unrated": 1,
        "invalid": [],
    }


def test_cli_invalid_puzzle_exits_1_and_lists_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _csv(tmp_path, _row(BACK_RANK, rating="?"))
    assert main(["chess", "puzzles", str(path), "--json"]) == 1
    document = json.loads(capsys.readouterr().out)
    assert document["invalid"] == [{"id": "t0001", "reason": "Rating '?' is not an integer"}]
    assert main(["chess", "puzzles", str(path)]) == 1
    text = capsys.readouterr().out
    assert "invalid: 1" in text and "t0001 (line 2): Rating '?' is not an integer" in text


def test_cli_unreadable_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "absent.csv"
    assert main(["chess", "puzzles", str(missing)]) == 2
    assert "absent.csv" in capsys.readouterr().err


def test_cli_shipped_file_text_report(capsys: pytest.CaptureFixture[str]) -> None:
    shipped = Path(__file__).resolve().parents[2] / "mmm_toolkit/contexts/chess/data/puzzles.csv"
    assert main(["chess", "puzzles", str(shipped)]) == 0
    out = capsys.readouterr().out
    assert "level 5 (2200-2400): " in out and "invalid: 0" in out


# --- hints ----------------------------------------------------------------------------------


def test_hint_ladder_theme_piece_move() -> None:
    assert hint(BACK_RANK, 0, 0) == "Theme: Back rank mate."
    assert hint(BACK_RANK, 0, 1) == "Move your rook on e2."
    assert hint(BACK_RANK, 0, 2) == "Play Re8+."
    assert hint(BACK_RANK, 1, 1) == "Move your rook on e1."
    assert hint(BACK_RANK, 1, 2) == "Play Rxe8#."
    with pytest.raises(ValueError, match="move_index"):
        hint(BACK_RANK, 2, 0)
    with pytest.raises(ValueError, match="hint level"):
        hint(BACK_RANK, 0, 3)


def test_theme_names_and_generic_fallback() -> None:
    assert theme_name("mateIn2") == "Mate in 2"
    assert theme_name("mateIn5") == "Mate in 5 or more"
    assert theme_name("discoveredAttack") == "Discovered attack"
    assert theme_name("xRayAttack") == "X-ray attack"
    only_generic = Puzzle("g", BACK_RANK.fen, BACK_RANK.moves, 700, ("endgame", "mate", "short"))
    assert hint(only_generic, 0, 0) == "Theme: Checkmate."


def test_progress_hints_count_and_reveal() -> None:
    progress = PuzzleProgress(BACK_RANK)
    assert progress.next_hint() == "Theme: Back rank mate."
    assert progress.next_hint() == "Move your rook on e2."
    assert progress.next_hint() == "Play Re8+."
    assert progress.next_hint() == "Play Re8+."  # repeated, not counted again
    assert (progress.n_hints, progress.moves_revealed) == (3, 1)
    progress.try_move("Re8+")
    # The theme is given once per puzzle; the next move's ladder starts at the piece.
    assert progress.next_hint() == "Move your rook on e1."
    assert progress.n_hints == 4
    assert progress.proportion_of_moves_revealed == 0.5


# --- attempts -------------------------------------------------------------------------------


def test_attempts_wrong_illegal_unparseable_then_solved() -> None:
    progress = PuzzleProgress(BACK_RANK)
    assert progress.board.fen() == BACK_RANK.start_board().fen()
    illegal = progress.try_move("e1e8")  # blocked by the rook on e2
    unparseable = progress.try_move("rook to e8")
    wrong = progress.try_move("Kf1")
    assert (illegal.outcome, unparseable.outcome, wrong.outcome) == (
        Outcome.ILLEGAL,
        Outcome.UNPARSEABLE,
        Outcome.WRONG,
    )
    assert progress.current_wrong_attempts == 1
    assert progress.move_index == 0  # no player move completed yet

    first = progress.try_move("Re8+")
    assert first.outcome is Outcome.CORRECT and (first.move, first.reply) == ("e2e8", "d8e8")
    assert progress.wrong_attempts == (1,) and progress.move_index == 1
    assert not progress.solved

    last = progress.try_move(" E1E8 ")
    assert last.outcome is Outcome.CORRECT and last.solved and last.reply is None
    assert progress.solved and progress.board.is_checkmate()
    assert progress.wrong_attempts == (1, 0) and progress.total_wrong_attempts == 1
    with pytest.raises(ContextError, match="already solved"):
        progress.try_move("Kf1")


def test_ambiguous_san_is_rejected_not_counted() -> None:
    # Both black knights (b8, f6) can go to d7.
    opening = Puzzle(
        "o1",
        "rnbqkb1r/ppp2ppp/3p1n2/4p3/4P3/2N2N2/PPPP1PPP/R1BQKB1R w KQkq - 0 4",
        ("d2d4", "e5d4"),
        1500,
    )
    progress = PuzzleProgress(opening)
    result = progress.try_move("Nd7")
    assert result.outcome is Outcome.UNPARSEABLE and "ambiguous" in result.message
    assert progress.try_move("Nbd7").outcome is Outcome.WRONG
    assert progress.current_wrong_attempts == 1
    assert progress.try_move("exd4!").solved


def test_any_checkmate_is_accepted() -> None:
    board = TWO_MATES.start_board()
    assert len(mating_moves(board, 1)) == 2
    progress = PuzzleProgress(TWO_MATES)
    result = progress.try_move("Rb8#")
    assert result.outcome is Outcome.CORRECT and result.solved
    assert progress.wrong_attempts == (0,)


def test_progress_rejects_an_invalid_puzzle() -> None:
    broken = Puzzle("b", BACK_RANK.fen, ("a7a6", "e2e8", "d8e8"), 700)
    with pytest.raises(ContextError, match="odd number"):
        PuzzleProgress(broken)


# --- selection ------------------------------------------------------------------------------


def test_pool_never_repeats_within_a_session_and_errors_when_exhausted() -> None:
    puzzles = shipped_puzzles().puzzles
    pool = PuzzlePool(puzzles)
    rng = np.random.default_rng(7)
    size = len(pool.puzzles(0))
    drawn = [pool.draw(0, rng).id for _ in range(size)]
    assert len(set(drawn)) == size and pool.remaining(0) == 0
    with pytest.raises(ContextError, match="no puzzle left at level 0"):
        pool.draw(0, rng)
    assert pool.remaining(1) == len(pool.puzzles(1))
    pool.new_session()
    assert pool.remaining(0) == size
    assert pool.draw(0, rng).level == 0


def test_pool_skips_unrated_and_reports_empty_or_unknown_levels() -> None:
    unrated = Puzzle("u", BACK_RANK.fen, BACK_RANK.moves, 3000)
    pool = PuzzlePool([BACK_RANK, BACK_RANK, unrated])
    rng = np.random.default_rng(0)
    assert pool.puzzles(0) == (BACK_RANK,)
    assert pool.draw(0, rng) == BACK_RANK
    with pytest.raises(ContextError, match="no puzzle at level 3"):
        pool.draw(3, rng)
    with pytest.raises(ContextError, match="unknown difficulty level 9"):
        pool.draw(9, rng)


def test_mate_search() -> None:
    board = BACK_RANK.start_board()
    assert is_forced_mate(board, 2) and not is_forced_mate(board, 1)
    assert mating_moves(board, 2) == [board.parse_san("Re8+")]
