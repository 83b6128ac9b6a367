"""Outputs are written to a temporary file and renamed: a failed write clobbers nothing."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pytest
from conftest import TINY_MODEL

from mmm_toolkit.cli.main import main
from mmm_toolkit.data.sessions import write_sessions
from mmm_toolkit.errors import OutputError
from mmm_toolkit.files import write_yaml
from mmm_toolkit.output import write_atomically, write_text_atomically

OLD = "the old output\n"


class Failure(Exception):
    """Stands for anything that stops a write half-way: a full disk, an interrupt, a bug."""


def _half_then_fail(temporary: Path) -> None:
    with open(temporary, "w", encoding="utf-8") as handle:  # not Path.write_text: patched below
        handle.write("half of the new")
    raise Failure


def _old(tmp_path: Path, name: str = "out.txt") -> Path:
    path = tmp_path / name
    path.write_text(OLD, encoding="utf-8")
    return path


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = _old(tmp_path)
    with pytest.raises(Failure):
        write_atomically(path, _half_then_fail)
    assert path.read_text(encoding="utf-8") == OLD
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_a_write_that_completes_replaces_the_file(tmp_path: Path) -> None:
    path = _old(tmp_path)
    assert write_text_atomically(path, "new\n") == path
    assert path.read_text(encoding="utf-8") == "new\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_a_replaced_file_keeps_its_permissions_a_new_one_follows_the_umask(
    tmp_path: Path,
) -> None:
    path = _old(tmp_path)
    path.chmod(0o640)
    write_text_atomically(path, "new\n")
    assert path.stat().st_mode & 0o777 == 0o640
    umask = os.umask(0o022)
    try:
        fresh = write_text_atomically(tmp_path / "fresh.txt", "new\n")
    finally:
        os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o644  # not mkstemp's 0o600


@pytest.mark.parametrize("where", ["missing-folder", "directory"])
def test_an_unwritable_path_is_an_output_error(tmp_path: Path, where: str) -> None:
    path = tmp_path / "no" / "out.txt" if where == "missing-folder" else tmp_path
    with pytest.raises(OutputError, match="cannot be written"):
        write_text_atomically(path, "new\n")


def test_write_yaml_and_write_sessions_go_through_a_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    old_yaml, old_csv = _old(tmp_path, "meta.yaml"), _old(tmp_path, "tidy.csv")
    monkeypatch.setattr(pd.DataFrame, "to_csv", lambda self, path, **_: _half_then_fail(path))
    with pytest.raises(Failure):
        write_sessions(pd.DataFrame({"a": ["text"]}), old_csv)
    monkeypatch.setattr(Path, "write_text", lambda self, *_, **__: _half_then_fail(self))
    with pytest.raises(Failure):
        write_yaml(old_yaml, {"a": 1})
    assert old_yaml.read_text(encoding="utf-8") == OLD == old_csv.read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["meta.yaml", "tidy.csv"]


def test_a_failed_diagram_keeps_the_old_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import mmm_toolkit.diagram

    model = tmp_path / "model.yaml"
    model.write_text(TINY_MODEL, encoding="utf-8")
    old = _old(tmp_path, "d.svg")

    def fail(graph: object, path: Path, image_format: str = "svg") -> None:
        path.write_text("<svg", encoding="utf-8")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(mmm_toolkit.diagram, "render", fail)
    assert main(["diagram", str(model), "-o", str(old)]) == 1
    assert "cannot be written (No space left on device)" in capsys.readouterr().err
    assert old.read_text(encoding="utf-8") == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.svg", "model.yaml"]
