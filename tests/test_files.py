"""Tables written by the toolkit: CSV that reads back bit for bit, Parquet, known extensions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mmm_toolkit.errors import DataError
from mmm_toolkit.files import read_table, write_table


def _frame() -> pd.DataFrame:
    rng = np.random.default_rng(11)
    values = rng.normal(size=2_000) * 10.0 ** rng.integers(-12, 12, size=2_000)
    values[:4] = [0.1 + 0.2, np.nextafter(1.0, 2.0), 5e-324, -1.7976931348623157e308]
    return pd.DataFrame({"step": np.arange(1, 2_001), "goal.g": values, "action.a": values > 0})


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".CSV"])
def test_tables_read_back_exactly(tmp_path: Path, suffix: str) -> None:
    frame = _frame()
    path = tmp_path / f"t{suffix}"
    write_table(frame, path)
    back = read_table(path) if suffix != ".CSV" else pd.read_csv(path)
    assert list(back.columns) == list(frame.columns)
    assert back["goal.g"].to_numpy().tobytes() == frame["goal.g"].to_numpy().tobytes()
    assert back["step"].tolist() == frame["step"].tolist()
    assert back["action.a"].tolist() == frame["action.a"].tolist()


def test_a_table_with_text_is_written_without_quotes_around_plain_text(tmp_path: Path) -> None:
    frame = pd.DataFrame({"participant": ["007", "a,b"], "x": [0.5, 1.0]})
    path = tmp_path / "t.csv"
    write_table(frame, path)
    assert path.read_text().splitlines() == ["participant,x", "007,0.5", '"a,b",1.0']


def test_an_unknown_extension_is_refused(tmp_path: Path) -> None:
    with pytest.raises(
        DataError, match=r"t\.xlsx: unknown data file type \(use \.csv or \.parquet\)"
    ):
        write_table(_frame(), tmp_path / "t.xlsx")
    assert not (tmp_path / "t.xlsx").exists()
