"""`mmm params --template` writes a parameter file that `mmm simulate --params` reads unchanged;
`mmm simulate --use-initial` runs the same values without a file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from conftest import SHIPPED_MODEL, TINY_MODEL, WriteYaml

from mmm_toolkit.cli.main import main


def _template(tmp_path: Path, *argv: str) -> Path:
    path = tmp_path / "p.yaml"
    assert main(["params", *argv, "--template", "-o", str(path)]) == 0
    return path


def test_the_template_holds_every_estimated_id_quoted_at_its_initial_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _template(tmp_path, str(SHIPPED_MODEL), "--variant", "simplified")
    assert capsys.readouterr().out == f"{path}: 30 estimated parameters at initial values\n"
    assert main(["params", str(SHIPPED_MODEL), "--variant", "simplified", "--format", "json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    assert set(data) == {"parameters", "thresholds"}
    values = {**data["parameters"], **data["thresholds"]}
    assert values == {row["id"]: row["initial"] for row in listed}
    assert set(data["thresholds"]) == {
        "intention.quit_game : threshold",
        "intention.skip_puzzle : threshold",
    }
    entries = [line for line in path.read_text().splitlines() if line.startswith("  ")]
    assert len(entries) == len(values)
    assert all(line.startswith('  "') for line in entries)


def test_the_template_of_a_hand_written_model(write_yaml: WriteYaml, tmp_path: Path) -> None:
    model = write_yaml(TINY_MODEL)
    data = yaml.safe_load(_template(tmp_path, str(model)).read_text(encoding="utf-8"))
    # TINY_MODEL declares the threshold's initial value 0.5; the rest take their defaults.
    assert data["thresholds"] == {"intention.g : threshold": 0.5}
    assert "rpk.x <- input.x : slope" in data["parameters"]
    assert "goal.g <- emotion.e" in data["parameters"]


def _inputs(tmp_path: Path) -> Path:
    path = tmp_path / "in.csv"
    path.write_text("input.x,input.flag\n1,true\n3,false\n2,true\n", encoding="utf-8")
    return path


def test_simulate_reads_the_template_unchanged_and_use_initial_matches_it(
    write_yaml: WriteYaml, tmp_path: Path
) -> None:
    model = str(write_yaml(TINY_MODEL))
    template = _template(tmp_path, model)
    inputs = str(_inputs(tmp_path))
    common = ["simulate", model, "--inputs", inputs]
    assert main([*common, "--params", str(template), "-o", str(tmp_path / "a.csv")]) == 0
    assert main([*common, "--use-initial", "-o", str(tmp_path / "b.csv")]) == 0
    first = (tmp_path / "a.csv").read_text(encoding="utf-8")
    assert first == (tmp_path / "b.csv").read_text(encoding="utf-8")
    assert len(first.splitlines()) == 4
    meta = yaml.safe_load((tmp_path / "b.meta.yaml").read_text(encoding="utf-8"))
    assert meta["parameters"] == "initial values"


def test_params_and_use_initial_exclude_each_other(
    write_yaml: WriteYaml, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = str(write_yaml(TINY_MODEL))
    argv = ["simulate", model, "--inputs", "in.csv", "-o", "o.csv"]
    with pytest.raises(SystemExit) as caught:
        main([*argv, "--params", "p.yaml", "--use-initial"])
    assert caught.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(argv)
