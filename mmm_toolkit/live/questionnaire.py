"""Questionnaire items of a live session: asked in the terminal, stored as the tidy format wants."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from mmm_toolkit.data.sessions import RAW_SUFFIX, Scale
from mmm_toolkit.live.console import Console
from mmm_toolkit.spec.model import ModelSpec

# What a question of each kind completes ("I want to ... quit.").
LEAD_INS = {"belief": "I think", "goal": "I want to", "emotion": "I feel"}


@dataclass(frozen=True)
class Question:
    """One question: a measured state on a scale, or an action asked as Yes/No (scale None)."""

    id: str
    text: str
    scale: tuple[int, int] | None = (0, 10)
    low: str | None = None
    high: str | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        return (self.id,) if self.scale is None else (self.id, self.id + RAW_SUFFIX)

    def display(self) -> str:
        if self.scale is None:
            return self.text
        lead = LEAD_INS.get(self.id.partition(".")[0])
        return f"{lead} ... {self.text}" if lead else self.text


def state_question(spec: ModelSpec, variable_id: str) -> Question:
    variable = spec.variables[variable_id]
    asked = variable.question
    if asked is None:  # measured without a question: its concept is the best text there is
        return Question(variable_id, variable.concept)
    return Question(variable_id, asked.text, asked.scale, asked.low, asked.high)


_WHOLE = re.compile(r"\s*(\d+)\s*")
_YES, _NO = {"y", "yes", "1"}, {"n", "no", "0", ""}


def parse_scale_answer(text: str, scale: tuple[int, int]) -> int | None:
    """A whole number on the scale, or None."""
    match = _WHOLE.fullmatch(text)
    if match is None:
        return None
    value = int(match[1])
    return value if scale[0] <= value <= scale[1] else None


def parse_yes_no(text: str) -> int | None:
    """1 for yes, 0 for no (an empty answer is No, the study's pre-filled default), else None."""
    word = text.strip().lower()
    return 1 if word in _YES else 0 if word in _NO else None


def ask_question(console: Console, question: Question, number: int, total: int) -> int:
    """Ask until the answer is valid; the answer as given (0/1 for Yes/No)."""
    console.say(f"  {number}/{total}  {question.display()}")
    if question.scale is None:
        return _ask_until(console, "  [y/N]> ", parse_yes_no, "Please answer y or n.")
    lo, hi = question.scale
    if question.low or question.high:
        console.say(f"        {lo} = {question.low or lo} ... {hi} = {question.high or hi}")
    return _ask_until(
        console,
        f"  {lo}-{hi}> ",
        lambda text: parse_scale_answer(text, (lo, hi)),
        f"Please type a whole number from {lo} to {hi}.",
    )


def _ask_until(console: Console, prompt: str, parse: Callable[[str], int | None], why: str) -> int:
    while (value := parse(console.read(prompt))) is None:
        console.say(f"  {why}")
    return value


def record_answer(question: Question, value: int, answers: dict[str, float]) -> None:
    """Store an answer as the tidy format wants it: mapped and raw, or 0/1 for an action."""
    if question.scale is None:
        answers[question.id] = float(value)
        return
    answers[question.id] = Scale(*question.scale).to_unit(value)
    answers[question.id + RAW_SUFFIX] = float(value)
