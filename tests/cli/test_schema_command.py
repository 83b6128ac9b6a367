"""`mmm schema`: stdout, -o FILE, an unwritable path."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mmm_toolkit.cli.main import main
from mmm_toolkit.spec.json_schema import schema_text


def test_schema_to_stdout(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    out = capsys.readouterr().out
    assert out == schema_text()
    assert json.loads(out)["title"] == "MMM model file"


def test_schema_to_a_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "schema.json"
    assert main(["schema", "-o", str(target)]) == 0
    assert target.read_text(encoding="utf-8") == schema_text()
    assert capsys.readouterr().out == ""


def test_unwritable_path_exits_1(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["schema", "-o", str(tmp_path / "no" / "such" / "dir.json")]) == 1
    assert "cannot be written" in capsys.readouterr().err
