"""The person's predicted inputs: least squares in the regressor, the degree the data allow,
clipped to each input's range."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mmm_toolkit.api import LoadedModel
from mmm_toolkit.control.prediction import Lookahead
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.errors import DataError


def _lookahead(chess: LoadedModel, rows: list[dict[str, float | str]]) -> Lookahead:
    problem = ControlProblem.from_spec(chess.spec, chess.compile())
    return Lookahead.fit(chess.spec, problem, pd.DataFrame(rows))


def _row(kind: str, d: float, time: float, wrong: float) -> dict[str, float | str]:
    return {
        "kind": kind,
        "input.puzzle_difficulty": d,
        "input.time_to_solve": time,
        "input.n_wrong_attempts": wrong,
        "input.n_hints": 0.0,
    }


def test_a_line_through_the_mid_points_clipped_at_zero(chess: LoadedModel) -> None:
    rows = [_row("mid", 1, 30, 0), _row("mid", 3, 70, 2), _row("end", 5, 999, 9)]
    lookahead = _lookahead(chess, rows)
    ids = chess.compile().inputs.ids
    time, wrong = ids.index("input.time_to_solve"), ids.index("input.n_wrong_attempts")
    start = lookahead.start.inputs(np.array([0.0, 2.0, 5.0]))
    assert start[:, time] == pytest.approx([10.0, 50.0, 110.0])  # 20 s per level
    assert start[:, wrong] == pytest.approx([0.0, 1.0, 4.0])  # -1 at level 0: clipped


def test_one_level_seen_gives_its_mean(chess: LoadedModel) -> None:
    rows = [_row("mid", 2, 40, 1), _row("mid", 2, 60, 3), _row("end", 2, 80, 4)]
    start = _lookahead(chess, rows).start.inputs(np.array([0.0, 5.0]))
    time = chess.compile().inputs.ids.index("input.time_to_solve")
    assert start[:, time].tolist() == pytest.approx([50.0, 50.0])


def test_no_training_point_of_the_kind(chess: LoadedModel) -> None:
    with pytest.raises(DataError, match="no training data point of kind end"):
        _lookahead(chess, [_row("mid", 2, 40, 1)])
