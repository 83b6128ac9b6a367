"""A corpus of broken inputs for every command and reader, run through the CLI in-process.

Every entry must end with exit 1 or 2 and a report naming the file and the place (line, or
row and column): one line on stderr when the command fails, or a problem line on stdout for
the commands that report problems (`validate`, `data check`, `chess puzzles`). Never exit 70
(an internal error), never a traceback. A second corpus holds inputs that are read but are
suspicious (values off their declared type or range, a former column name): exit 0 and one
warning line naming the file, the line, the column and the fix.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import openpyxl
import pandas as pd
import pytest
from conftest import TINY_MODEL, TINY_PARAMETERS, line_of, write_file
from errors_page import STALE, on_page, relative, report_line

from mmm_toolkit.cli.main import main

REPO = Path(__file__).resolve().parents[2]
PROTOCOL = REPO / "mmm_toolkit" / "contexts" / "chess" / "data" / "training_protocol.yaml"
PUZZLES = REPO / "mmm_toolkit" / "contexts" / "chess" / "data" / "puzzles.csv"

PARAMETERS = TINY_PARAMETERS
INPUTS = "input.x,input.flag\n1,0\n2,1\n3,0\n"
TIDY = "participant,session,index,episode,kind,time,input.x\np,1,0,0,mid,1.5,1\np,1,1,0,end,3.0,2\n"
HUGE = "9" * 100_000  # an integer of 100,000 digits
LONG = "9" * 400  # an integer beyond the largest float
SLOPE = "      slope: {bounds: [0, 2]}\n"
WEIGHT = "goal.g <- constant.c: 0.1"


def params_with(value: str) -> str:
    """The parameter file with the value of `goal.g <- constant.c` (line 7) replaced."""
    return PARAMETERS.replace(WEIGHT, f"goal.g <- constant.c: {value}")


@dataclass(frozen=True)
class Case:
    argv: list[str]
    place: str  # what the report must contain: `file:line` or the file
    file: str = ""  # for a report that names the file apart from the place


Build = Callable[[Path], Case]


def _write(folder: Path, name: str, content: str | bytes) -> Path:
    return write_file(folder / name, content)


def _edit(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def model(
    new: str,
    old: str = "    goal: 0.9\n",
    needle: str = "",
    command: str = "validate",
    variant: str = "",
) -> Build:
    """The tiny model with `old` replaced by `new`; the problem is on the line of `needle`."""

    def build(folder: Path) -> Case:
        text = _edit(TINY_MODEL, old, new)
        path = _write(folder, "model.yaml", text)
        line = line_of(text, needle or new.strip().splitlines()[0])
        tail = {
            "validate": [],
            "params": [],
            "diagram": ["-o", str(folder / "d.svg")],
            "simulate": ["--params", "p.yaml", "--inputs", "in.csv", "-o", "out.csv"],
            "data": [],
            "simulate-cohort": ["--participants", "1", "--seed", "1", "-o", str(folder / "c")],
        }[command]
        tail += ["--variant", variant] if variant else []
        if command == "data":
            tidy = _write(folder, "tidy.csv", TIDY)
            return Case(["data", "check", str(tidy), "--model", str(path)], f"{path}:{line}")
        return Case([command, str(path), *tail], f"{path}:{line}")

    return build


def simulate(
    file: str,
    content: str | bytes,
    place: str = "",
    name: str = "",
    session: bool = False,
) -> Build:
    """`mmm simulate` of the tiny model with one broken input file (`file` is its option)."""

    def build(folder: Path) -> Case:
        model_path = _write(folder, "model.yaml", TINY_MODEL)
        files: dict[str, tuple[str, str | bytes]] = {
            "params": ("p.yaml", PARAMETERS),
            "inputs": ("in.csv", INPUTS),
        }
        default = {
            "initial-state": "s.yaml",
            "normalization": "n.yaml",
            "resets": "r.csv",
        }.get(file, files.get(file, ("", ""))[0])
        files[file] = (name or default, content)
        argv = ["simulate", str(model_path), "-o", str(folder / "out.csv")]
        for option, (file_name, text) in files.items():
            argv += [f"--{option}", str(_write(folder, file_name, text))]
        if session:
            argv += ["--session", "1"]
        broken = folder / (name or default)
        return Case(argv, f"{broken}:{place}" if place else str(broken))

    return build


def data(content: str | bytes, place: str = "", name: str = "tidy.csv") -> Build:
    def build(folder: Path) -> Case:
        path = _write(folder, name, content)
        return Case(["data", "check", str(path)], f"{path}:{place}" if place else str(path))

    return build


def parquet_with(column: str, value: object) -> Build:
    def build(folder: Path) -> Case:
        frame = pd.read_csv(_write(folder, "t.csv", TIDY))
        frame[column] = [frame[column][0], value]
        if isinstance(value, str):  # Parquet has no mixed columns: all of it is text then
            frame[column] = frame[column].astype(str)
        path = folder / "tidy.parquet"
        frame.to_parquet(path)
        return Case(["data", "check", str(path)], f"{path}:3")

    return build


def workbook(content: bytes | None = None, cell: object = None) -> Build:
    """A study workbook: raw bytes, or an otherwise empty one with `cell` in a Performance row."""

    def build(folder: Path) -> Case:
        path = folder / "Reply_p_1.xlsx"
        if content is not None:
            path.write_bytes(content)
        else:
            book = openpyxl.Workbook()
            sheet = book.active
            sheet.title = "Performance"
            sheet.append(["time_to_solve", "n_hints"])
            sheet.append([cell, 1])
            book.save(path)
        argv = ["chess", "import-study", str(folder), "--participant", "p"]
        return Case([*argv, "-o", str(folder / "t.csv")], str(path))

    return build


def puzzles(content: str | bytes, line: int = 0) -> Build:
    """`mmm chess puzzles`: its report names the file first, then each bad row by line."""

    def build(folder: Path) -> Case:
        path = _write(folder, "puzzles.csv", content)
        place = f"(line {line})" if line else str(path)
        return Case(["chess", "puzzles", str(path)], place, str(path))

    return build


def protocol(old: str, new: str, command: str = "simulate-cohort") -> Build:
    def build(folder: Path) -> Case:
        text = _edit(PROTOCOL.read_text(encoding="utf-8"), old, new)
        path = _write(folder, "protocol.yaml", text)
        place = f"{path}:{line_of(text, new.strip())}"
        if command == "play":
            argv = ["chess", "play", "--participant", "p", "--session", "1"]
            argv += ["--protocol", str(path), "-o", str(folder / "s.csv")]
            return Case(argv, place)
        shipped = str(REPO / "models" / "chess_nao.yaml")
        argv = ["simulate-cohort", shipped, "--participants", "1", "--seed", "1"]
        return Case([*argv, "-o", str(folder / "c"), "--protocol", str(path)], place)

    return build


def play_puzzles(content: str | bytes) -> Build:
    def build(folder: Path) -> Case:
        path = _write(folder, "puzzles.csv", content)
        argv = ["chess", "play", "--participant", "p", "--session", "1", "--puzzles", str(path)]
        argv += ["--model", str(REPO / "models" / "chess_nao.yaml"), "-o", str(folder / "s.csv")]
        return Case(argv, str(path))

    return build


def play_append(content: str | bytes, record: str = "", place: str = "") -> Build:
    """`mmm chess play --append` to a damaged session CSV (or a damaged record beside it)."""

    def build(folder: Path) -> Case:
        path = _write(folder, "s.csv", content)
        argv = ["chess", "play", "--participant", "p", "--session", "1", "--append", "-o"]
        argv += [str(path), "--model", str(REPO / "models" / "chess_nao.yaml")]
        if record:
            broken = _write(folder, "s.csv.meta.yaml", record)
            return Case(argv, str(broken))
        return Case(argv, f"{path}:{place}" if place else str(path))

    return build


def model_text(content: str | bytes, line: int = 0) -> Build:
    """`mmm validate` of a model file with `content`; the problem is on `line` (0: the file)."""

    def build(folder: Path) -> Case:
        path = _write(folder, "model.yaml", content)
        return Case(["validate", str(path)], f"{path}:{line}" if line else str(path))

    return build


def command(argv: list[str], broken: str) -> Build:
    """A command on the tiny model (`MODEL` in `argv`); the report names the file `broken`."""

    def build(folder: Path) -> Case:
        model_path = _write(folder, "model.yaml", TINY_MODEL)
        paths = [str(model_path) if arg == "MODEL" else arg for arg in argv]
        return Case(paths, str(model_path) if broken == "MODEL" else broken)

    return build


CORPUS: dict[str, Build] = {
    # --- YAML syntax -----------------------------------------------------------------------
    "yaml-unclosed-bracket": model_text("mmm: 1\nmodel:\n  name: t\nvariables: [input.x\n", 5),
    "yaml-tab-indentation": model_text("mmm: 1\nmodel:\n\tname: t\n", 3),
    "yaml-top-level-list": model_text("- mmm: 1\n- model: {name: t}\n"),
    "yaml-empty-file": model_text(""),
    # --- model files, through every command that reads one ------------------------------
    "model-huge-integer": model(f"    goal: {HUGE}\n"),
    "model-huge-integer-params": model(f"    goal: {HUGE}\n", command="params"),
    "model-huge-integer-diagram": model(f"    goal: {HUGE}\n", command="diagram"),
    "model-huge-integer-simulate": model(f"    goal: {HUGE}\n", command="simulate"),
    "model-huge-integer-data-check": model(f"    goal: {HUGE}\n", command="data"),
    "model-huge-integer-cohort": model(f"    goal: {HUGE}\n", command="simulate-cohort"),
    "model-huge-integer-key": model(f"    {HUGE}: 0.9\n"),
    "model-integer-beyond-floats": model(f"    goal: {LONG}\n"),
    "model-nan-fixed-value": model("    goal: .nan\n"),
    "model-nan-fixed-value-simulate": model("    goal: .nan\n", command="simulate"),
    "model-inf-initial": model(
        "    range: [-1, 1]\n    initial: .inf\n",
        "    range: [-1, 1]\n    measured: true\n    question: {text: how sure of x}\n",
        needle="initial: .inf",
    ),
    "model-overflowing-float": model("    goal: 1.0e+400\n"),
    "model-default-bounds-unknown-kind": model(
        "    goal: [-0.5, 0.5]\n    foo: [0, 1]\n", "    goal: [-0.5, 0.5]\n", needle="foo:"
    ),
    "model-offset-without-bounds": model(
        "      terms: {goal.g: 1}\n      offset: estimate\n",
        "      terms: {goal.g: 1}\n",
        needle="offset: estimate",
    ),
    "model-inf-bounds": model(
        "      slope: {bounds: [0, .inf]}\n", "      slope: {bounds: [0, 2]}\n"
    ),
    "model-inf-breakpoint": model(
        "    emotion.e <- belief.x: {schedule: {source_breakpoints: [-.inf]}}\n",
        "    emotion.e <- belief.x: {schedule: sign}\n",
    ),
    "model-huge-string-id": model(f"  input.{'x' * 200_000}:\n    concept: x\n", "  rpk.x:\n"),
    "model-link-twice-other-spacing": model(
        "    pk.x <- rpk.x: 1\n    pk.x  <-  rpk.x: 1\n", "    pk.x <- rpk.x: 1\n", "pk.x  <-"
    ),
    "model-measured-without-question": model(
        "", "    question: {text: how sure of x}\n", needle="    measured: true"
    ),
    "model-variant-replaces-nothing": model(
        "    action.g: intention.g\nvariants:\n  v:\n    replace:\n      cognition:\n"
        "        linkages:\n          goal.g <- belief.x: 0.3\n",
        "    action.g: intention.g\n",
        needle="goal.g <- belief.x: 0.3",
        variant="v",
    ),
    "model-binary": lambda folder: Case(
        ["validate", str(_write(folder, "m.yaml", b"\x00\x01\x02"))], str(folder / "m.yaml")
    ),
    # --- parameter, initial-state, normalization and resets files -------------------------
    "params-huge-integer": simulate("params", PARAMETERS + f"x: {HUGE}\n", "9"),
    "params-integer-beyond-floats": simulate(
        "params",
        params_with(LONG),
        "7",
    ),
    "params-nan": simulate("params", params_with(".nan"), "7"),
    "params-text-exponent": simulate(
        "params",
        params_with("1e400"),
        "7",
    ),
    "params-missing-id": simulate("params", PARAMETERS.replace("goal.g <- constant.c: 0.1\n", "")),
    "params-unknown-id": simulate("params", PARAMETERS + "goal.g <- nothing: 0.1\n", "9"),
    "params-given-twice": simulate("params", PARAMETERS + "goal.g <- emotion.e: 0.2\n", "9"),
    "params-threshold-outside-bounds": simulate(
        "params", PARAMETERS.replace('threshold": 0.5', 'threshold": 5'), "8"
    ),
    "params-a-list": simulate("params", "- 1\n- 2\n"),
    "params-unknown-section": simulate("params", "parameters:\n  a: 1\nthreshold:\n  b: 1\n", "3"),
    "params-empty": simulate("params", ""),
    "params-huge-string": simulate("params", PARAMETERS + f"{'k' * 300_000}: 1\n", "9"),
    "initial-state-nan": simulate("initial-state", "belief.x: .nan\n", "1"),
    "initial-state-not-a-state": simulate("initial-state", "pk.x: 0.5\n", "1"),
    "initial-state-huge-integer": simulate("initial-state", f"belief.x: {HUGE}\n", "1"),
    "normalization-negative": simulate("normalization", "input.x: -1\n", "1"),
    "normalization-unknown": simulate("normalization", "input.q: 2\n", "1"),
    "normalization-beyond-floats": simulate("normalization", f"input.x: {LONG}\n", "1"),
    "resets-text": simulate("resets", "step,belief.x\n2,abc\n", "2"),
    "resets-infinite-step": simulate("resets", "step,belief.x\n1e400,0.1\n", "2"),
    "resets-step-outside": simulate("resets", "step,belief.x\n9,0.1\n", "2"),
    "resets-unknown-column": simulate("resets", "step,belief.y\n2,0.1\n", "1"),
    "resets-empty": simulate("resets", ""),
    # --- inputs tables ---------------------------------------------------------------------
    "inputs-missing-column": simulate("inputs", "input.x\n1\n2\n", "1"),
    "inputs-text-cell": simulate("inputs", "input.x,input.flag\n1,0\nabc,1\n", "3"),
    "inputs-overflowing-cell": simulate("inputs", "input.x,input.flag\n1,0\n1e400,1\n", "3"),
    "inputs-infinite-cell": simulate("inputs", "input.x,input.flag\n1,0\n-inf,1\n", "3"),
    "inputs-empty-cell": simulate("inputs", "input.x,input.flag\n1,0\n,1\n", "3"),
    "inputs-huge-integer-cell": simulate("inputs", f"input.x,input.flag\n1,0\n{HUGE},1\n", "3"),
    "inputs-huge-text-cell": simulate(
        "inputs", "input.x,input.flag\n1,0\n" + "a" * 100_000 + ",1\n", "3"
    ),
    "inputs-boolean-word-unknown": simulate("inputs", "input.x,input.flag\n1,no\n2,maybe\n", "3"),
    "inputs-no-rows": simulate("inputs", "input.x,input.flag\n"),
    "inputs-empty-file": simulate("inputs", ""),
    "inputs-binary": simulate("inputs", b"\xff\xfe\x00\x01"),
    "inputs-not-parquet": simulate("inputs", "hello", name="in.parquet"),
    "inputs-session-text-cell": simulate(
        "inputs",
        "session,kind,input.x,input.flag\n1,mid,1,0\n1,help,,\n1,end,abc,1\n",
        "4",
        session=True,
    ),
    # --- tidy data -------------------------------------------------------------------------
    "tidy-negative-time": data(TIDY.replace("mid,1.5", "mid,-5"), "2"),
    "tidy-infinite-time": data(TIDY.replace("mid,1.5", "mid,inf"), "2"),
    "tidy-infinite-input": data(TIDY.replace("end,3.0,2", "end,3.0,1e400"), "3"),
    "tidy-overflowing-session": data(TIDY.replace("p,1,1,0", "p,1e400,1,0"), "3"),
    "tidy-huge-integer-session": data(TIDY.replace("p,1,1,0", f"p,{HUGE},1,0"), "3"),
    "tidy-text-in-time": data(TIDY.replace("end,3.0", "end,soon"), "3"),
    "tidy-boolean-word-unknown": data(TIDY.replace("end,3.0,2", "end,3.0,maybe"), "3"),
    "tidy-empty": data(""),
    "tidy-binary": data(b"\xff\xfe\x00\x01"),
    "tidy-not-parquet": data("hello", name="tidy.parquet"),
    "tidy-parquet-negative-time": parquet_with("time", -1.0),
    "tidy-parquet-text-time": parquet_with("time", "soon"),
    # --- study workbooks -------------------------------------------------------------------
    "workbook-not-a-workbook": workbook(b"not a workbook"),
    "workbook-empty-file": workbook(b""),
    "workbook-text-in-a-number": workbook(cell="slow"),
    # --- puzzle files ----------------------------------------------------------------------
    "puzzles-empty": puzzles(""),
    "puzzles-binary": puzzles(b"\x00\x01"),
    "puzzles-huge-rating": puzzles(
        f"PuzzleId,FEN,Moves,Rating\na,8/8/8/8/8/8/8/8 w - - 0 1,e2e4,{HUGE}\n", 2
    ),
    "puzzles-huge-field": puzzles(f"PuzzleId,FEN,Moves,Rating\na,{'x' * 200_000},e2e4,1000\n"),
    "puzzles-no-header": puzzles("a,b,c\n"),
    "play-puzzles-binary": play_puzzles(b"\x00\x01"),
    "play-append-damaged-row": play_append(
        "participant,session,index,episode,time\np,1,zz,0,1\n", place="2"
    ),
    "play-append-infinite-time": play_append(
        "participant,session,index,episode,time\np,1,0,0,inf\n", place="2"
    ),
    "play-append-not-utf8": play_append(b"participant\n\xff\xfe\n"),
    "play-append-damaged-record": play_append("participant\n", record="runs: [unclosed\n"),
    # --- protocol files --------------------------------------------------------------------
    "protocol-huge-integer": protocol("group_size: 3\n", f"group_size: {HUGE}\n"),
    "protocol-overflowing-float": protocol("group_size: 3\n", "group_size: 1.0e+400\n"),
    "protocol-nan-timer": protocol("timer_seconds: 200\n", "timer_seconds: .nan\n"),
    "protocol-huge-integer-play": protocol("group_size: 3\n", f"group_size: {HUGE}\n", "play"),
    # --- the command line ------------------------------------------------------------------
    "cli-no-such-model": command(["validate", "no_such_model.yaml"], "no_such_model.yaml"),
    "cli-unknown-variant": command(["validate", "MODEL", "--variant", "nope"], "MODEL"),
    "cli-diagram-format": command(["diagram", "MODEL", "-o", "d.gif"], "d.gif"),
    "cli-no-such-data-file": command(["data", "check", "no_such.csv"], "no_such.csv"),
    "cli-no-such-params-file": command(
        ["simulate", "MODEL", "--params", "no_such.yaml", "--inputs", "in.csv", "-o", "o.csv"],
        "no_such.yaml",
    ),
}


# --- inputs that are read, with a warning ----------------------------------------------------

#: The tiny model with input.x declared as an integer in [0, 10].
DECLARED_MODEL = _edit(
    TINY_MODEL,
    "  input.x:\n    concept: an input\n",
    "  input.x:\n    concept: an input\n    type: integer\n    range: [0, 10]\n",
)


def declared_simulate(inputs: str, place: str) -> Build:
    """`mmm simulate` of the declared model on an inputs table with a value off its declaration."""

    def build(folder: Path) -> Case:
        model_path = _write(folder, "model.yaml", DECLARED_MODEL)
        table = _write(folder, "in.csv", inputs)
        argv = ["simulate", str(model_path), "--params", str(_write(folder, "p.yaml", PARAMETERS))]
        argv += ["--inputs", str(table), "-o", str(folder / "out.csv")]
        return Case(argv, f"{table}:{place}", "column '")

    return build


def base_parameters_under_variant(place: str) -> Build:
    """`mmm simulate --variant v` with the parameter file of the base model (v removes one)."""

    def build(folder: Path) -> Case:
        variant = "variants:\n  v:\n    remove: [goal.g <- constant.c]\n"
        model_path = _write(folder, "model.yaml", TINY_MODEL + variant)
        params = _write(folder, "p.yaml", PARAMETERS)
        argv = ["simulate", str(model_path), "--variant", "v", "--params", str(params)]
        argv += ["--inputs", str(_write(folder, "in.csv", INPUTS)), "-o", str(folder / "o.csv")]
        return Case(argv, f"{params}:{place}", "'goal.g <- constant.c'")

    return build


def declared_data(tidy: str, place: str) -> Build:
    """`mmm data check --model` of a tidy file against the declared model."""

    def build(folder: Path) -> Case:
        model_path = _write(folder, "model.yaml", DECLARED_MODEL)
        table = _write(folder, "tidy.csv", tidy)
        argv = ["data", "check", str(table), "--model", str(model_path)]
        return Case(argv, f"{table}:{place}", "column '")

    return build


TIDY_DECLARED = (
    "participant,session,index,episode,kind,time,input.x,input.flag,belief.x,goal.g,emotion.e\n"
    "p,1,0,0,mid,1,1,yes,0.1,0.2,0.3\np,1,1,0,end,2,2,No,0.2,0.1,0.4\n"
)

WARNED: dict[str, Build] = {
    "inputs-outside-range": declared_simulate("input.x,input.flag\n1,0\n30,1\n", "3"),
    "inputs-not-whole": declared_simulate("input.x,input.flag\n1,0\n2.5,1\n", "3"),
    "inputs-boolean-not-0-or-1": declared_simulate("input.x,input.flag\n1,0\n2,2\n", "3"),
    "tidy-outside-range": declared_data(TIDY_DECLARED.replace("end,2,2,", "end,2,-4,"), "3"),
    "tidy-boolean-not-0-or-1": declared_data(TIDY_DECLARED.replace("yes", "3"), "2"),
    "tidy-former-episode-column": data(TIDY.replace(",episode,", ",puzzle,"), "1"),
    "params-of-the-base-model-under-a-variant": base_parameters_under_variant("7:1"),
}


@pytest.mark.parametrize("name", list(WARNED))
def test_a_suspicious_input_is_read_with_one_located_warning(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    case = WARNED[name](tmp_path)
    code, out, err = _run(case.argv, capsys)
    assert code == 0, (code, out, err)
    warned = [line for line in (out + err).splitlines() if "warning [" in line]
    assert len(warned) == 1, out + err
    assert case.place + ": warning [" in warned[0] and "(fix: " in warned[0]
    assert case.file in warned[0]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", list(CORPUS))
def test_a_broken_input_is_one_located_error(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # relative names in the simulate cases
    case = CORPUS[name](tmp_path)
    code, out, err = _run(case.argv, capsys)
    assert code in (1, 2), (code, out, err)
    assert "internal error" not in err and "Traceback" not in out + err
    report = err or out
    assert case.file in report
    if err:
        assert err.count("\n") == 1, err
        assert case.place in err, (case.place, err)
    else:
        located = [line for line in out.splitlines() if case.place in line]
        assert located, (case.place, out)
    assert all(len(line) < 2_000 for line in (out + err).splitlines())
    assert on_page(relative(report_line(out, err, case.place), tmp_path)), STALE
