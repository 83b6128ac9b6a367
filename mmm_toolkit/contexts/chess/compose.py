"""Brute-force mate search to compose and verify mate puzzles (small positions, small depths)."""

from __future__ import annotations

import chess
import chess.polyglot

from mmm_toolkit.contexts.chess.puzzles import Puzzle

# (zobrist key, moves left) -> the side to move forces mate within that many moves.
_Memo = dict[tuple[int, int], bool]


def _attacker_moves(board: chess.Board, moves_left: int) -> list[chess.Move]:
    """Checks first, then captures, then the rest; only checks can mate in one."""
    checks: list[chess.Move] = []
    captures: list[chess.Move] = []
    quiet: list[chess.Move] = []
    for move in board.legal_moves:
        if board.gives_check(move):
            checks.append(move)
        elif moves_left > 1:
            (captures if board.is_capture(move) else quiet).append(move)
    return checks + captures + quiet


def _attacker_mates(board: chess.Board, moves_left: int, memo: _Memo) -> bool:
    if moves_left <= 0:
        return False
    key = (chess.polyglot.zobrist_hash(board), moves_left)
    if key not in memo:
        memo[key] = any(
            _move_forces_mate(board, move, moves_left, memo)
            for move in _attacker_moves(board, moves_left)
        )
    return memo[key]


def _move_forces_mate(board: chess.Board, move: chess.Move, moves_left: int, memo: _Memo) -> bool:
    board.push(move)
    try:
        replies = list(board.legal_moves)
        if not replies:
            # Checkmate, or stalemate (a draw) when not in check.
            return board.is_check()
        return all(_reply_still_loses(board, reply, moves_left - 1, memo) for reply in replies)
    finally:
        board.pop()


def _reply_still_loses(board: chess.Board, reply: chess.Move, moves_left: int, memo: _Memo) -> bool:
    board.push(reply)
    try:
        return _attacker_mates(board, moves_left, memo)
    finally:
        board.pop()


def is_forced_mate(board: chess.Board, moves: int) -> bool:
    """True when the side to move can force checkmate within `moves` of its own moves."""
    return _attacker_mates(board.copy(stack=False), moves, {})


def mating_moves(board: chess.Board, moves: int) -> list[chess.Move]:
    """Every move of the side to move that forces checkmate within `moves` of its moves."""
    work = board.copy(stack=False)
    memo: _Memo = {}
    return [m for m in work.legal_moves if _move_forces_mate(work, m, moves, memo)]


def mate_line_problem(puzzle: Puzzle, *, unique: bool = True) -> str | None:
    """Why `puzzle` is not a forced mate along its line, or None when it is.

    Checks that every player move keeps a forced mate in the moves left, that the line ends
    in checkmate and, with `unique`, that no other move mates as fast, except on the last move
    (where any mate is accepted).
    """
    board = puzzle.start_board()
    for index in range(puzzle.n_player_moves):
        left = puzzle.n_player_moves - index
        move = chess.Move.from_uci(puzzle.moves[1 + 2 * index])
        found = mating_moves(board, left) if unique and left > 1 else None
        if found is not None and found != [move]:
            others = ", ".join(board.san(m) for m in found if m != move) or "none"
            return f"player move {index + 1} {board.san(move)} is not the only mate: {others}"
        if not _move_forces_mate(board, move, left, {}):
            return f"player move {index + 1} {board.san(move)} does not force mate in {left}"
        for uci in puzzle.moves[1 + 2 * index : 3 + 2 * index]:
            board.push_uci(uci)
    return None if board.is_checkmate() else "the line does not end in checkmate"
