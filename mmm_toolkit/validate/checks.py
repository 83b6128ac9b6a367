"""Stage 2 of validation: semantic checks on a schema-valid spec and its path diagram.

Each check is a function from the context to problems; CHECKS lists them in report order.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from functools import cache
from itertools import pairwise
from typing import cast

import networkx as nx
import numpy as np

from mmm_toolkit.environment.checks import environment_problems
from mmm_toolkit.errors import Problem, Severity, suggestion
from mmm_toolkit.graph import STATIC_KINDS, build_diagram
from mmm_toolkit.plugins import CHECKS_GROUP, loaded
from mmm_toolkit.priors import ParameterPrior
from mmm_toolkit.spec.loader import Document, NodePath
from mmm_toolkit.spec.model import (
    NAME_PATTERN,
    STATE_KINDS,
    Access,
    ExponentialTerm,
    Kind,
    ModelSpec,
    Normalization,
    ParameterBase,
    Scale,
    Schedule,
    VariableType,
)
from mmm_toolkit.spec.parameters import ParameterInfo, parameter_table
from mmm_toolkit.spec.priors import (
    FORM_OF_TYPE,
    LOG,
    UNIFORM,
    Prior,
    is_pattern,
    matches,
)
from mmm_toolkit.spec.resolved import kind_of, piece_labels, resolve
from mmm_toolkit.spec.variants import LINK, split_link

_NAME = re.compile(f"^{NAME_PATTERN}$")

#: Which kinds may feed a cognitive linkage into each target kind (the module order).
LINKAGE_SOURCES: dict[Kind, frozenset[Kind]] = {
    Kind.PK: frozenset({Kind.RPK, Kind.BIAS}),
    Kind.BIAS: frozenset({Kind.EMOTION, Kind.GOAL, Kind.BELIEF, Kind.PK, Kind.BIAS, Kind.CONSTANT}),
    Kind.BELIEF: frozenset({Kind.PK, Kind.BELIEF, Kind.GOAL, Kind.EMOTION, Kind.CONSTANT}),
    Kind.GOAL: frozenset({Kind.BELIEF, Kind.GOAL, Kind.EMOTION, Kind.CONSTANT}),
    Kind.EMOTION: frozenset({Kind.BELIEF, Kind.GOAL, Kind.EMOTION, Kind.CONSTANT}),
}


def _a(kind: Kind) -> str:
    article = "an" if kind.value[0] in "aeiou" else "a"
    return f"{article} {kind.value}"


@dataclass
class Context:
    spec: ModelSpec
    document: Document
    graph: nx.DiGraph
    invalid_ids: set[str]
    with_variants: bool = False  # the spec is the base with variants applied

    def problem(
        self,
        check: str,
        path: NodePath,
        message: str,
        fix: str = "",
        severity: Severity = Severity.ERROR,
    ) -> Problem:
        return Problem(severity, check, self.document.locate(path), message, fix, path)

    def declared(self, variable_id: str) -> bool:
        return variable_id in self.spec.variables

    def did_you_mean(self, variable_id: str) -> str:
        """' (did you mean ...?)' with the closest declared ids, or nothing."""
        return suggestion(variable_id, self.spec.variables)

    def unknown(self, variable_id: str) -> bool:
        """Not declared, and not merely set aside by the schema stage (already reported)."""
        return not self.declared(variable_id) and variable_id not in self.invalid_ids


Check = Callable[[Context], Iterator[Problem]]


def check_duplicate_keys(ctx: Context) -> Iterator[Problem]:
    for path, location in ctx.document.duplicate_keys:
        yield Problem(
            Severity.ERROR,
            "duplicate-id",
            location,
            f"'{path[-1]}' is given twice in the same mapping; the second one is ignored",
            "remove or rename one of them",
            path,
        )


def check_link_spelling(ctx: Context) -> Iterator[Problem]:
    """One spelling per link: `a <- b` and `a  <-  b` are the same weight, written twice."""
    collections: tuple[tuple[str, str, Iterable[str], str], ...] = (
        ("perception", "reasoning", ctx.spec.perception.reasoning, "reasoning term"),
        ("cognition", "linkages", ctx.spec.cognition.linkages, "linkage"),
    )
    for module, section, keys, what in collections:
        first: dict[str, str] = {}
        for key in keys:
            link = split_link(key)
            if link is None:
                continue  # check_reasoning and check_linkages report the malformed key
            canonical = f"{link[0]}{LINK}{link[1]}"
            path = (module, section, key)
            if canonical in first:
                yield ctx.problem(
                    "duplicate-id",
                    path,
                    f"the {what} '{key}' is '{first[canonical]}' again, written with other "
                    "spacing: the same weight twice",
                    f"remove one of the two '{canonical}'",
                )
                continue
            first[canonical] = key
            if key != canonical:
                yield ctx.problem(
                    "link-id",
                    path,
                    f"the {what} '{key}' is not written as its parameter id",
                    f"write it '{canonical}' (one space either side of '<-')",
                )


def check_variables_declared(ctx: Context) -> Iterator[Problem]:
    if not ctx.spec.variables:
        yield ctx.problem(
            "no-variables",
            ("variables",),
            "the model declares no variables",
            "declare them under 'variables:', e.g. 'input.x: {concept: what x means}'",
        )


def check_variable_ids(ctx: Context) -> Iterator[Problem]:
    kinds = ", ".join(k.value for k in Kind)
    for variable_id in ctx.spec.variables:
        _, dot, name = variable_id.partition(".")
        path = ("variables", variable_id)
        if kind_of(variable_id) is None or not dot:
            yield ctx.problem(
                "variable-id",
                path,
                f"'{variable_id}' does not start with a known kind",
                f"name it <kind>.<name> with kind one of: {kinds}",
            )
        elif not _NAME.match(name):
            yield ctx.problem(
                "variable-id",
                path,
                f"'{variable_id}': the name part '{name}' is not lower_snake_case",
                "use lower-case letters, digits and underscores, starting with a letter",
            )


def check_kind_fields(ctx: Context) -> Iterator[Problem]:
    for variable_id, variable in ctx.spec.variables.items():
        kind = kind_of(variable_id)
        path = ("variables", variable_id)
        if kind is None:
            continue
        if variable.measured and kind not in STATE_KINDS:
            yield ctx.problem(
                "measured-not-state",
                (*path, "measured"),
                f"'{variable_id}' is marked measured, but only beliefs, goals and emotions "
                "are states that a questionnaire can measure",
                "remove 'measured', or measure a belief, goal or emotion instead",
            )
        if variable.measured and variable.question is None and kind in STATE_KINDS:
            yield ctx.problem(
                "question-missing",
                (*path, "measured"),
                f"'{variable_id}' is measured but has no question to ask",
                "add 'question: {text: \"How ...?\", scale: [0, 10]}' or remove 'measured'",
            )
        if variable.question is not None and not variable.measured:
            yield ctx.problem(
                "question-unmeasured",
                (*path, "question"),
                f"'{variable_id}' has a question but is not marked measured",
                "add 'measured: true' or remove the question",
                Severity.WARNING,
            )
        if kind is not Kind.INPUT:
            for name, default in (
                ("access", Access.PERFECT),
                ("captured_by", None),
                ("normalize", Normalization.NONE),
                ("recorded_only", False),
            ):
                if getattr(variable, name) != default:
                    yield ctx.problem(
                        "kind-field",
                        (*path, name),
                        f"'{name}' applies to inputs only, not to the {kind.value} '{variable_id}'",
                        f"remove '{name}'",
                    )
        if kind is Kind.CONSTANT and variable.value is None:
            yield ctx.problem(
                "constant-value",
                path,
                f"constant '{variable_id}' has no value",
                "add 'value:' (the authors' constants have value 1)",
            )
        if kind is not Kind.CONSTANT and variable.value is not None:
            yield ctx.problem(
                "kind-field",
                (*path, "value"),
                f"'value' applies to constants only, not to '{variable_id}'",
                "use 'initial' for the initial value of a state",
            )


def check_teacher_forcing(ctx: Context) -> Iterator[Problem]:
    """A hidden state's reset rule: a constant or a mapping of a declared input."""
    for variable_id, variable in ctx.spec.variables.items():
        rule = variable.teacher_forcing
        if rule is None:
            continue
        path: NodePath = ("variables", variable_id, "teacher_forcing")
        if kind_of(variable_id) not in STATE_KINDS or variable.measured:
            yield ctx.problem(
                "teacher-forcing",
                path,
                f"'{variable_id}' is not a hidden state, so nothing resets it from a rule",
                "remove 'teacher_forcing' (measured states are reset to their answers)",
            )
            continue
        if (rule.value is None) == (rule.input is None):
            yield ctx.problem(
                "teacher-forcing",
                path,
                f"the reset rule of '{variable_id}' needs exactly one of 'value' and 'input'",
                "give 'value: <number>' or 'input: input.<name>' with its mapping",
            )
            continue
        if rule.input is not None:
            yield from _teacher_forcing_input(ctx, path, rule.input, rule.if_true, rule.if_false)


def check_action_observation(ctx: Context) -> Iterator[Problem]:
    """An action's observation rule: a record kind or a declared boolean input."""
    for variable_id, variable in ctx.spec.variables.items():
        rule = variable.observed
        if rule is None:
            continue
        path: NodePath = ("variables", variable_id, "observed")
        if kind_of(variable_id) is not Kind.ACTION:
            yield ctx.problem(
                "action-observation",
                path,
                f"'observed' applies to actions only, not to '{variable_id}'",
                "remove 'observed'",
            )
        elif (rule.record is None) == (rule.input is None):
            yield ctx.problem(
                "action-observation",
                path,
                f"how '{variable_id}' is observed needs exactly one of 'record' and 'input'",
                "give 'record: quit' (or help), or 'input: input.<a boolean input>'",
            )
        elif rule.input is not None:
            source = ctx.spec.variables.get(rule.input)
            if source is None or source.type is not VariableType.BOOLEAN:
                yield ctx.problem(
                    "action-observation",
                    (*path, "input"),
                    f"'{rule.input}' is not a declared boolean input{ctx.did_you_mean(rule.input)}",
                    "name a boolean input that records the action",
                )


def _teacher_forcing_input(
    ctx: Context, path: NodePath, input_id: str, if_true: float | None, if_false: float | None
) -> Iterator[Problem]:
    source = ctx.spec.variables.get(input_id)
    if source is None or kind_of(input_id) is not Kind.INPUT:
        if not ctx.declared(input_id) and input_id in ctx.invalid_ids:
            return
        yield ctx.problem(
            "unknown-id",
            (*path, "input"),
            f"the reset rule reads '{input_id}', which is not a declared input",
            f"name an input id{ctx.did_you_mean(input_id)}",
        )
        return
    boolean = source.type is VariableType.BOOLEAN
    if boolean and (if_true is None or if_false is None):
        yield ctx.problem(
            "teacher-forcing",
            path,
            f"'{input_id}' is boolean: the reset rule needs 'if_true' and 'if_false'",
            "add 'if_true: <number>' and 'if_false: <number>'",
        )
    if not boolean and (if_true is not None or if_false is not None):
        yield ctx.problem(
            "teacher-forcing",
            path,
            f"'{input_id}' is not boolean: 'if_true'/'if_false' do not apply",
            "map a numeric input with 'scale' and 'offset'",
        )


def check_ranges(ctx: Context) -> Iterator[Problem]:
    for variable_id, variable in ctx.spec.variables.items():
        path = ("variables", variable_id)
        if variable.range is not None:
            low, high = variable.range
            if low is not None and high is not None and low > high:
                yield ctx.problem(
                    "range",
                    (*path, "range"),
                    f"the range of '{variable_id}' runs from {low} down to {high}",
                    "write the range as [low, high]",
                )
            elif variable.initial is not None and not _inside(variable.initial, low, high):
                yield ctx.problem(
                    "initial-outside-range",
                    (*path, "initial"),
                    f"the initial value {variable.initial} of '{variable_id}' lies outside its "
                    f"range [{low}, {high}]",
                    "change the initial value or widen the range",
                )
        if variable.question is not None:
            low_answer, high_answer = variable.question.scale
            if low_answer >= high_answer:
                yield ctx.problem(
                    "answer-scale",
                    (*path, "question", "scale"),
                    f"the answer scale of '{variable_id}' must run from a lower to a higher answer",
                    "write the scale as [lowest, highest], e.g. [0, 10]",
                )


def _inside(value: float, low: float | None, high: float | None) -> bool:
    return (low is None or value >= low) and (high is None or value <= high)


def check_access(ctx: Context) -> Iterator[Problem]:
    for variable_id, variable in ctx.spec.variables.items():
        flag = variable.captured_by
        if flag is None:
            continue
        path = ("variables", variable_id, "captured_by")
        if variable.access is not Access.KEEP_LAST:
            yield ctx.problem(
                "access",
                path,
                f"'captured_by' of '{variable_id}' only applies with access: keep_last",
                "set 'access: keep_last' or remove 'captured_by'",
            )
        flag_variable = ctx.spec.variables.get(flag)
        if flag_variable is None:
            if ctx.unknown(flag):
                yield ctx.problem(
                    "unknown-id",
                    path,
                    f"'{flag}' is not a declared variable",
                    f"declare it as a boolean input{ctx.did_you_mean(flag)}",
                )
        elif kind_of(flag) is not Kind.INPUT or flag_variable.type is not VariableType.BOOLEAN:
            yield ctx.problem(
                "access",
                path,
                f"'{flag}' must be a boolean input to flag when '{variable_id}' is captured",
                "point 'captured_by' to a boolean input",
            )


def _link_ends(
    ctx: Context, key: str, path: NodePath, what: str
) -> Iterator[Problem | tuple[str, str]]:
    """Yield problems for a malformed or dangling `target <- source`, else the pair itself."""
    link = split_link(key)
    if link is None:
        yield ctx.problem(
            "link-id",
            path,
            f"'{key}' is not of the form '<target> <- <source>'",
            f"key each {what} as '<target> <- <source>'",
        )
        return
    dangling = False
    for end, role in ((link[0], "target"), (link[1], "source")):
        if ctx.unknown(end):
            dangling = True
            yield ctx.problem(
                "unknown-id",
                path,
                f"the {role} '{end}' of {what} '{key}' is not a declared variable",
                f"declare '{end}' under variables, or correct the id{ctx.did_you_mean(end)}",
            )
    if not dangling:
        yield link


def check_reasoning(ctx: Context) -> Iterator[Problem]:
    for key, term in ctx.spec.perception.reasoning.items():
        path = ("perception", "reasoning", key)
        for item in _link_ends(ctx, key, path, "reasoning term"):
            if isinstance(item, Problem):
                yield item
                continue
            target, source = item
            if kind_of(target) is not Kind.RPK or kind_of(source) is not Kind.INPUT:
                yield ctx.problem(
                    "module-order",
                    path,
                    f"rational reasoning maps an input to rationally perceived knowledge, "
                    f"not '{source}' to '{target}'",
                    "key it as 'rpk.<name> <- input.<name>'",
                )
                continue
            source_var = ctx.spec.variables.get(source)
            if source_var is not None and source_var.recorded_only:
                yield ctx.problem(
                    "recorded-only-used",
                    path,
                    f"'{source}' is marked recorded_only but rational reasoning uses it",
                    "remove 'recorded_only' from the input",
                    Severity.WARNING,
                )
            is_bool = source_var is not None and source_var.type is VariableType.BOOLEAN
            if term.family == "boolean" and source_var is not None and not is_bool:
                yield ctx.problem(
                    "family",
                    (*path, "family"),
                    f"the boolean family needs a boolean input; '{source}' is "
                    f"{source_var.type.value}",
                    "declare the input 'type: boolean' or use the affine family",
                )


def check_linkages(ctx: Context) -> Iterator[Problem]:
    for key, linkage in ctx.spec.cognition.linkages.items():
        path = ("cognition", "linkages", key)
        for item in _link_ends(ctx, key, path, "linkage"):
            if isinstance(item, Problem):
                yield item
                continue
            yield from _module_order(ctx, key, path, *item)
            if linkage.schedule is not None:
                yield from _schedule(ctx, key, path, linkage.schedule, set(linkage.pieces or {}))
            elif linkage.pieces:
                yield ctx.problem(
                    "schedule",
                    (*path, "pieces"),
                    f"'{key}' has pieces but no schedule",
                    "add 'schedule:' or remove 'pieces'",
                )


def _module_order(
    ctx: Context, key: str, path: NodePath, target: str, source: str
) -> Iterator[Problem]:
    target_kind, source_kind = kind_of(target), kind_of(source)
    if target_kind is None or source_kind is None:
        return
    if target == source:
        yield ctx.problem(
            "self-linkage",
            path,
            f"'{key}' links a variable to itself",
            "give its memory as a self weight under cognition.self_weights",
        )
        return
    allowed = LINKAGE_SOURCES.get(target_kind)
    if allowed is None:
        fix = {
            Kind.RPK: "rational reasoning goes under perception.reasoning",
            Kind.INTENTION: "intentions are declared under decision.intentions",
            Kind.ACTION: "actions are declared under decision.actions",
        }.get(target_kind, f"a {target_kind.value} cannot be the target of a linkage")
        yield ctx.problem(
            "module-order",
            path,
            f"'{key}': no cognitive linkage may run into the {target_kind.value} '{target}'",
            fix,
        )
    elif source_kind not in allowed:
        names = ", ".join(sorted(k.value for k in allowed))
        yield ctx.problem(
            "module-order",
            path,
            f"'{key}' runs against the module order: {_a(source_kind)} cannot influence "
            f"{_a(target_kind)} directly",
            f"the sources of a {target_kind.value} may be: {names}",
        )


def _schedule(
    ctx: Context, key: str, path: NodePath, schedule: Schedule, pieces: set[str]
) -> Iterator[Problem]:
    for side in ("source", "target"):
        breakpoints: list[float] = getattr(schedule, f"{side}_breakpoints")
        labels: list[str] | None = getattr(schedule, f"{side}_labels")
        where = (*path, "schedule", f"{side}_breakpoints")
        if any(a >= b for a, b in pairwise(breakpoints)):
            yield ctx.problem(
                "breakpoints",
                where,
                f"the {side} breakpoints of '{key}' are not strictly increasing: {breakpoints}",
                "sort them and remove repeated values: each piece must be a non-empty interval",
            )
        if labels is not None and len(labels) != len(breakpoints) + 1:
            yield ctx.problem(
                "breakpoints",
                (*path, "schedule", f"{side}_labels"),
                f"'{key}' has {len(breakpoints)} {side} breakpoints, so "
                f"{len(breakpoints) + 1} pieces, but {len(labels)} labels",
                "give one label per piece",
            )
    if not schedule.source_breakpoints and not schedule.target_breakpoints:
        yield ctx.problem(
            "breakpoints",
            (*path, "schedule"),
            f"the schedule of '{key}' has no breakpoints, so a single piece",
            "add breakpoints, or drop 'schedule' for a scalar weight",
        )
    all_labels = set(piece_labels(schedule))
    for label in sorted(pieces - all_labels):
        yield ctx.problem(
            "schedule",
            (*path, "pieces", label),
            f"'{key}' has no piece '{label}'",
            f"the pieces are: {', '.join(sorted(all_labels))}",
        )


def check_algebraic_loops(ctx: Context) -> Iterator[Problem]:
    static = [n for n, data in ctx.graph.nodes(data=True) if data["kind"] in STATIC_KINDS]
    sub = ctx.graph.subgraph(static)
    for cycle in nx.simple_cycles(sub):
        key = ctx.graph.edges[cycle[-1], cycle[0]].get("key", "")
        path = ("cognition", "linkages", key)
        chain = " -> ".join([*cycle, cycle[0]])
        yield ctx.problem(
            "algebraic-loop",
            path,
            f"algebraic loop among static variables: {chain}",
            "static variables have no memory; break the loop or route it through a state",
        )


def check_parameters(ctx: Context) -> Iterator[Problem]:
    for info in parameter_table(ctx.spec):
        if not info.estimate:
            continue
        if not math.isfinite(info.lower) or not math.isfinite(info.upper):
            yield ctx.problem(
                "missing-bounds",
                info.path,
                f"the estimated parameter '{info.id}' has no bounds",
                _bounds_fix(info.path),
            )
        elif info.lower >= info.upper:
            yield ctx.problem(
                "bounds",
                info.path,
                f"the bounds of '{info.id}' are empty: [{info.lower}, {info.upper}]",
                "write bounds as [low, high] with low < high",
            )
        elif not info.lower <= info.initial <= info.upper:
            yield ctx.problem(
                "initial-outside-bounds",
                info.path,
                f"the initial value {info.initial} of '{info.id}' lies outside its bounds "
                f"[{info.lower}, {info.upper}]",
                "move the initial value inside the bounds, or widen the bounds",
            )
        elif info.scale is Scale.LOG10 and info.lower <= 0:
            yield ctx.problem(
                "log-scale",
                info.path,
                f"'{info.id}' is searched on log10 scale, so its bounds must be positive",
                "use a positive lower bound, or scale: lin",
            )


def _bounds_fix(path: NodePath) -> str:
    """Where bounds go: on the parameter itself; for a linkage weight, also by target kind."""
    here = f"add 'bounds: [low, high]' to '{path[-1]}'"
    if path[:2] == ("cognition", "linkages"):
        return here + ", or default bounds for its target kind under cognition.default_bounds"
    return here + " (cognition.default_bounds serves linkage weights only)"


def check_self_weights(ctx: Context) -> Iterator[Problem]:
    state_kinds = {k.value for k in STATE_KINDS}
    for key, weight in ctx.spec.cognition.self_weights.items():
        path = ("cognition", "self_weights", key)
        is_state = kind_of(key) in STATE_KINDS and ctx.declared(key)
        if key not in state_kinds and not is_state:
            if ctx.unknown(key) or kind_of(key) in STATE_KINDS:
                yield ctx.problem(
                    "self-weight",
                    path,
                    f"'{key}' is neither a state kind nor a declared belief, goal or emotion",
                    "key self weights by belief, goal, emotion or by a state's id",
                )
            else:
                yield ctx.problem(
                    "self-weight",
                    path,
                    f"'{key}' has no memory, so it cannot have a self weight",
                    "self weights apply to beliefs, goals and emotions only",
                )
            continue
        yield from _self_weight_size(ctx, key, weight, path)


def _self_weight_size(
    ctx: Context, key: str, weight: ParameterBase, path: NodePath
) -> Iterator[Problem]:
    largest = max(abs(b) for b in weight.bounds) if weight.bounds else abs(weight.initial or 0.0)
    if largest >= 1:
        yield ctx.problem(
            "self-weight",
            path,
            f"the self weight of '{key}' can reach {largest}: with |w_ii| >= 1 the state "
            "does not forget and the model can become unstable",
            "keep self weights below 1 in absolute value",
            Severity.WARNING,
        )


def check_decision(ctx: Context) -> Iterator[Problem]:
    decision = ctx.spec.decision
    for intention_id, intention in decision.intentions.items():
        path = ("decision", "intentions", intention_id)
        yield from _declared_as(ctx, intention_id, Kind.INTENTION, path)
        for state_id in intention.terms:
            where = (*path, "terms", state_id)
            if ctx.unknown(state_id):
                yield ctx.problem(
                    "unknown-id",
                    where,
                    f"'{state_id}' is not a declared variable",
                    f"declare it or correct the id{ctx.did_you_mean(state_id)}",
                )
            elif ctx.declared(state_id) and kind_of(state_id) not in (Kind.BELIEF, Kind.GOAL):
                yield ctx.problem(
                    "module-order",
                    where,
                    f"intention '{intention_id}' reads '{state_id}'; intentions are formed "
                    "from beliefs and goals only",
                    "reach it through a goal or belief",
                )
    carried = set(decision.actions.values())
    for action_id, intention_id in decision.actions.items():
        path = ("decision", "actions", action_id)
        yield from _declared_as(ctx, action_id, Kind.ACTION, path)
        if intention_id not in decision.intentions and intention_id not in ctx.invalid_ids:
            yield ctx.problem(
                "unknown-id",
                path,
                f"action '{action_id}' carries out '{intention_id}', which is not an intention "
                "under decision.intentions",
                "declare the intention or correct the id",
            )
    for variable_id in ctx.spec.variables:
        kind = kind_of(variable_id)
        if kind is Kind.INTENTION and variable_id not in decision.intentions:
            yield ctx.problem(
                "decision",
                ("variables", variable_id),
                f"intention '{variable_id}' is declared but has no rule under decision.intentions",
                "add its terms, comparison and threshold",
            )
        elif kind is Kind.INTENTION and variable_id not in carried:
            yield ctx.problem(
                "decision",
                ("decision", "intentions", variable_id),
                f"intention '{variable_id}' is carried out by no action",
                "map an action to it under decision.actions",
                Severity.WARNING,
            )
        if kind is Kind.ACTION and variable_id not in decision.actions:
            yield ctx.problem(
                "decision",
                ("variables", variable_id),
                f"action '{variable_id}' is declared but no intention selects it",
                "map it to an intention under decision.actions",
            )


def _declared_as(ctx: Context, element_id: str, kind: Kind, path: NodePath) -> Iterator[Problem]:
    if kind_of(element_id) is not kind:
        yield ctx.problem(
            "decision",
            path,
            f"'{element_id}' is listed as {kind.value} but its id is not '{kind.value}.<name>'",
            f"rename it '{kind.value}.<name>'",
        )
    elif ctx.unknown(element_id):
        yield ctx.problem(
            "unknown-id",
            path,
            f"'{element_id}' is not declared under variables",
            "declare it with its concept",
        )


def check_control(ctx: Context) -> Iterator[Problem]:
    control = ctx.spec.control
    path: NodePath
    for input_id, values in control.candidates.items():
        path = ("control", "candidates", input_id)
        if kind_of(input_id) is not Kind.INPUT or ctx.unknown(input_id):
            yield ctx.problem(
                "control",
                path,
                f"'{input_id}' is not a declared input, so the robot cannot choose it",
                "candidates are keyed by input ids",
            )
        if not values:
            yield ctx.problem("control", path, f"'{input_id}' has no candidate values", "")
    for variable_id in control.objective.terms:
        if ctx.unknown(variable_id):
            path = ("control", "objective", "terms", variable_id)
            yield ctx.problem(
                "unknown-id",
                path,
                f"the objective uses the unknown '{variable_id}'",
                f"correct the id{ctx.did_you_mean(variable_id)}",
            )
    yield from _check_control_inputs(ctx)
    for index, constraint in enumerate(control.constraints):
        if constraint.action not in ctx.spec.decision.actions:
            path = ("control", "constraints", index, "action")
            yield ctx.problem(
                "control",
                path,
                f"the constraint names '{constraint.action}', which is not an action",
                "name an action under decision.actions",
            )


def _check_control_inputs(ctx: Context) -> Iterator[Problem]:
    """The episode's inputs are candidates; predicted inputs are inputs; resets hit states."""
    control = ctx.spec.control
    choices: list[tuple[tuple[str, ...], str]] = [
        (("episode", k), v) for k, v in control.episode.model_dump().items() if v
    ]
    for stage in ("start", "end"):
        regression = getattr(control.prediction, stage).regression
        if regression is not None:
            choices.append((("prediction", stage, "regression", "regressor"), regression.regressor))
    for where, input_id in choices:
        if input_id not in control.candidates:
            yield ctx.problem(
                "control",
                ("control", *where),
                f"'{input_id}' is not one of the control candidates",
                "name an input listed under control.candidates",
            )
    for stage in ("start", "end"):
        point = getattr(control.prediction, stage)
        named = [*point.values, *(point.regression.inputs if point.regression else [])]
        for input_id in named:
            if kind_of(input_id) is not Kind.INPUT or ctx.unknown(input_id):
                yield ctx.problem(
                    "control",
                    ("control", "prediction", stage),
                    f"'{input_id}' is not a declared input",
                    f"predict inputs only{ctx.did_you_mean(input_id)}",
                )
    for state_id in control.resets.hidden:
        if kind_of(state_id) not in STATE_KINDS or ctx.unknown(state_id):
            yield ctx.problem(
                "control",
                ("control", "resets", "hidden", state_id),
                f"'{state_id}' is not a declared state",
                "name a belief, goal or emotion",
            )


def check_unused(ctx: Context) -> Iterator[Problem]:
    # A link set aside by the schema stage is already reported; its source is not unused.
    set_aside = {end for key in ctx.invalid_ids for end in split_link(key) or ()}
    # Nor is the source of a link into a variable set aside (the link left the diagram).
    links = [*ctx.spec.perception.reasoning, *ctx.spec.cognition.linkages]
    for target, source in filter(None, map(split_link, links)):
        if target in ctx.invalid_ids:
            set_aside.add(source)
    for node, data in ctx.graph.nodes(data=True):
        kind: Kind = data["kind"]
        if kind is Kind.ACTION or ctx.graph.out_degree(node) > 0 or node in set_aside:
            continue
        if kind is Kind.INPUT and ctx.spec.variables[node].recorded_only:
            continue
        if kind in STATE_KINDS and data["measured"]:
            continue
        yield ctx.problem(
            "unused-variable",
            ("variables", node),
            f"'{node}' influences nothing in the model",
            "link it to the model, mark an input 'recorded_only: true', or remove it",
            Severity.WARNING,
        )


def check_reasoning_fields(ctx: Context) -> Iterator[Problem]:
    """Rational reasoning terms whose decay could make the exponential grow."""
    for key, term in ctx.spec.perception.reasoning.items():
        if not isinstance(term, ExponentialTerm):
            continue
        decay = term.decay
        low = decay.bounds[0] if decay.estimate and decay.bounds else decay.initial
        if low is not None and low < 0:
            yield ctx.problem(
                "decay",
                ("perception", "reasoning", key, "decay"),
                f"the decay of '{key}' can be negative, so the term grows without bound",
                "keep decay positive (e.g. bounds [0.1, 10], scale log10)",
                Severity.WARNING,
            )


def check_priors(ctx: Context) -> Iterator[Problem]:
    """Prior keys that name parameters, valid distribution parameters, support in bounds."""
    resolved = resolve(ctx.spec)
    table = parameter_table(ctx.spec)
    elements = [p.key.element for p in resolved.parameters()]
    priors = ctx.spec.priors
    for key, prior in priors.items():
        path: NodePath = ("priors", key)
        covered = [
            (info, element)
            for info, element in zip(table, elements, strict=True)
            if matches(key, info.id, element)
        ]
        if not covered:
            yield from _no_parameter(ctx, key, table, path)
            continue
        spread = _bad_spread(prior)
        if spread:
            yield ctx.problem("prior", path, f"the prior '{key}' {spread[0]}", spread[1])
            continue
        # The estimated parameters that take this very prior (not a more specific key's).
        taken = [info for info, _ in covered if info.prior is prior]
        if not taken and not is_pattern(key):
            yield ctx.problem(
                "prior",
                path,
                f"'{key}' names only fixed parameters, so its prior is never used",
                "remove the prior, or estimate the parameter",
                Severity.WARNING,
            )
        for info in taken:
            yield from _prior_support(ctx, key, prior, info, path)


def _no_parameter(
    ctx: Context, key: str, table: list[ParameterInfo], path: NodePath
) -> Iterator[Problem]:
    # A variant may remove or reshape parameters that the base model's priors name.
    if ctx.with_variants:
        return
    if is_pattern(key):
        yield ctx.problem(
            "prior",
            path,
            f"the prior pattern '{key}' matches no parameter",
            "correct the pattern (`*` stands for any text; see `mmm params`)",
            Severity.WARNING,
        )
        return
    yield ctx.problem(
        "unknown-prior",
        path,
        f"the prior '{key}' names no parameter of the model"
        + suggestion(key, [info.id for info in table]),
        "key priors by a parameter id as `mmm params` lists them, a linkage or reasoning "
        "term's key, or a pattern with `*`",
    )


def _bad_spread(prior: Prior) -> tuple[str, str] | None:
    """What is wrong with the prior's two parameters, and the fix; None when they are fine."""
    first, second = prior.parameters
    if FORM_OF_TYPE[prior.type][0] == UNIFORM:
        if first < second:
            return None
        return f"is {prior.type.value} on an empty interval [{first}, {second}]", (
            "give parameters [low, high] with low < high"
        )
    if second > 0:
        return None
    return f"has a {prior.type.value} spread {second} that is not positive", (
        "give parameters [location, spread] with spread > 0"
    )


def _prior_support(
    ctx: Context, key: str, prior: Prior, info: ParameterInfo, path: NodePath
) -> Iterator[Problem]:
    bounds = f"[{info.lower}, {info.upper}]"
    family, scale_of_prior = FORM_OF_TYPE[prior.type]
    # ln 0 is -inf: the penalty of a log type needs a positive lower bound, not just >= 0.
    if scale_of_prior == LOG and info.lower <= 0:
        yield ctx.problem(
            "prior",
            path,
            f"the prior of '{info.id}' is {prior.type.value}, a distribution of positive "
            f"values, but the bounds are {bounds}",
            "use a normal or laplace prior, or bounds above 0",
        )
        return
    distribution = ParameterPrior.of(replace(info, prior=prior))
    assert distribution is not None
    low, high = distribution.to_y(np.array([info.lower, info.upper])).tolist()
    first, second = prior.parameters
    uniform = family == UNIFORM
    outside = (second <= low or first >= high) if uniform else not low <= first <= high
    if outside:
        what = f"[{first}, {second}]" if uniform else f"location {first}"
        scale = " (of ln x)" if scale_of_prior == LOG else ""
        yield ctx.problem(
            "prior-outside-bounds",
            path,
            f"the prior of '{info.id}' has its {what}{scale} outside the bounds {bounds}",
            f"move the prior inside [{low:g}, {high:g}] on its scale, or widen the bounds",
        )


CHECKS: tuple[Check, ...] = (
    check_duplicate_keys,
    check_link_spelling,
    check_variables_declared,
    check_variable_ids,
    check_kind_fields,
    check_teacher_forcing,
    check_action_observation,
    check_ranges,
    check_access,
    check_reasoning,
    check_reasoning_fields,
    check_linkages,
    check_algebraic_loops,
    check_self_weights,
    check_parameters,
    check_decision,
    check_control,
    check_priors,
    check_unused,
)


def check_environment(ctx: Context) -> Iterator[Problem]:
    """The declared environment against the model (mmm_toolkit.environment.checks)."""
    yield from environment_problems(ctx.spec, ctx.document)


@cache
def plugin_checks() -> tuple[Check, ...]:
    """The checks plug-ins declare (entry points of mmm_toolkit.plugins.CHECKS_GROUP)."""
    return tuple(cast(Check, check) for check in loaded(CHECKS_GROUP))


def run_checks(
    spec: ModelSpec, document: Document, invalid_ids: set[str], with_variants: bool = False
) -> list[Problem]:
    ctx = Context(spec, document, build_diagram(spec), invalid_ids, with_variants)
    checks = (*CHECKS, check_environment, *plugin_checks())
    return [problem for check in checks for problem in check(ctx)]
