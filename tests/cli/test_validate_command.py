"""`mmm validate`: problem lines, per-file summaries, exit codes 0/1/2 and the JSON shape."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import TINY_MODEL, WriteYaml, line_of

from mmm_toolkit.cli.main import main

UNUSED_INPUT = TINY_MODEL.replace("  rpk.x:\n", "  input.spare:\n    concept: unused\n  rpk.x:\n")
BROKEN = TINY_MODEL.replace(
    "    goal.g <- constant.c: estimate\n", "    goal.g <- goal.nothing: 1\n"
)
PROBLEM_LINE = re.compile(
    r"^(?P<file>.+):(?P<line>\d+):(?P<col>\d+): (error|warning) \[[a-z-]+\] .+$"
)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["validate", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_valid_model_exits_0(capsys: pytest.CaptureFixture[str], shipped_model: Path) -> None:
    code, out, _ = _run(capsys, str(shipped_model))
    assert code == 0
    assert out == f"{shipped_model}: valid\n"


def test_warnings_keep_a_model_valid(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml
) -> None:
    path = write_yaml(UNUSED_INPUT)
    code, out, _ = _run(capsys, str(path))
    assert code == 0
    lines = out.splitlines()
    assert lines[-1] == f"{path}: valid (1 warning)"
    assert lines[0].startswith(
        f"{path}:{line_of(UNUSED_INPUT, 'input.spare')}:3: warning [unused-variable] "
    )
    assert lines[0].endswith(")") and "(fix: " in lines[0]


def test_errors_exit_1_with_every_problem(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml
) -> None:
    path = write_yaml(BROKEN)
    code, out, _ = _run(capsys, str(path))
    assert code == 1
    *problems, summary = out.splitlines()
    assert summary == f"{path}: 1 error, 1 warning"
    assert all(PROBLEM_LINE.match(line) for line in problems)
    assert f"{path}:{line_of(BROKEN, 'goal.nothing')}:5: error [unknown-id]" in out
    assert "[unused-variable] 'constant.c'" in out


def test_all_files_are_reported_and_unreadable_exits_2(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml, tmp_path: Path, shipped_model: Path
) -> None:
    broken = write_yaml(BROKEN, "broken.yaml")
    binary = write_yaml(b"\x00\x01\x02", "binary.yaml")
    listing = write_yaml("- a\n- b\n", "list.yaml")
    missing = tmp_path / "missing.yaml"
    files = [missing, broken, binary, listing, shipped_model]
    code, out, _ = _run(capsys, *map(str, files))
    assert code == 2
    summaries = [line for line in out.splitlines() if not PROBLEM_LINE.match(line)]
    assert summaries == [
        f"{missing}: error [unreadable] no such file",
        f"{missing}: unreadable",
        f"{broken}: 1 error, 1 warning",
        f"{binary}: error [unreadable] a binary file, not YAML text",
        f"{binary}: unreadable",
        f"{listing}: error [unreadable] the top level is a list, not a mapping; expected a "
        "model file (sections mmm, model, variables, ...)",
        f"{listing}: unreadable",
        f"{shipped_model}: valid",
    ]


def test_invalid_yaml_is_unreadable_with_its_location(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml
) -> None:
    path = write_yaml("mmm: 1\nmodel: [unclosed\n")
    code, out, _ = _run(capsys, str(path))
    assert code == 2
    assert out.startswith(f"{path}:3:1: error [unreadable] not valid YAML")


def test_variants_apply_in_order(capsys: pytest.CaptureFixture[str], shipped_model: Path) -> None:
    code, out, _ = _run(
        capsys, str(shipped_model), "--variant", "simplified", "--variant", "bias_bored"
    )
    assert code == 0
    assert out == f"{shipped_model} (variants: simplified, bias_bored): valid\n"


def test_unknown_variant_exits_1(capsys: pytest.CaptureFixture[str], shipped_model: Path) -> None:
    code, out, _ = _run(capsys, str(shipped_model), "--variant", "nope")
    assert code == 1
    assert "error [unknown-variant] the model has no variant 'nope'" in out


def test_json_shape(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml, tmp_path: Path, shipped_model: Path
) -> None:
    broken = write_yaml(BROKEN)
    missing = tmp_path / "missing.yaml"
    code, out, _ = _run(
        capsys,
        str(shipped_model),
        str(broken),
        str(missing),
        "--format",
        "json",
        "--variant",
        "slow",
    )
    assert code == 2
    files = json.loads(out)["files"]
    assert [f["file"] for f in files] == [str(shipped_model), str(broken), str(missing)]
    assert [f["valid"] for f in files] == [True, False, False]
    assert all(f["variants"] == ["slow"] for f in files)
    assert files[0]["problems"] == []
    checks = [p["check"] for p in files[1]["problems"]]
    assert checks == ["unknown-variant", "unused-variable", "unknown-id"]
    problem = files[1]["problems"][0]
    assert set(problem) == {"severity", "check", "file", "line", "column", "path", "message", "fix"}
    assert files[2]["unreadable"] is True
    assert files[2]["problems"][0]["check"] == "unreadable"


def test_json_problem_fields(capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml) -> None:
    path = write_yaml(BROKEN)
    code, out, _ = _run(capsys, str(path), "--format", "json")
    assert code == 1
    [result] = json.loads(out)["files"]
    assert result == {
        "file": str(path),
        "variants": [],
        "valid": False,
        "unreadable": False,
        "problems": result["problems"],
    }
    warning, error = result["problems"]  # in line order
    assert (warning["severity"], warning["check"]) == ("warning", "unused-variable")
    assert (error["severity"], error["check"]) == ("error", "unknown-id")
    assert error["line"] == line_of(BROKEN, "goal.nothing") and error["column"] == 5
    assert error["path"] == "cognition.linkages.goal.g <- goal.nothing"
    assert error["file"] == str(path) and error["fix"]


def test_no_file_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as caught:
        main(["validate"])
    assert caught.value.code == 2
    capsys.readouterr()


def test_without_variant_every_variant_is_checked(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml
) -> None:
    text = TINY_MODEL + (
        "variants:\n"
        "  fine:\n    replace:\n      cognition:\n        iterations_per_step: 3\n"
        "  dangling:\n    add:\n      cognition:\n        linkages:\n"
        "          goal.g <- belief.y: 0.5\n"
    )
    path = write_yaml(text)
    code, out, _ = _run(capsys, str(path))
    assert code == 1
    [line, summary] = out.splitlines()
    assert line.startswith(f"{path}:{line_of(text, 'goal.g <- belief.y')}:")
    assert "with variant 'dangling': the source 'belief.y'" in line
    assert summary == f"{path}: 1 error"
    # Named, only the variants given are applied.
    assert _run(capsys, str(path), "--variant", "fine")[0] == 0
