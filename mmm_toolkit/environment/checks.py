"""Semantic checks of a model's ``environment`` section, located in the model file.

The schema stage has checked the section's form; here its ids are checked against the model:
every input the model reads has a value, the expressions name what the environment knows,
the protocol's events and questionnaires name the model's actions and states, and the robots'
choices reach the participant.
"""

from __future__ import annotations

from collections.abc import Iterator

from mmm_toolkit.environment.spec import (
    DeclaredEnvironment,
    Distribution,
    Exp,
    Linear,
    variables_of,
)
from mmm_toolkit.errors import Problem, Severity, suggestion
from mmm_toolkit.protocol import DataPoints
from mmm_toolkit.spec.loader import Document, NodePath
from mmm_toolkit.spec.model import Kind, ModelSpec

_ROOT: NodePath = ("environment",)
_EPISODE: NodePath = (*_ROOT, "episode")
_PROTOCOL: NodePath = (*_ROOT, "protocol")
#: Kinds whose true values a performance model may read.
_STATE_KINDS = {Kind.RPK, Kind.PK, Kind.BIAS, Kind.BELIEF, Kind.GOAL, Kind.EMOTION, Kind.CONSTANT}


class _Checker:
    def __init__(self, spec: ModelSpec, document: Document, environment: DeclaredEnvironment):
        self.spec = spec
        self.document = document
        self.environment = environment

    def problem(
        self,
        check: str,
        path: NodePath,
        message: str,
        fix: str,
        severity: Severity = Severity.ERROR,
    ) -> Problem:
        location = self.document.locate(path)
        return Problem(severity, f"environment.{check}", location, message, fix, path)

    def kind(self, variable_id: str) -> str:
        variable = variable_id in self.spec.variables
        return variable_id.partition(".")[0] if variable else ""

    def inputs(self) -> Iterator[Problem]:
        """Every id the episode sets is a declared input; every declared input gets a value."""
        episode = self.environment.episode
        given: dict[str, NodePath] = {}
        named: list[tuple[NodePath, str]] = [
            ((*_EPISODE, role), i) for role, i in episode.special().items()
        ]
        named += [((*_EPISODE, "inputs", i), i) for i in episode.inputs]
        for path, input_id in named:
            if self.kind(input_id) != Kind.INPUT:
                yield self.problem(
                    "unknown-input",
                    path,
                    f"'{input_id}' is not an input of the model"
                    + suggestion(input_id, self.spec.variables),
                    "declare it under variables or use a declared input id",
                )
            elif input_id in given:
                yield self.problem(
                    "input-twice",
                    path,
                    f"'{input_id}' gets its value twice in the environment",
                    "give each input one role or one distribution",
                )
            given[input_id] = path
        for variable_id in self.spec.variables:
            if self.kind(variable_id) == Kind.INPUT and variable_id not in given:
                yield self.problem(
                    "missing-input",
                    (*_EPISODE, "inputs"),
                    f"the environment gives no value to '{variable_id}'",
                    f"add {variable_id} with its distribution under environment.episode.inputs, "
                    "or name it as the episode's difficulty, reward, skipped or elapsed input",
                )

    def expressions(self) -> Iterator[Problem]:
        """An expression names the episode's difficulty or reward input, or a state."""
        episode = self.environment.episode
        controls = {i for i in (episode.difficulty, episode.reward) if i}
        distributions: list[tuple[NodePath, Distribution]] = [
            ((*_EPISODE, "duration"), episode.duration)
        ]
        distributions += [((*_EPISODE, "inputs", i), d) for i, d in episode.inputs.items()]
        for path, distribution in distributions:
            for field in type(distribution).model_fields:
                expression = getattr(distribution, field)
                if not isinstance(expression, Linear | Exp):
                    continue  # a number, or the distribution's name
                form = "exp" if isinstance(expression, Exp) else "linear"
                for variable_id in variables_of(expression):
                    where = (*path, field, form, variable_id)
                    yield from self._variable(where, variable_id, controls)

    def _variable(self, path: NodePath, variable_id: str, controls: set[str]) -> Iterator[Problem]:
        kind = self.kind(variable_id)
        if variable_id in controls or kind in _STATE_KINDS:
            return
        if kind == Kind.INPUT:
            yield self.problem(
                "expression-input",
                path,
                f"'{variable_id}' is an input the environment draws; an expression may name only "
                "the episode's difficulty and reward inputs and the participant's states",
                "name a state (belief, goal, emotion, ...) or the difficulty input instead",
            )
        elif kind:
            yield self.problem(
                "expression-variable",
                path,
                f"'{variable_id}' is {kind}: it has no true value an environment could read",
                "name a state (belief, goal, emotion, ...) or the difficulty input instead",
            )
        else:
            yield self.problem(
                "expression-unknown",
                path,
                f"the model has no variable '{variable_id}'; its value is taken as 0"
                + suggestion(variable_id, self.spec.variables),
                "declare it, correct its spelling or remove the term",
                Severity.WARNING,
            )

    def protocol(self) -> Iterator[Problem]:
        """Data points the environment can play; events and questionnaires the model has."""
        protocol = self.environment.protocol
        settings: list[tuple[NodePath, DataPoints]] = [
            ((*_PROTOCOL, "data_points"), protocol.data_points)
        ]
        settings += [
            ((*_PROTOCOL, "sessions", n, "data_points"), s.data_points)
            for n, s in enumerate(protocol.sessions)
            if s.data_points is not None
        ]
        for path, points in settings:
            if points.timer_seconds is not None:
                yield self.problem(
                    "timer",
                    (*path, "timer_seconds"),
                    "a declared environment has no timer data points",
                    "remove timer_seconds (or write a Python plug-in for timed questionnaires)",
                )
            if not (points.mid or points.end):
                yield self.problem(
                    "no-points",
                    path,
                    "an episode without a mid and an end point reports nothing",
                    "set mid or end to true",
                )
        events = protocol.events
        for name, rule in (("quit", events.quit), ("skip", events.skip), ("help", events.help)):
            if rule is not None and self.kind(rule.action) != Kind.ACTION:
                yield self._unknown((*_PROTOCOL, "events", name, "action"), rule.action, "action")
        for kind, questionnaire in protocol.questionnaires.items():
            where: NodePath = (*_PROTOCOL, "questionnaires", kind)
            states = [] if questionnaire.states == "measured" else questionnaire.states
            for n, state in enumerate(states):
                if not self.kind(state):
                    yield self._unknown((*where, "states", n), state, "state")
            for n, action in enumerate(questionnaire.actions):
                if self.kind(action) != Kind.ACTION:
                    yield self._unknown((*where, "actions", n), action, "action")

    def _unknown(self, path: NodePath, variable_id: str, what: str) -> Problem:
        return self.problem(
            "unknown-id",
            path,
            f"the protocol names '{variable_id}', which is not {'an' if what[0] == 'a' else 'a'} "
            f"{what} of the model" + suggestion(variable_id, self.spec.variables),
            f"name a declared {what}",
        )

    def control(self) -> Iterator[Problem]:
        """The robots' choices reach the participant: same inputs, known levels."""
        episode, control = self.environment.episode, self.spec.control
        for role in ("difficulty", "reward"):
            chosen, played = getattr(control.episode, role), getattr(episode, role)
            if chosen is not None and chosen != played:
                yield self.problem(
                    "control-input",
                    (*_EPISODE, role),
                    f"the robot chooses {chosen} (control.episode.{role}), the environment "
                    f"plays {played or 'none'} as the episode's {role}",
                    f"write {role}: {chosen}",
                )
        levels = control.candidates.get(control.episode.difficulty or "")
        if levels is None:
            return
        rule = self.environment.session.rule_based
        for n, level in enumerate(rule.difficulty_order):
            if level not in levels:
                yield self.problem(
                    "rule-level",
                    (*_ROOT, "session", "rule_based", "difficulty_order", n),
                    f"the rule-based robot's level {level} is not a control candidate",
                    f"use one of {', '.join(f'{float(v):g}' for v in levels)}",
                )


def environment_problems(spec: ModelSpec, document: Document) -> list[Problem]:
    """Every problem of the model's environment section (none without one)."""
    if spec.environment is None:
        return []
    checker = _Checker(spec, document, spec.environment)
    checks = (checker.inputs, checker.expressions, checker.protocol, checker.control)
    return [problem for check in checks for problem in check()]
