"""Shipped models: the package copy equals the repository's models/, and names resolve anywhere."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from conftest import REPO_ROOT

from mmm_toolkit.cli.main import main
from mmm_toolkit.errors import InputUnreadableError
from mmm_toolkit.spec.loader import (
    load_model_document,
    resolve_model,
    shipped_directory,
    shipped_names,
)

PACKAGE_MODELS = REPO_ROOT / "mmm_toolkit" / "models"
READER_MODELS = REPO_ROOT / "models"


def test_the_package_copies_equal_the_repository_models() -> None:
    readers = sorted(p.name for p in READER_MODELS.glob("*.yaml"))
    shipped = sorted(p.name for p in PACKAGE_MODELS.glob("*.yaml"))
    assert shipped == readers, "copy every models/*.yaml to mmm_toolkit/models/"
    for name in readers:
        same = (READER_MODELS / name).read_bytes() == (PACKAGE_MODELS / name).read_bytes()
        assert same, f"models/{name} changed: cp models/{name} mmm_toolkit/models/{name}"


def test_the_schema_comment_resolves_from_the_repository_copy() -> None:
    first = (READER_MODELS / "chess_nao.yaml").read_text(encoding="utf-8").splitlines()[0]
    target = first.split("$schema=", 1)[1]
    assert (READER_MODELS / target).resolve() == REPO_ROOT / "schemas" / "mmm-model.schema.json"


def test_a_name_resolves_to_the_package_copy_from_any_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert shipped_names() == ["chess_nao", "rehab_coach"]
    assert resolve_model("chess_nao") == shipped_directory() / "chess_nao.yaml"
    assert shipped_directory().resolve() == PACKAGE_MODELS


def test_an_existing_file_wins_over_a_shipped_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("chess_nao").write_text("mmm: 1\n", encoding="utf-8")
    assert resolve_model("chess_nao") == Path("chess_nao")


@pytest.mark.parametrize("reference", ["chess", "chess_nao.yml"])
def test_an_unknown_name_lists_the_shipped_ones(
    reference: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputUnreadableError) as caught:
        resolve_model(reference)
    message = str(caught.value)
    shipped = "shipped models: chess_nao, rehab_coach"
    assert message == f"{reference}: no such file, nor a shipped model ({shipped})"


def test_a_missing_path_with_a_directory_is_only_a_missing_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputUnreadableError, match=r"^models/chess_nao: no such file$"):
        load_model_document("models/chess_nao")


def test_every_model_command_takes_a_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["validate", "chess_nao"]) == 0
    assert main(["params", "chess_nao", "--variant", "simplified"]) == 0
    assert main(["diagram", "chess_nao", "-o", "d.dot"]) == 0
    assert Path("d.dot").is_file()
    assert main(["validate", "chess"]) == 2
    assert "shipped models: chess_nao, rehab_coach" in capsys.readouterr().out


def test_models_lists_name_description_and_variants(
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = yaml.safe_load((READER_MODELS / "chess_nao.yaml").read_text(encoding="utf-8"))
    assert main(["models", "--format", "json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert [entry["name"] for entry in listed] == ["chess_nao", "rehab_coach"]
    assert listed[0] == {
        "name": "chess_nao",
        "description": " ".join(data["model"]["description"].split()),
        "variants": list(data["variants"]),
    }
    assert main(["models"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("chess_nao: A person solves lichess puzzles")
    assert f"  variants: {', '.join(data['variants'])}" in text
