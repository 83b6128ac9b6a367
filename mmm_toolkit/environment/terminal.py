"""A live session of a declared environment in the terminal, recorded in the tidy format.

The robot (the console adapter) announces each episode's difficulty and, at its end, whether
it rewards it. At every data point of an episode (the protocol's ``mid`` and ``end``) the person
types the value of each input the environment declares (a number; y/n for a boolean) and
answers the protocol's questionnaire; at the mid point they may stop the episode (when the
protocol has a ``skip`` event). Typing ``quit`` at any input ends the session with the quit
questionnaire. The elapsed input is the episode's clock. Rows are written as they are complete;
an interruption (Ctrl-C, end of input) ends the session, keeping every row written.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from enum import StrEnum
from pathlib import Path

from mmm_toolkit.control.policies import Policy, SessionView
from mmm_toolkit.control.robots import ConsoleRobot
from mmm_toolkit.data.sessions import EPISODE_COLUMN, REQUIRED_COLUMNS
from mmm_toolkit.environment.play import point_kinds
from mmm_toolkit.environment.spec import EpisodeModel
from mmm_toolkit.live.console import Console, StreamReader
from mmm_toolkit.live.questionnaire import (
    Question,
    ask_question,
    parse_yes_no,
    record_answer,
    state_question,
)
from mmm_toolkit.live.rows import RowWriter
from mmm_toolkit.protocol import Episode, PointKind, Protocol, RowKind, SessionPlan
from mmm_toolkit.spec.model import ModelSpec, VariableType

Clock = Callable[[], float]
QUIT = "quit"


class Outcome(StrEnum):
    COMPLETED = "completed"
    QUIT = "quit"
    END_OF_INPUT = "end of input"
    INTERRUPTED = "interrupted"


class _Quit(Exception):
    """The person typed quit."""


def questionnaires(spec: ModelSpec, protocol: Protocol) -> dict[RowKind, list[Question]]:
    """What is asked at each row kind: the model's measured states the protocol asks."""
    measured = [i for i, v in spec.variables.items() if v.measured]
    asked: dict[RowKind, list[Question]] = {}
    for kind in ("mid", "end", "quit"):
        sheet = protocol.questionnaire(kind)
        states = measured if sheet.states == "measured" else sheet.states
        questions = [state_question(spec, i) for i in states if i in measured]
        actions = [a for a in sheet.actions if a in spec.variables]
        questions += [Question(a, spec.variables[a].concept, scale=None) for a in actions]
        asked[kind] = questions
    return asked


class DeclaredSession:
    """One live session whose episodes a policy chooses."""

    def __init__(
        self,
        spec: ModelSpec,
        protocol: Protocol,
        policy: Policy,
        writer: RowWriter,
        console: Console,
        clock: Clock,
        *,
        participant: str,
        session: int,
    ) -> None:
        assert spec.environment is not None
        self.spec, self.protocol, self.policy = spec, protocol, policy
        self.model: EpisodeModel = spec.environment.episode
        self.writer, self.console, self.clock = writer, console, clock
        self.robot = ConsoleRobot(console.out)
        self.participant, self.session = participant, session
        self.sheets = questionnaires(spec, protocol)
        self.rows: list[dict[str, object]] = []
        self.episodes: list[Episode] = []
        self.start = clock()
        self.episode_start = self.start
        self.view = SessionView(session, self.rows, self.episodes, self.session_time)

    def session_time(self) -> float:
        return round(self.clock() - self.start, 3)

    def run(self) -> Outcome:
        plan = SessionPlan(self.session, (), self.protocol.data_points)
        try:
            while (episode := self.policy.next_episode(self.view)) is not None:
                self.episodes.append(episode)
                self._episode(episode, point_kinds(plan))
        except _Quit:
            self._write("quit", self._ask("quit"), {})
            self.robot.say("Okay, we stop here. Thank you!")
            return Outcome.QUIT
        except EOFError:
            return Outcome.END_OF_INPUT
        except KeyboardInterrupt:  # the rows written so far are on disk
            return Outcome.INTERRUPTED
        self.robot.say("That was the last one of this session. Thank you!")
        return Outcome.COMPLETED

    def _episode(self, episode: Episode, kinds: Sequence[PointKind]) -> None:
        name = self.protocol.episode
        level = self.spec.variables[self.model.difficulty].concept if self.model.difficulty else ""
        self.robot.say(
            f"Next {name} ({episode.index + 1}): {level or 'level'} {episode.difficulty}."
        )
        self.episode_start = self.clock()
        values: dict[str, float] = {}
        for kind in kinds:
            values = self._typed(values)
            if kind == "end":
                self._end(episode, values, skipped=False)
                return
            inputs = self._inputs(episode, values)  # the clock before the questions
            self._write("mid", self._ask("mid"), inputs)
            if self.protocol.events.skip is not None and self._yes(f"Stop this {name} early?"):
                if "end" in kinds:
                    self._end(episode, values, skipped=True)
                return

    def _end(self, episode: Episode, values: dict[str, float], *, skipped: bool) -> None:
        decide = self.policy.reward_decision(self.view)
        inputs = self._inputs(episode, values, skipped=skipped)
        if decide is None:
            rewarded = episode.rewarded and not skipped
        else:
            rewarded = decide(inputs, not skipped) and not skipped
        if rewarded:
            self.robot.reward()
        inputs = self._inputs(episode, values, rewarded, skipped)
        self._write("end", self._ask("end"), inputs)

    def _typed(self, previous: dict[str, float]) -> dict[str, float]:
        """The value of every declared input now, as the person types it."""
        values = {}
        for input_id in self.model.inputs:
            variable = self.spec.variables[input_id]
            unit = f" [{variable.units}]" if variable.units else ""
            before = previous.get(input_id)
            hint = f" (was {before:g})" if before is not None else ""
            values[input_id] = self._number(f"{variable.concept}{unit}{hint}", variable.type)
        return values

    def _number(self, prompt: str, kind: VariableType) -> float:
        while True:
            text = self.console.read(f"  {prompt}> ").strip()
            if text.lower() == QUIT:
                raise _Quit
            if kind is VariableType.BOOLEAN:
                answer = parse_yes_no(text)
                if answer is not None:
                    return float(answer)
            else:
                try:
                    value = float(text)
                except ValueError:
                    value = math.nan
                if math.isfinite(value) and (
                    kind is not VariableType.INTEGER or value.is_integer()
                ):
                    return value
            wanted = "y or n" if kind is VariableType.BOOLEAN else "a number"
            self.console.say(f"  Please type {wanted}, or quit.")

    def _yes(self, prompt: str) -> bool:
        while (answer := parse_yes_no(self.console.read(f"  {prompt} [y/N]> "))) is None:
            self.console.say("  Please answer y or n.")
        return bool(answer)

    def _inputs(
        self,
        episode: Episode,
        values: dict[str, float],
        rewarded: bool = False,
        skipped: bool = False,
    ) -> dict[str, float]:
        inputs = dict(values)
        model = self.model
        if model.difficulty:
            inputs[model.difficulty] = float(episode.difficulty)
        if model.reward:
            inputs[model.reward] = float(rewarded)
        if model.skipped:
            inputs[model.skipped] = float(skipped)
        if model.elapsed:
            inputs[model.elapsed] = round(self.clock() - self.episode_start, 3)
        return inputs

    def _ask(self, kind: RowKind) -> dict[str, float]:
        questions = self.sheets[kind]
        answers: dict[str, float] = {}
        for number, question in enumerate(questions, 1):
            record_answer(
                question, ask_question(self.console, question, number, len(questions)), answers
            )
        return answers

    def _write(self, kind: RowKind, answers: dict[str, float], inputs: dict[str, float]) -> None:
        row: dict[str, object] = {
            "participant": self.participant,
            "session": self.session,
            "index": len(self.rows),
            EPISODE_COLUMN: len(self.episodes) - 1,
            "kind": kind,
            "time": self.session_time(),
            "label": f"{self.protocol.episode} {len(self.episodes)} {kind}",
            **inputs,
            **answers,
        }
        self.writer.write(row)
        self.rows.append(row)


def columns(spec: ModelSpec, sheets: dict[RowKind, list[Question]]) -> list[str]:
    """The tidy columns of a live session: inputs, answers (mapped, raw), actions."""
    inputs = [i for i in spec.variables if i.startswith("input.")]
    questions = {q.id: q for qs in sheets.values() for q in qs}
    answers = [c for q in questions.values() if q.scale is not None for c in q.columns]
    actions = [i for i, q in questions.items() if q.scale is None]
    return [*REQUIRED_COLUMNS, "label", *inputs, *answers, *actions]


def controlled_session(
    spec: ModelSpec,
    protocol: Protocol,
    policy: Policy,
    *,
    participant: str,
    session: int,
    out: Path,
    seed: int,
    console: Console | None = None,
    clock: Clock | None = None,
) -> tuple[Outcome, int]:
    """A live session whose episodes and rewards `policy` chooses; (outcome, rows written).

    `seed` is the policy's (recorded by the caller); the session itself draws nothing.
    """
    writer = RowWriter(out, columns(spec, questionnaires(spec, protocol)))
    try:
        live = DeclaredSession(
            spec,
            protocol,
            policy,
            writer,
            console or Console(StreamReader(sys.stdin), sys.stdout),
            clock or time.monotonic,
            participant=participant,
            session=session,
        )
        outcome = live.run()
    finally:
        writer.close()
    return outcome, writer.rows_written
