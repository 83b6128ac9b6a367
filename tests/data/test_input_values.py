"""Input values against the model's declarations, and booleans written as words.

Expectations are counted by hand from the tables below.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import pandas as pd
import pytest
from conftest import TINY_MODEL

from mmm_toolkit.api import load_model
from mmm_toolkit.data.inputs import input_value_problems
from mmm_toolkit.data.sessions import tidy_dtypes, validate_sessions
from mmm_toolkit.errors import MMMWarning, Severity
from mmm_toolkit.files import cell_numbers
from mmm_toolkit.identify.dataset import load_dataset

DECLARED = TINY_MODEL.replace(
    "  input.x:\n    concept: an input\n",
    "  input.x:\n    concept: an input\n    type: integer\n    range: [0, 10]\n",
)


@pytest.fixture
def declared(tmp_path: Path) -> Path:
    path = tmp_path / "declared.yaml"
    path.write_text(DECLARED, encoding="utf-8")
    return path


def test_boolean_words_in_any_case_are_one_and_zero() -> None:
    cells = pd.Series(["yes", " No ", "TRUE", "false", "1", "0", None, "maybe", "Yes!"])
    expected = [1.0, 0.0, 1.0, 0.0, 1.0, 0.0, math.nan, math.nan, math.nan]
    assert cell_numbers(cells).tolist() == pytest.approx(expected, nan_ok=True)


def test_values_off_their_declaration_are_warnings_with_lines(declared: Path) -> None:
    spec = load_model(declared).spec
    table = pd.DataFrame(
        {
            "input.x": [1.0, 2.5, 30.0, -1.0, math.nan],  # 2.5 not whole; 30, -1 outside
            "flag": ["no", "yes", "2", "YES", "false"],  # 2 is not a boolean
        }
    )
    problems = input_value_problems(table, spec, "in.csv", [2, 3, 4, 5, 6])
    found = [(p.check, p.location.line, p.severity) for p in problems]
    assert sorted(found) == [
        ("data.input-range", 4, Severity.WARNING),
        ("data.input-type", 3, Severity.WARNING),
        ("data.input-type", 4, Severity.WARNING),
    ]
    ranged = next(p for p in problems if p.check == "data.input-range")
    assert "column 'input.x': 30 and 1 more value(s)" in ranged.message
    assert "(lines 4, 5)" in ranged.message and "[0, 10]" in ranged.message
    assert "widen the range of 'input.x'" in ranged.fix
    boolean = next(p for p in problems if "'flag'" in p.message)
    assert "2 is not 0 or 1" in boolean.message


def test_values_inside_their_declaration_give_no_warning(declared: Path) -> None:
    spec = load_model(declared).spec
    table = pd.DataFrame({"input.x": [0, 10, 3], "input.flag": [True, "no", 0]})
    assert input_value_problems(table, spec, "in.csv", [2, 3, 4]) == []


def _tidy(flag: list[str], x: list[float]) -> pd.DataFrame:
    n = len(flag)
    return pd.DataFrame(
        {
            "participant": ["p"] * n,
            "session": [1] * n,
            "index": list(range(n)),
            "episode": [0] * n,
            "kind": ["mid"] + ["end"] * (n - 1),
            "time": [float(i) for i in range(n)],
            "input.x": x,
            "input.flag": flag,
            "belief.x": [0.1 * (i + 1) for i in range(n)],
            "goal.g": [0.5 - 0.2 * i for i in range(n)],
            "emotion.e": [0.3, -0.3, 0.2][:n],
        }
    )


def test_tidy_booleans_as_words_are_read_and_others_located() -> None:
    df = _tidy(["yes", "No", "TRUE"], [1.0, 2.0, 3.0])
    assert validate_sessions(df, "t.csv") == []
    assert tidy_dtypes(df)["input.flag"].tolist() == [1.0, 0.0, 1.0]
    df.loc[1, "input.flag"] = "maybe"
    [problem] = validate_sessions(df, "t.csv")
    assert (problem.check, problem.location.line) == ("data.not-a-number", 3)
    assert "column 'input.flag'" in problem.message and "yes/no" in problem.fix


def _dataset_file(tmp_path: Path, x: list[float]) -> Path:
    path = tmp_path / "t.csv"
    _tidy(["yes", "no", "no"], x).to_csv(path, index=False)
    return path


def test_a_fit_dataset_warns_of_values_off_their_declaration(
    declared: Path, tmp_path: Path
) -> None:
    loaded = load_model(declared)
    path = _dataset_file(tmp_path, [1.0, 2.0, 20.0])
    with pytest.warns(MMMWarning) as found:
        dataset = load_dataset(loaded.compile(), loaded.spec, [path])
    [warning] = found
    assert str(warning.message).startswith(f"{path}:4: warning [data.input-range] column 'input.x'")
    assert dataset.n_points == 3


def test_a_fit_dataset_inside_its_declarations_does_not_warn(
    declared: Path, tmp_path: Path
) -> None:
    loaded = load_model(declared)
    path = _dataset_file(tmp_path, [1.0, 2.0, 3.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", MMMWarning)
        load_dataset(loaded.compile(), loaded.spec, [path])
