"""`mmm params`: the aligned table, the summary line of the authors' counts, JSON, errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import TINY_MODEL, WriteYaml

from mmm_toolkit.cli.main import main

#: variants -> perception, cognition (estimated), decision thresholds, fixed parameters
COUNTS: list[tuple[tuple[str, ...], int, int, int, int]] = [
    ((), 8, 27, 5, 16),
    (("simplified",), 8, 20, 2, 13),
    (("simplified", "bias_bored"), 8, 21, 2, 13),
    (("simplified", "bias_bored", "no_scheduled_weights"), 8, 16, 2, 13),
    (("bias_bored",), 8, 28, 5, 16),
    (("bias_bored", "no_scheduled_weights"), 8, 21, 5, 16),
    (("all_scheduled_weights",), 8, 34, 5, 16),
    (("linear_perception",), 6, 27, 5, 14),
]


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["params", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _variant_args(variants: tuple[str, ...]) -> list[str]:
    return [arg for name in variants for arg in ("--variant", name)]


@pytest.mark.parametrize(
    ("variants", "perception", "cognition", "thresholds", "fixed"),
    COUNTS,
    ids=[" ".join(c[0]) or "complete" for c in COUNTS],
)
def test_summary_line(
    capsys: pytest.CaptureFixture[str],
    shipped_model: Path,
    variants: tuple[str, ...],
    perception: int,
    cognition: int,
    thresholds: int,
    fixed: int,
) -> None:
    code, out, _ = _run(capsys, str(shipped_model), *_variant_args(variants))
    assert code == 0
    lines = out.splitlines()
    assert lines[-1] == (
        f"{perception + cognition} estimated parameters ({perception} perception, "
        f"{cognition} cognition) and {thresholds} decision thresholds; {fixed} fixed"
    )
    assert len(lines) == 1 + perception + cognition + thresholds + 1  # header, rows, summary


def test_the_first_number_is_the_identifiable_count(
    capsys: pytest.CaptureFixture[str], shipped_model: Path
) -> None:
    _, out, _ = _run(capsys, str(shipped_model))
    assert out.splitlines()[-1] == (
        "35 estimated parameters (8 perception, 27 cognition) and 5 decision thresholds; 16 fixed"
    )


def test_table_is_aligned(capsys: pytest.CaptureFixture[str], shipped_model: Path) -> None:
    _, out, _ = _run(capsys, str(shipped_model))
    header, *rows, _ = out.splitlines()
    assert header.split() == [
        "id", "group", "lower", "upper", "initial", "scale", "estimate", "prior",
    ]  # fmt: skip
    group_column = header.index("group")
    assert all(row[group_column - 2 : group_column] == "  " for row in rows)
    decay = next(
        r for r in rows if r.startswith("rpk.game_difficulty <- input.time_to_solve : decay")
    )
    assert decay.split()[-5:] == ["0.1", "10", "1", "log10", "yes"]  # no prior: empty
    bored = next(r for r in rows if r.startswith("emotion.bored <- belief.game_difficulty [neg]"))
    assert bored.split()[-4:] == ["lin", "yes", "normal(-0.1,", "0.03)"]  # from its priors


def test_all_adds_fixed_parameters(capsys: pytest.CaptureFixture[str], shipped_model: Path) -> None:
    _, estimated, _ = _run(capsys, str(shipped_model))
    _, everything, _ = _run(capsys, str(shipped_model), "--all")
    assert len(everything.splitlines()) == len(estimated.splitlines()) + 16
    assert "goal : self_weight" in everything and "goal : self_weight" not in estimated
    assert estimated.splitlines()[-1] == everything.splitlines()[-1]


def test_json(capsys: pytest.CaptureFixture[str], shipped_model: Path) -> None:
    code, out, _ = _run(capsys, str(shipped_model), "--format", "json", "--all")
    assert code == 0
    rows = json.loads(out)
    assert len(rows) == 35 + 5 + 16
    assert {"id", "lower", "upper", "initial", "scale", "estimate", "group"} <= set(rows[0])
    by_id = {r["id"]: r for r in rows}
    assert by_id["pk.game_difficulty <- rpk.game_difficulty"] == {
        "id": "pk.game_difficulty <- rpk.game_difficulty",
        "group": "cognition",
        "lower": 0.0,
        "upper": 1.0,
        "initial": 0.5,
        "scale": "lin",
        "estimate": True,
    }
    assert by_id["goal : self_weight"]["estimate"] is False


def test_a_non_finite_fixed_value_is_an_error(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml
) -> None:
    text = TINY_MODEL.replace("    goal: 0.9\n", "    goal: {initial: .inf, estimate: false}\n")
    code, out, err = _run(capsys, str(write_yaml(text)), "--format", "json", "--all")
    assert (code, out) == (1, "")
    assert "'initial' must be a finite number, not .inf" in err


def test_invalid_model_prints_its_problems_and_exits_1(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml
) -> None:
    path = write_yaml(TINY_MODEL.replace("slope: {bounds: [0, 2]}", "slope: estimate"))
    code, out, err = _run(capsys, str(path))
    assert code == 1
    assert out == ""
    assert "error [missing-bounds]" in err
    assert err.splitlines()[-1] == f"{path}: 1 error"


def test_unreadable_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = _run(capsys, str(tmp_path / "missing.yaml"))
    assert code == 2
    assert "no such file" in err
