"""`mmm check`: exit 0 stable, 1 unstable, 2 for an input that cannot be used; JSON keys."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from stability_models import LOOP_MODEL

from mmm_toolkit.cli.main import main

#: belief = x + 0.1 e stays >= 0 for x in [0, 1]; the unstable [neg] piece is never reached.
PARAMS = (
    "bias.x <- emotion.e: 0.1\nemotion.e <- belief.x [neg]: 8\nemotion.e <- belief.x [pos]: 0.2\n"
)


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    paths = {
        "model": tmp_path / "loop.yaml",
        "params": tmp_path / "params.yaml",
        "ranges": tmp_path / "ranges.yaml",
    }
    paths["model"].write_text(LOOP_MODEL, encoding="utf-8")
    paths["params"].write_text(PARAMS, encoding="utf-8")
    paths["ranges"].write_text("x: [-1, 1]\n", encoding="utf-8")
    return paths


def _check(files: dict[str, Path], *extra: str) -> list[str]:
    return ["check", str(files["model"]), "--params", str(files["params"]), *extra]


def test_stable_is_exit_0_with_the_json_keys(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_check(files, "--format", "json")) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["verdict"] == "stable" and report["common_lyapunov"] == "found"
    assert report["paper_w_spectral_radius"] == pytest.approx(0.5)
    modes = {m["mode"]: m for m in report["modes"]}
    assert set(modes) == {"belief.x < 0", "belief.x >= 0"}
    assert modes["belief.x < 0"]["reachable"] is False
    assert modes["belief.x < 0"]["spectral_radius"] > 1 > modes["belief.x >= 0"]["spectral_radius"]


def test_inputs_that_reach_an_unstable_mode_are_exit_1(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(_check(files, "--input-ranges", str(files["ranges"]))) == 1
    text = capsys.readouterr().out
    assert text.startswith("verdict: unstable")
    assert "belief.x < 0" in text and "persistent" in text


@pytest.mark.parametrize(
    ("which", "content", "message"),
    [
        ("params", None, "no such file"),
        ("params", "nope.id: 1\n", "'nope.id' is not a parameter of model"),
        ("ranges", "x: [1]\n", "must be [low, high]"),
        ("ranges", "y: [0, 1]\n", "unknown input"),
        ("model", "mmm: 1\n", "model"),
    ],
)
def test_an_input_that_cannot_be_used_is_exit_2(
    files: dict[str, Path],
    capsys: pytest.CaptureFixture[str],
    which: str,
    content: str | None,
    message: str,
) -> None:
    if content is None:
        files[which].unlink()
    else:
        files[which].write_text(content, encoding="utf-8")
    assert main(_check(files, "--input-ranges", str(files["ranges"]))) == 2
    error = capsys.readouterr().err
    assert error.startswith("mmm check: ") and message in error and error.count("\n") == 1
