"""docs/errors.md ("common errors"): every case of the broken-input corpora, as the user sees it.

The cases are those of tests/cli/test_broken_inputs.py (run through the command line) and of
tests/validate/test_checks.py (one per check of validation). Each entry shows the broken lines,
the command, the message it printed and the fix. Both tests assert that their case's message
is on the page, so a changed message fails them until the page is regenerated:
`make docs` runs `python tests/errors_page.py -o docs/errors.md`.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from mmm_toolkit.cli.reference import write_page
from mmm_toolkit.errors import shorten_words

REPO = Path(__file__).resolve().parents[1]
PAGE = REPO / "docs" / "errors.md"
STALE = "docs/errors.md is stale: run `make docs` and commit it"

#: The sections of the page, in the order a user meets the stages.
STAGES = (
    "YAML syntax and reading",
    "Schema",
    "Semantic checks",
    "Parameter, state, normalization and resets files",
    "Data files",
    "Chess context files",
    "Command line",
)
#: The stage of a corpus case, by the first word of its name.
_PREFIX_STAGES = {
    "params": STAGES[3],
    "initial": STAGES[3],
    "normalization": STAGES[3],
    "resets": STAGES[3],
    "inputs": STAGES[4],
    "tidy": STAGES[4],
    "workbook": STAGES[4],
    "puzzles": STAGES[5],
    "play": STAGES[5],
    "protocol": STAGES[5],
    "cli": STAGES[6],
}
#: The fix of each case whose message names none (the message says what is wrong only).
FIXES = {
    "yaml-unclosed-bracket": "close the `[` (or `{`) on the line the bracket opens",
    "yaml-tab-indentation": "indent with spaces: YAML does not allow tabs",
    "model-huge-integer-key": "write ids as `<kind>.<name>`; a key is a short text",
    "model-huge-string-id": "write ids as `<kind>.<name>`, each key followed by `:`",
    "model-binary": "give the model's YAML text file (UTF-8)",
    "params-integer-beyond-floats": "write a finite number (at most about 1.7e+308)",
    "params-nan": "write a finite number; leave out nothing the model estimates",
    "params-text-exponent": "write the number without quotes and within 1.7e+308",
    "params-unknown-id": "use the ids that `mmm params MODEL` lists (or start from "
    "`mmm params MODEL --template`)",
    "params-huge-string": 'each line is `"<parameter id>": <number>`',
    "initial-state-nan": "write a finite number",
    "initial-state-not-a-state": "give initial values of beliefs, goals and emotions only",
    "normalization-negative": "write a positive divisor",
    "normalization-unknown": "key divisors by the model's input ids",
    "normalization-beyond-floats": "write a finite number (at most about 1.7e+308)",
    "resets-text": "write a number in every state cell",
    "resets-infinite-step": "write the step as a whole number",
    "resets-step-outside": "write a step between 1 and the number of input rows",
    "resets-unknown-column": "name the columns `step` and the model's state ids",
    "inputs-text-cell": "write a number in every input cell",
    "inputs-overflowing-cell": "write a finite number (at most about 1.7e+308)",
    "inputs-infinite-cell": "write a finite number",
    "inputs-huge-integer-cell": "write a finite number (at most about 1.7e+308)",
    "inputs-huge-text-cell": "write a number in every input cell",
    "inputs-session-text-cell": "write a number in every input cell of the session's data points",
    "puzzles-empty": "give a lichess puzzle CSV with its header row",
    "puzzles-binary": "give a lichess puzzle CSV (text)",
    "puzzles-huge-rating": "write the rating as a whole number",
    "puzzles-huge-field": "give a lichess puzzle CSV: one puzzle per line",
    "puzzles-no-header": "start the file with the header `PuzzleId,FEN,Moves,Rating,...`",
    "play-puzzles-binary": "give a lichess puzzle CSV (text)",
    "play-append-damaged-record": "remove the damaged `.meta.yaml` record beside the session "
    "file, or write to a new file",
    "[control] no-candidates": "list at least one value the robot may choose",
    "cli-no-such-model": "give the path of a model file, or a name that `mmm models` lists",
    "cli-no-such-data-file": "give the path of an existing data file",
    "cli-no-such-params-file": "give the path of an existing parameter file "
    "(`mmm params MODEL --template -o P.yaml` starts one)",
}
#: First words of a message's last clause that make it a fix ("...; add the column").
_IMPERATIVES = {"add", "correct", "give", "remove", "use", "write"}
_CHECK = re.compile(r": (?:error|warning) \[([a-z.-]+)\] ")
_FIX = re.compile(r" \(fix: (.*)\)(?: \(and \d+ more\))?$")


@dataclass(frozen=True)
class Entry:
    title: str
    stage: str
    file: str  # the broken file, as named in the command
    example: str  # the lines of it that break
    command: str
    report: str  # the line the command prints

    @property
    def fix(self) -> str:
        """The fix the message gives (its `(fix: ...)`), else the one written for the case."""
        found = _FIX.search(self.report)
        if found:
            return found[1]
        _, _, tail = self.report.rpartition("; ")
        if tail.startswith("expected "):
            return "give " + tail.removeprefix("expected ")
        return tail if tail.split(" ")[0] in _IMPERATIVES else FIXES.get(self.title, "")


@cache
def page_text() -> str:
    return PAGE.read_text(encoding="utf-8") if PAGE.exists() else ""


def on_page(report: str) -> bool:
    """Whether a message, as a case prints it now, is on the committed page."""
    return f"\n{report}\n" in page_text()


def relative(text: str, folder: Path) -> str:
    """`text` with the case's folder and the checkout left out of paths."""
    return text.replace(f"{folder}/", "").replace(str(folder), ".").replace(f"{REPO}/", "")


def report_line(out: str, err: str, place: str) -> str:
    """What the user reads: the line on stderr, or the first problem line naming the place."""
    if err:
        return err.strip()
    lines = [line.strip() for line in out.splitlines() if place in line]
    errors = [line for line in lines if ": error [" in line]
    return (errors or lines)[0]


def corpus_stage(name: str, report: str) -> str:
    stage = _PREFIX_STAGES.get(name.split("-")[0])
    if stage is not None:
        return stage
    check = _CHECK.search(report)
    if check is None or check[1] == "unreadable":
        return STAGES[0]
    return STAGES[1] if check[1] == "schema" else STAGES[2]


def _snippet(path: Path, line: int) -> str:
    """The lines of `path` that break, cut to a readable size."""
    if not path.is_file():
        return "(no such file)"
    data = path.read_bytes()
    if not data:
        return "(an empty file)"
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return "(binary, not UTF-8 text)"
    if "\x00" in text:
        return "(binary data)"
    lines = text.splitlines()
    if 0 < line <= len(lines):
        return shorten_words(lines[line - 1])
    shown = lines if len(lines) <= 4 else [*lines[:3], "..."]
    return "\n".join(shorten_words(line) for line in shown)


def _broken_file(place: str, file: str) -> tuple[str, int]:
    """The broken file and line (0: the whole file) that a corpus case's place names."""
    name, colon, line = place.rpartition(":")
    if colon and line.isdigit():
        return name, int(line)
    found = re.search(r"\(line (\d+)\)", place)
    return (file, int(found[1])) if found else (file or place, 0)


def corpus_entry(name: str, argv: Sequence[str], place: str, file: str, report: str) -> Entry:
    """The entry of one case of the broken-input corpus, from its run (in its folder)."""
    path, line = _broken_file(place, file)
    command = " ".join(["mmm", *argv])
    return Entry(
        name, corpus_stage(name, report), path, _snippet(Path(path), line), command, report
    )


def check_title(check: str, case_id: str) -> str:
    return f"[{check}]" if case_id == check else f"[{check}] {case_id}"


def _corpus_entries() -> Iterator[Entry]:
    from test_broken_inputs import CORPUS

    from mmm_toolkit.cli.main import main

    for name, build in CORPUS.items():
        with tempfile.TemporaryDirectory() as name_of_folder:
            folder = Path(name_of_folder).resolve()
            before = Path.cwd()
            os.chdir(folder)
            try:
                case = build(folder)
                out, err = io.StringIO(), io.StringIO()
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                    main(case.argv)
                report = report_line(out.getvalue(), err.getvalue(), case.place)
                yield corpus_entry(
                    name,
                    [relative(arg, folder) for arg in case.argv],
                    relative(case.place, folder),
                    relative(case.file, folder),
                    relative(report, folder),
                )
            finally:
                os.chdir(before)


def check_cases() -> list[tuple[str, tuple[Any, ...]]]:
    """The title and the values (check, old, new, severity, expect) of each check's case."""
    from test_checks import CASES

    cases = []
    for param in CASES:  # pytest's ParameterSet, typed `object` there
        values = tuple(getattr(param, "values"))  # noqa: B009
        cases.append((check_title(str(values[0]), str(getattr(param, "id"))), values))  # noqa: B009
    return cases


def _check_entries() -> Iterator[Entry]:
    from test_checks import _edit, reported

    for title, (check, old, new, severity, expect) in check_cases():
        text, line = _edit(old, new, expect)
        problem = reported(text, check, severity, line)
        example = new.replace("@", "").rstrip("\n") or f"(removed: {old.strip()})"
        stage = STAGES[1] if check == "schema" else STAGES[2]
        report = problem.as_text()
        yield Entry(title, stage, "tiny.yaml", example, "mmm validate tiny.yaml", report)


def _fence(text: str, language: str) -> list[str]:
    return [f"```{language}", text, "```"]


def _render(entry: Entry) -> list[str]:
    fix = entry.fix or "(none known: please report the case)"
    return [
        f"### {entry.title}",
        "",
        f"In `{entry.file}`:",
        "",
        *_fence(entry.example, "yaml" if entry.file.endswith(".yaml") else "text"),
        "",
        *_fence(f"$ {entry.command}\n{entry.report}", "text"),
        "",
        f"Fix: {fix}",
        "",
    ]


_INTRO = """\
# Common errors

Every message of validation and of the readers, as the command prints it, with a minimal
example and its fix, grouped by the stage that finds it. Generated by running every case of
the broken-input corpora of the tests (`tests/cli/test_broken_inputs.py` through the command
line, `tests/validate/test_checks.py` one per check): do not edit, run `make docs`. Those
tests fail when a message changes and this page is not regenerated.

The examples of the semantic checks edit a small valid model (`tiny.yaml`: every kind of
variable once, `TINY_MODEL` in `tests/conftest.py`); the example shows the lines written
into it. A message names the file, the line and column, the check in brackets, and the fix;
`mmm validate` prints every problem at once, the other commands the first one (and how many
more). Exit codes: 1 for a problem in the input, 2 for an input that cannot be read.
"""


def render(entries: Sequence[Entry]) -> str:
    lines = [_INTRO]
    for stage in STAGES:
        members = [entry for entry in entries if entry.stage == stage]
        count = f"{len(members)} {'message' if len(members) == 1 else 'messages'}"
        lines.append(f"- [{stage}](#{_anchor(stage)}): {count}")
    lines.append("")
    for stage in STAGES:
        lines.extend([f"## {stage}", ""])
        for entry in entries:
            if entry.stage == stage:
                lines.extend(_render(entry))
    return "\n".join(lines).rstrip() + "\n"


def _anchor(heading: str) -> str:
    return re.sub(r"[^a-z0-9 -]", "", heading.lower()).replace(" ", "-")


def corpora_importable() -> None:
    """Make the corpora importable as pytest imports them (rootdir-relative module names)."""
    tests = REPO / "tests"
    for folder in (tests, tests / "cli", tests / "validate"):
        if str(folder) not in sys.path:
            sys.path.append(str(folder))


def generate() -> str:
    corpora_importable()
    return render([*_corpus_entries(), *_check_entries()])


def main(argv: Sequence[str] | None = None) -> int:
    return write_page(generate, "Write docs/errors.md.", argv)


if __name__ == "__main__":
    sys.exit(main())
