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


def _shipped_inputs(tmp_path: Path) -> Path:
    """The inputs of a simulated participant's session 1 (the shipped model's inputs)."""
    cohort = tmp_path / "cohort"
    argv = ["simulate-cohort", str(SHIPPED_MODEL), "--participants", "1", "--seed", "4"]
    assert main([*argv, "-o", str(cohort)]) == 0
    (participant,) = [p for p in cohort.iterdir() if p.is_dir()]
    return participant / "sessions.csv"


def test_a_base_model_file_is_read_under_a_variant_that_removes_parameters(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = tmp_path / "base.yaml"
    variant = tmp_path / "variant.yaml"
    assert main(["params", str(SHIPPED_MODEL), "--template", "-o", str(base)]) == 0
    assert main(["params", str(SHIPPED_MODEL), "--variant", "simplified", "--template",
                 "-o", str(variant)]) == 0  # fmt: skip
    ids = {}
    for name, path in (("base", base), ("variant", variant)):
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        ids[name] = {**data["parameters"], **data["thresholds"]}
    removed = set(ids["base"]) - set(ids["variant"])
    assert len(removed) == 10  # 40 estimated in the base model, 30 with `simplified`
    inputs = _shipped_inputs(tmp_path)
    capsys.readouterr()
    outputs = []
    for path in (base, variant):
        out = tmp_path / f"{path.stem}.csv"
        argv = ["simulate", str(SHIPPED_MODEL), "--variant", "simplified", "--params", str(path)]
        assert main([*argv, "--inputs", str(inputs), "--session", "1", "-o", str(out)]) == 0
        outputs.append(out.read_text(encoding="utf-8"))
    err = capsys.readouterr().err
    [note] = [line for line in err.splitlines() if "params.removed-by-variant" in line]
    assert note.startswith(f"mmm simulate: {base}:") and "10 parameter(s)" in note
    shown = {text for text in removed if f"'{text}'" in note}
    assert len(shown) == 5 and "and 5 more" in note
    assert outputs[0] == outputs[1]  # the ignored values change nothing


def test_an_id_of_no_version_of_the_model_is_still_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = tmp_path / "base.yaml"
    assert main(["params", str(SHIPPED_MODEL), "--template", "-o", str(base)]) == 0
    base.write_text(base.read_text() + '  "goal.nothing <- emotion.bored": 0.1\n')
    inputs = _shipped_inputs(tmp_path)
    argv = ["simulate", str(SHIPPED_MODEL), "--variant", "simplified", "--params", str(base)]
    assert (
        main([*argv, "--inputs", str(inputs), "--session", "1", "-o", str(tmp_path / "o.csv")]) == 1
    )
    assert "'goal.nothing <- emotion.bored' is not a parameter" in capsys.readouterr().err


def test_a_ground_truth_is_a_parameter_file_with_its_record_beside(tmp_path: Path) -> None:
    from mmm_toolkit.files import TRUTH_SECTION, read_parameters

    truth = _shipped_inputs(tmp_path).parent / "truth.yaml"
    data = yaml.safe_load(truth.read_text(encoding="utf-8"))
    assert TRUTH_SECTION in data and "normalization" in data
    assert read_parameters(truth).values == {**data["parameters"], **data["thresholds"]}


@pytest.mark.parametrize(("section", "hint"), [("threshold", "'thresholds'"), ("extra", "")])
def test_an_unknown_section_is_a_located_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], section: str, hint: str
) -> None:
    from mmm_toolkit.errors import ParameterError
    from mmm_toolkit.files import read_parameters

    path = tmp_path / "p.yaml"
    path.write_text(f"parameters:\n  a: 1\n{section}:\n  b: 2\n", encoding="utf-8")
    with pytest.raises(ParameterError) as raised:
        read_parameters(path)
    message = str(raised.value)
    assert message.startswith(f"{path}:3:1: unknown section '{section}'")
    assert (f"did you mean {hint}?" in message) == bool(hint) and "fix:" in message
