"""Every check of validation, each with one failing example: the check name and the line.

Each case edits the tiny model of conftest.py. `@` in the new text marks the start of the
line the problem must be reported on (or `expect` names a text on that line).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import TINY_MODEL, line_of
from errors_page import STALE, on_page

from mmm_toolkit.errors import Problem, Severity
from mmm_toolkit.spec.loader import parse_document
from mmm_toolkit.validate import checks, validate_document

E, W = Severity.ERROR, Severity.WARNING

VARIABLE = "  rpk.x:\n"
INPUT_X = "  input.x:\n    concept: an input\n"
PK_X = "  pk.x:\n    concept: perceived x\n"
BELIEF_X = "    concept: believed x\n    range: [-1, 1]\n    measured: true\n"
QUESTION_X = "    question: {text: how sure of x}\n"
GOAL = "    concept: a goal\n"
LINKS = "    goal.g <- constant.c: estimate\n"
SLOPE = "      slope: {bounds: [0, 2]}\n"
AFFINE = "      family: affine\n" + SLOPE
ACTIONS = "  actions:\n    action.g: intention.g\n"
TERMS = "      terms: {goal.g: 1}\n"


def case(
    check: str, old: str, new: str, severity: Severity = E, expect: str = "", name: str = ""
) -> object:
    return pytest.param(check, old, new, severity, expect, id=name or check)


CASES = [
    case("duplicate-id", VARIABLE, "@  input.x:\n    concept: twice\n" + VARIABLE),
    case(
        "duplicate-id",
        LINKS,
        LINKS + "@    goal.g  <-  constant.c: 0.1\n",
        name="same-link-other-spacing",
    ),
    case("link-id", LINKS, LINKS + "@    goal.g <-  belief.x: 0.1\n", name="spacing"),
    case("question-missing", QUESTION_X, "", expect="    measured: true"),
    case("variable-id", VARIABLE, "@  thing.x:\n    concept: what\n" + VARIABLE, name="kind"),
    case(
        "variable-id",
        VARIABLE,
        "@  input.Bad-Name:\n    concept: what\n    recorded_only: true\n" + VARIABLE,
        name="name",
    ),
    case("measured-not-state", PK_X, PK_X + "@    measured: true\n"),
    case("teacher-forcing", BELIEF_X, BELIEF_X + "@    teacher_forcing: {value: 1}\n"),
    case(
        "action-observation",
        "  action.g:\n    concept: does g\n",
        "  action.g:\n    concept: does g\n@    observed: {input: input.x}\n",
    ),
    case(
        "teacher-forcing",
        "  constant.c:",
        "  belief.h:\n    concept: hidden\n@    teacher_forcing: {input: input.flag}\n"
        "  constant.c:",
        name="boolean-mapping",
    ),
    case("question-unmeasured", PK_X, PK_X + "@    question: {text: how much}\n", W),
    case("kind-field", BELIEF_X, BELIEF_X + "@    normalize: participant_max\n", name="input"),
    case("kind-field", GOAL, GOAL + "@    value: 2\n", name="value"),
    case(
        "constant-value",
        "  constant.c:\n    concept: a trait\n    value: 1\n",
        "@  constant.c:\n    concept: a trait\n",
    ),
    case("range", "believed x\n    range: [-1, 1]\n", "believed x\n@    range: [1, -1]\n"),
    case("initial-outside-range", BELIEF_X, BELIEF_X + "@    initial: 3\n"),
    case("answer-scale", QUESTION_X, "@    question: {text: q, scale: [10, 0]}\n"),
    case("access", INPUT_X, INPUT_X + "@    captured_by: input.flag\n", name="not-keep-last"),
    case(
        "access",
        INPUT_X,
        INPUT_X + "    access: keep_last\n@    captured_by: pk.x\n",
        name="flag-not-boolean-input",
    ),
    case(
        "unknown-id",
        INPUT_X,
        INPUT_X + "    access: keep_last\n@    captured_by: input.no\n",
        name="captured-by",
    ),
    case("link-id", LINKS, LINKS + "@    goal.g from emotion.e: 0.1\n"),
    case("unknown-id", LINKS, LINKS + "@    goal.g <- emotion.nothing: 0.1\n", name="linkage"),
    case("module-order", LINKS, LINKS + "@    belief.x <- rpk.x: 1\n", name="against-order"),
    case("module-order", LINKS, LINKS + "@    rpk.x <- pk.x: 1\n", name="into-rpk"),
    case(
        "module-order",
        "  reasoning:\n",
        "  reasoning:\n@    rpk.x <- belief.x:\n      family: affine\n      slope: 1\n",
        name="reasoning",
    ),
    case("module-order", TERMS, "@      terms: {emotion.e: 1}\n", name="intention-term"),
    case(
        "recorded-only-used",
        INPUT_X,
        INPUT_X + "    recorded_only: true\n",
        W,
        expect="    rpk.x <- input.x:",
    ),
    case("family", AFFINE, "@      family: boolean\n      if_true: 1\n      if_false: 0\n"),
    case(
        "decay",
        AFFINE,
        "      family: exponential\n      amplitude: {bounds: [-1, 0]}\n"
        "@      decay: {bounds: [-1, 1]}\n",
        W,
    ),
    case("self-linkage", LINKS, LINKS + "@    goal.g <- goal.g: 0.5\n"),
    case(
        "schedule",
        LINKS,
        LINKS + "@    goal.g <- belief.x: {bounds: [-1, 1], pieces: {neg: 0}}\n",
        name="pieces-without-schedule",
    ),
    case(
        "schedule",
        LINKS,
        LINKS + "@    goal.g <- belief.x: {schedule: sign, pieces: {mid: 0}}\n",
        name="unknown-piece",
    ),
    case(
        "breakpoints",
        LINKS,
        LINKS + "@    goal.g <- belief.x: {schedule: {source_breakpoints: [1, 0]}}\n",
        name="not-increasing",
    ),
    case("breakpoints", LINKS, LINKS + "@    goal.g <- belief.x: {schedule: {}}\n", name="none"),
    case(
        "breakpoints",
        LINKS,
        LINKS + "@    goal.g <- belief.x: {schedule: {source_breakpoints: [0], "
        "source_labels: [a]}}\n",
        name="labels",
    ),
    case("self-weight", "    goal: 0.9\n", "@    goal: 1.2\n", W, name="not-forgetting"),
    case("self-weight", "    goal: 0.9\n", "    goal: 0.9\n@    pk.x: 0.5\n", name="no-memory"),
    case("self-weight", "    goal: 0.9\n", "    goal: 0.9\n@    nothing: 0.5\n", name="unknown"),
    case("missing-bounds", SLOPE, "@      slope: estimate\n"),
    case("bounds", SLOPE, "@      slope: {bounds: [2, 0]}\n"),
    case("initial-outside-bounds", SLOPE, "@      slope: {bounds: [0, 2], initial: 5}\n"),
    case("log-scale", SLOPE, "@      slope: {bounds: [-1, 2], scale: log10}\n"),
    case(
        "decision",
        VARIABLE,
        "@  intention.h:\n    concept: intends h\n" + VARIABLE,
        name="intention-without-rule",
    ),
    case("decision", ACTIONS, "  actions: {}\n", expect="  action.g:", name="action-unselected"),
    case(
        "decision",
        ACTIONS,
        "  actions: {}\n",
        W,
        expect="    intention.g:\n      terms",
        name="intention-without-action",
    ),
    case(
        "decision",
        "    intention.g:\n      terms",
        "@    goal.g:\n      terms",
        name="intention-id",
    ),
    case("unknown-id", TERMS, "@      terms: {goal.nothing: 1}\n", name="intention-term"),
    case("unknown-id", ACTIONS, ACTIONS + "@    action.h: intention.h\n", name="action-intention"),
    case(
        "control",
        ACTIONS,
        ACTIONS + "control:\n  candidates:\n@    belief.x: [0, 1]\n",
        name="candidate-not-input",
    ),
    case(
        "control",
        ACTIONS,
        ACTIONS + "control:\n  candidates:\n@    input.x: []\n",
        name="no-candidates",
    ),
    case(
        "control",
        ACTIONS,
        ACTIONS + "control:\n  constraints:\n@    - {action: action.no}\n",
        name="constraint",
    ),
    case(
        "unknown-id",
        ACTIONS,
        ACTIONS + "control:\n  objective:\n    terms:\n@      goal.nothing: 1\n",
        name="objective",
    ),
    case(
        "unknown-prior",
        ACTIONS,
        ACTIONS + "priors:\n@  goal.g <- emotion.x: {type: normal, parameters: [0, 1]}\n",
    ),
    case(
        "prior",
        ACTIONS,
        ACTIONS + "priors:\n@  goal.g <- emotion.e: {type: normal, parameters: [0, -1]}\n",
        name="spread",
    ),
    case(
        "prior",
        ACTIONS,
        ACTIONS + "priors:\n@  goal.*: {type: uniform, parameters: [0.2, 0.1]}\n",
        name="empty-uniform",
    ),
    case(
        "prior",
        ACTIONS,
        ACTIONS + "priors:\n@  goal.g <- emotion.e: {type: logNormal, parameters: [0, 1]}\n",
        name="log-of-negative",
    ),
    case(
        "prior",
        ACTIONS,
        ACTIONS + "priors:\n@  goal.g <- input.*: {type: normal, parameters: [0, 1]}\n",
        W,
        name="pattern-matches-nothing",
    ),
    case(
        "prior",
        ACTIONS,
        ACTIONS + "priors:\n@  pk.x <- rpk.x: {type: normal, parameters: [1, 1]}\n",
        W,
        name="fixed-only",
    ),
    case(
        "prior-outside-bounds",
        ACTIONS,
        ACTIONS + "priors:\n@  goal.g <- constant.c: {type: laplace, parameters: [0.7, 0.1]}\n",
    ),
    case(
        "prior-outside-bounds",
        ACTIONS,
        ACTIONS + "priors:\n@  '* : threshold': {type: uniform, parameters: [5, 6]}\n",
        name="uniform-outside",
    ),
    case("unused-variable", VARIABLE, "@  input.spare:\n    concept: unused\n" + VARIABLE, W),
    case("schema", "cognition:\n", "cognition:\n@  iterations_per_step: 0\n", name="value"),
    case("schema", INPUT_X, INPUT_X + "@    colour: blue\n", name="unknown-field"),
    case("schema", INPUT_X, "@  input.x:\n    units: s\n", name="missing-field"),
    case("schema", AFFINE, "@      family: cubic\n" + SLOPE, name="unknown-family"),
]


def _edit(old: str, new: str, expect: str) -> tuple[str, int]:
    assert TINY_MODEL.count(old) == 1, f"the edit must be unambiguous: {old!r}"
    text = TINY_MODEL.replace(old, new.replace("@", ""), 1)
    if expect:
        return text, line_of(text, expect)
    marker = TINY_MODEL.index(old) + new.index("@")
    return text, text[:marker].count("\n") + 1


def _problems(text: str) -> list[Problem]:
    return list(validate_document(parse_document(text, "tiny.yaml")).problems)


def reported(text: str, check: str, severity: Severity, line: int) -> Problem:
    """The first problem of `check` with `severity` on `line` (docs/errors.md shows it)."""
    problems = _problems(text)
    found = [
        p for p in problems if (p.check, p.severity, p.location.line) == (check, severity, line)
    ]
    assert found, "\n".join(p.as_text() for p in problems)
    return found[0]


@pytest.mark.parametrize(("check", "old", "new", "severity", "expect"), CASES)
def test_check_reports_its_name_and_line(
    check: str, old: str, new: str, severity: Severity, expect: str
) -> None:
    text, line = _edit(old, new, expect)
    problem = reported(text, check, severity, line)
    assert all(p.location.file == "tiny.yaml" and p.location.line >= 1 for p in _problems(text))
    assert on_page(problem.as_text()), STALE


def test_the_tiny_model_has_no_problem() -> None:
    assert _problems(TINY_MODEL) == []


def test_algebraic_loop_among_static_variables() -> None:
    text = TINY_MODEL.replace(PK_X, PK_X + "  bias.b:\n    concept: a bias\n").replace(
        LINKS, LINKS + "    pk.x <- bias.b: 1\n    bias.b <- pk.x: 1\n"
    )
    [loop] = [p for p in _problems(text) if p.check == "algebraic-loop"]
    assert "pk.x" in loop.message and "bias.b" in loop.message
    assert loop.location.line in {line_of(text, "pk.x <- bias.b"), line_of(text, "bias.b <- pk.x")}


def test_a_loop_through_a_state_is_fine() -> None:
    text = TINY_MODEL.replace(LINKS, LINKS + "    emotion.e <- goal.g: 0.1\n")
    assert _problems(text) == []


def test_a_model_without_variables() -> None:
    text = "mmm: 1\nmodel: {name: empty}\nvariables: {}\n"
    [problem] = _problems(text)
    assert (problem.check, problem.severity, problem.location.line) == ("no-variables", E, 3)


def test_every_check_of_checks_py_has_a_case(repo_root: Path) -> None:
    source = Path(checks.__file__).read_text(encoding="utf-8")
    names = set(re.findall(r'ctx\.problem\(\s*"([a-z-]+)"', source)) | {"duplicate-id"}
    covered = {str(getattr(p, "values")[0]) for p in CASES} | {"algebraic-loop", "no-variables"}  # noqa: B009
    assert names - covered == set()


def test_problems_of_both_stages_are_reported_together() -> None:
    text = TINY_MODEL.replace(INPUT_X, INPUT_X + "    colour: blue\n").replace(
        LINKS, LINKS + "    goal.g <- emotion.nothing: 0.1\n"
    )
    checks_found = [p.check for p in _problems(text)]
    # Schema problems first, then semantic ones, each in line order.
    assert checks_found == ["schema", "unknown-id"]


def test_a_set_aside_element_is_not_reported_twice() -> None:
    # input.x breaks the schema; the reasoning term that reads it must not add unknown-id.
    text = TINY_MODEL.replace(INPUT_X, "  input.x:\n    units: s\n")
    assert [p.check for p in _problems(text)] == ["schema"]


def test_an_integer_key_is_set_aside_too() -> None:
    text = TINY_MODEL.replace(VARIABLE, "  7:\n    concept: a number\n" + VARIABLE)
    problems = _problems(text)
    assert [p.check for p in problems] == ["schema"]
    assert problems[0].location.line == line_of(text, "  7:")


@pytest.mark.parametrize("key", ["1.5", "null", "true", "2001-01-01"])
@pytest.mark.parametrize("where", ["top", "linkages"])
def test_keys_that_yaml_reads_as_other_scalars(key: str, where: str) -> None:
    entry = f"{key}: 1\n"
    if where == "top":
        text = TINY_MODEL + entry
    else:
        text = TINY_MODEL.replace(LINKS, LINKS + "    " + entry)
    problems = _problems(text)
    assert [p.check for p in problems] == ["schema"]
    assert "is not a string" in problems[0].message
    assert problems[0].location.line == line_of(text, entry)


def test_the_source_of_a_set_aside_link_is_not_reported_unused() -> None:
    text = TINY_MODEL.replace(SLOPE, "      slope: {bounds: [0, 2], intial: 1}\n")
    assert [p.check for p in _problems(text)] == ["schema"]
