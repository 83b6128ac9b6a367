"""A study protocol declared as data: sessions of episodes, rewards, data points and events.

A protocol file (YAML, ``protocol: 1``) says what a participant goes through, in terms any
interaction context can use:

- ``sessions``: each with its ``groups``, the difficulty of each group of ``group_size``
  consecutive episodes (e.g. ``[0, 2, 4, 4, 2, 0]``); when the groups run out they start again
  (``after_groups: repeat``) or the session ends (``stop``); at most ``max_episodes`` episodes;
- ``rewards``: ``per_group`` rewards in each group (repetitions count as new groups), at
  distinct positions drawn uniformly from the group's episodes. A reward planned for an episode
  that the participant skips is not given (the environment enforces this when it plays the
  episode: a skipped episode never carries a reward);
- ``data_points``: a ``mid`` point and an ``end`` point per episode, and an extra ``timer``
  point whenever ``timer_seconds`` pass without a questionnaire (where within an episode the
  mid point falls is the context's business);
- ``events``: which action of the model, active at which kinds of data point, makes the
  participant ``quit`` the session, ``skip`` the episode or ask for ``help``;
- ``questionnaires``: what is asked at each row kind (``mid``, ``end``, ``timer``, ``help``,
  ``quit``): the measured states (``measured``, or a list of ids) and observed actions.

Session-level fields (``group_size``, ``max_episodes``, ``after_groups``, ``rewards``,
``data_points``) may be overridden per session. :func:`expand_session` turns one session into
its episode plan with a seeded numpy Generator.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import ErrorDetails

from mmm_toolkit.errors import Problem, Severity, SpecError
from mmm_toolkit.spec.loader import Document, NodePath, load_document

FORMAT_VERSION = 1

#: Kinds of data point (the tidy session format's data-point kinds).
PointKind = Literal["mid", "end", "timer"]
#: Kinds of row a questionnaire can be asked at.
RowKind = Literal["mid", "end", "timer", "help", "quit"]

_ACTION_ID = r"^action\.[a-z_][a-z0-9_]*$"
_STATE_ID = r"^[a-z_][a-z0-9_]*\.[a-z_][a-z0-9_]*$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AfterGroups(StrEnum):
    """What happens when a session's groups run out before its last episode."""

    REPEAT = "repeat"
    STOP = "stop"


class Rewards(_Strict):
    per_group: int = Field(0, ge=0, description="Rewards in each group of episodes.")


class DataPoints(_Strict):
    mid: bool = Field(True, description="A data point within each episode.")
    end: bool = Field(True, description="A data point at the end of each episode.")
    timer_seconds: float | None = Field(
        None, gt=0, description="An extra data point whenever this long passes without one."
    )


class EventRule(_Strict):
    action: str = Field(pattern=_ACTION_ID, description="The action that triggers the event.")
    at: list[PointKind] = Field(
        min_length=1, description="Data-point kinds where it counts: `mid`, `end`, `timer`."
    )


class Events(_Strict):
    """The model's actions that change the course of a session (absent ones: never)."""

    quit: EventRule | None = Field(None, description="Ends the session.")
    skip: EventRule | None = Field(None, description="Ends the episode unfinished.")
    help: EventRule | None = Field(None, description="Asks for help (a help row is written).")


class Questionnaire(_Strict):
    """What is asked at one kind of row; ids the model does not measure are not asked."""

    states: Literal["measured"] | list[str] = Field(
        "measured", description="`measured` (every measured state) or a list of state ids."
    )
    actions: list[str] = Field(default_factory=list, description="Observed actions asked (0/1).")

    @model_validator(mode="after")
    def _check_ids(self) -> Questionnaire:
        states = [] if self.states == "measured" else self.states
        bad = [s for s in states if not re.match(_STATE_ID, s)]
        bad += [a for a in self.actions if not re.match(_ACTION_ID, a)]
        if bad:
            raise ValueError(f"not a variable id of the right kind: {', '.join(bad)}")
        return self


class SessionSpec(_Strict):
    session: int = Field(ge=1, description="Session number (counted from 1).")
    groups: list[Annotated[int, Field(ge=0)]] = Field(
        min_length=1, description="Difficulty of each group."
    )
    group_size: int | None = Field(None, ge=1, description="Overrides the shared group_size.")
    max_episodes: int | None = Field(None, ge=1, description="Overrides the shared max_episodes.")
    after_groups: AfterGroups | None = Field(
        None, description="Overrides the shared after_groups: `repeat` or `stop`."
    )
    rewards: Rewards | None = Field(None, description="Overrides the shared rewards.")
    data_points: DataPoints | None = Field(None, description="Overrides the shared data_points.")


class Protocol(_Strict):
    """A whole protocol file: shared settings, events, questionnaires and the sessions."""

    protocol: Literal[1] = Field(description="Format version of the protocol file.")
    name: str = Field(description="Short name of the protocol.")
    description: str = Field("", description="What the participants go through, in plain words.")
    episode: str = Field("episode", description="What one episode is called (for reports).")
    group_size: int = Field(ge=1, description="Consecutive episodes of one difficulty.")
    max_episodes: int = Field(ge=1, description="At most this many episodes a session.")
    after_groups: AfterGroups = Field(
        AfterGroups.REPEAT,
        description="When the groups run out: `repeat` them or `stop` the session.",
    )
    rewards: Rewards = Field(Rewards(), description="Rewards in each group of episodes.")
    data_points: DataPoints = Field(DataPoints(), description="The data points of an episode.")
    events: Events = Field(Events(), description="Actions that end a session or an episode.")
    questionnaires: dict[RowKind, Questionnaire] = Field(
        default_factory=dict,
        description="What is asked at each row kind: `mid`, `end`, `timer`, `help`, `quit`.",
    )
    sessions: list[SessionSpec] = Field(min_length=1, description="The sessions, in order.")

    def session(self, number: int) -> SessionSpec:
        for spec in self.sessions:
            if spec.session == number:
                return spec
        known = ", ".join(str(s.session) for s in self.sessions)
        raise KeyError(f"protocol '{self.name}' has no session {number} (it has {known})")

    def questionnaire(self, kind: RowKind) -> Questionnaire:
        """What is asked at `kind`; by default all measured states, except at help rows."""
        default = Questionnaire(states=[]) if kind == "help" else Questionnaire()
        return self.questionnaires.get(kind, default)


# --- episode plans -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Episode:
    """One planned episode of a session."""

    index: int  # within the session, from 0
    group: int  # group counter within the session, from 0 (repetitions continue counting)
    difficulty: int
    rewarded: bool  # a reward is planned after it; not given if the episode is skipped


@dataclass(frozen=True)
class SessionPlan:
    """A session expanded into its episodes, with the data-point rules its episodes follow."""

    session: int
    episodes: tuple[Episode, ...]
    data_points: DataPoints


def difficulty_sequence(
    groups: Sequence[int], group_size: int, max_episodes: int, after_groups: AfterGroups
) -> list[int]:
    """The difficulty of every episode: each group's value `group_size` times, in order."""
    once = [d for d in groups for _ in range(group_size)]
    if after_groups is AfterGroups.STOP:
        return once[:max_episodes]
    return [once[i % len(once)] for i in range(max_episodes)]


def reward_flags(
    n_episodes: int, group_size: int, per_group: int, rng: np.random.Generator
) -> list[bool]:
    """Which episodes carry a reward: `per_group` distinct uniform positions in each group.

    A last group cut short by the episode limit draws among the episodes it has.
    """
    flags = [False] * n_episodes
    for start in range(0, n_episodes, group_size):
        members = range(start, min(start + group_size, n_episodes))
        count = min(per_group, len(members))
        for offset in rng.choice(len(members), size=count, replace=False):
            flags[members[int(offset)]] = True
    return flags


def expand_session(protocol: Protocol, number: int, rng: np.random.Generator) -> SessionPlan:
    """The episode plan of session `number`; the reward positions are drawn from `rng`."""
    spec = protocol.session(number)
    size = spec.group_size or protocol.group_size
    difficulties = difficulty_sequence(
        spec.groups,
        size,
        spec.max_episodes or protocol.max_episodes,
        spec.after_groups or protocol.after_groups,
    )
    per_group = (spec.rewards or protocol.rewards).per_group
    rewarded = reward_flags(len(difficulties), size, per_group, rng)
    episodes = tuple(
        Episode(i, i // size, d, r)
        for i, (d, r) in enumerate(zip(difficulties, rewarded, strict=True))
    )
    return SessionPlan(number, episodes, spec.data_points or protocol.data_points)


# --- loading -------------------------------------------------------------------------------------


class ProtocolError(SpecError):
    """A protocol file with problems; the message lists every one with its file:line:col."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__(problems)
        self.args = ("\n".join(p.as_text() for p in problems),)


def _node_path(data: Any, loc: tuple[int | str, ...]) -> NodePath:
    """The part of a pydantic `loc` that names nodes of the document (validator tags dropped)."""
    path: list[str | int] = []
    node = data
    for index, part in enumerate(loc):
        exists = (isinstance(node, dict) and part in node) or (
            isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        )
        if exists:
            path.append(part)
            node = node[part]
        elif index == len(loc) - 1 and isinstance(node, dict):
            path.append(part)  # a missing or unknown field: named, located at its parent
    return tuple(path)


_FIXES = {
    "extra_forbidden": "remove it or check its spelling",
    "missing": "add it",
    "string_pattern_mismatch": "write a variable id of that kind, e.g. action.quit_game",
}


def _error(document: Document, path: NodePath, check: str, message: str, fix: str) -> Problem:
    where = ".".join(str(p) for p in path) or "document"
    return Problem(Severity.ERROR, check, document.locate(path), f"{where}: {message}", fix, path)


def _schema_problem(document: Document, error: ErrorDetails) -> Problem:
    path = _node_path(document.data, error["loc"])
    kind = error["type"]
    message = {"extra_forbidden": "unknown field", "missing": "missing required field"}.get(
        kind, error["msg"].removeprefix("Value error, ")
    )
    fix = _FIXES.get(kind, "see the protocol format in docs/environment.md")
    return _error(document, path, "protocol.schema", message, fix)


def _semantic_problems(document: Document, protocol: Protocol) -> list[Problem]:
    """Rules across fields: unique session numbers, no more rewards than episodes per group."""
    problems = []
    seen: set[int] = set()
    for i, spec in enumerate(protocol.sessions):
        if spec.session in seen:
            problems.append(
                _error(
                    document,
                    ("sessions", i, "session"),
                    "protocol.session-repeated",
                    f"session {spec.session} is listed more than once",
                    "number the sessions 1, 2, ...",
                )
            )
        seen.add(spec.session)
        size = spec.group_size or protocol.group_size
        per_group = (spec.rewards or protocol.rewards).per_group
        if per_group > size:
            where = ("sessions", i, "rewards") if spec.rewards else ("rewards", "per_group")
            problems.append(
                _error(
                    document,
                    where,
                    "protocol.rewards",
                    f"{per_group} rewards per group, but session {spec.session} has groups of "
                    f"{size} episodes",
                    f"give at most {size} rewards per group",
                )
            )
    return problems


def protocol_problems(document: Document) -> tuple[Protocol | None, list[Problem]]:
    """The validated protocol (None if invalid) and every problem, located in the file."""
    problems = [
        replace(
            _error(document, path, "protocol.duplicate-key", "key given twice", "keep one"),
            location=location,  # the second occurrence, not the first
        )
        for path, location in document.duplicate_keys
    ]
    try:
        protocol = Protocol.model_validate(document.data)
    except ValidationError as error:
        return None, problems + [_schema_problem(document, e) for e in error.errors()]
    # A shared setting that breaks a rule for several sessions is reported once.
    problems += list(dict.fromkeys(_semantic_problems(document, protocol)))
    return (None if problems else protocol), problems


def load_protocol(path: str | Path) -> Protocol:
    """Read and validate a protocol file; ProtocolError lists every problem with its location."""
    protocol, problems = protocol_problems(load_document(path))
    if protocol is None:
        raise ProtocolError(problems)
    return protocol
