"""The ``environment`` section of a model file: a simulated participant's context as data.

A declared environment replaces a Python plug-in: the training ``protocol`` (the format of
:mod:`mmm_toolkit.protocol`), the controlled ``session`` (that of
:class:`~mmm_toolkit.control.session_file.ControlSessionFile`, with the rule-based robot) and the
``episode``: how long each stretch between two data points lasts and, per input, the
distribution of its value there. A distribution's parameters are expressions: a number, or
``{linear: {intercept: a, <id>: b, ...}}`` (a + sum b * x) or ``{exp: {...}}`` (exp of that sum),
x the episode's control inputs (its difficulty and reward inputs) and the participant's true
states (clipped to [-1, 1]). docs/environment.md describes the semantics.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator

from mmm_toolkit.control.session_file import ControlSessionFile
from mmm_toolkit.protocol import Protocol

INTERCEPT = "intercept"
_ID = re.compile(r"^[a-z][a-z0-9_]*\.[a-z][a-z0-9_]*$")
_INPUT = r"^input\.[a-z][a-z0-9_]*$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _terms(value: dict[str, float]) -> dict[str, float]:
    bad = [key for key in value if key != INTERCEPT and not _ID.match(key)]
    if bad:
        raise ValueError(
            f"'{bad[0]}' is neither `{INTERCEPT}` nor a variable id such as emotion.bored"
        )
    return value


class Linear(_Strict):
    """a + sum of b * x over the named variables."""

    linear: dict[str, float] = Field(
        description="`intercept` (a, default 0) and variable id -> coefficient (b)."
    )

    _check = field_validator("linear")(_terms)

    def value(self, x: Mapping[str, float]) -> float:
        return _sum(self.linear, x)


class Exp(_Strict):
    """exp(a + sum of b * x over the named variables): a positive rate or scale."""

    exp: dict[str, float] = Field(
        description="`intercept` (a, default 0) and variable id -> coefficient (b)."
    )

    _check = field_validator("exp")(_terms)

    def value(self, x: Mapping[str, float]) -> float:
        return math.exp(min(_sum(self.exp, x), 700.0))  # beyond 700 a float overflows


def _sum(terms: Mapping[str, float], x: Mapping[str, float]) -> float:
    return sum(b * (1.0 if key == INTERCEPT else x.get(key, 0.0)) for key, b in terms.items())


def _form(value: Any) -> str:
    """Which form an expression is written in: its one key, or a number."""
    if isinstance(value, dict):
        return "exp" if "exp" in value else "linear"
    return "exp" if isinstance(value, Exp) else "linear" if isinstance(value, Linear) else "number"


#: A number, or a linear or exponential form in the episode's controls and the true states.
Expression = Annotated[
    Annotated[float, Tag("number")] | Annotated[Linear, Tag("linear")] | Annotated[Exp, Tag("exp")],
    Discriminator(_form),
]


def evaluate(expression: Expression, x: Mapping[str, float]) -> float:
    """The expression's value for the variable values `x` (absent ones are 0)."""
    return float(expression) if isinstance(expression, int | float) else expression.value(x)


def variables_of(expression: Expression) -> list[str]:
    """The variable ids an expression names."""
    if isinstance(expression, int | float):
        return []
    terms = expression.linear if isinstance(expression, Linear) else expression.exp
    return [key for key in terms if key != INTERCEPT]


class Accumulate(StrEnum):
    """How an input's draws add up over the data points."""

    NONE = "none"
    EPISODE = "episode"


_ACCUMULATE = (
    "`none` (default): the value drawn for this stretch; `episode`: the sum of the draws since "
    "the episode began (reset at each episode's start)."
)


class _Drawn(_Strict):
    accumulate: Accumulate = Field(Accumulate.NONE, description=_ACCUMULATE)


class Poisson(_Drawn):
    """A count with mean `mean`."""

    distribution: Literal["poisson"] = Field(description="The distribution: `poisson`.")
    mean: Expression = Field(description="The mean count (>= 0).")


class LogNormal(_Drawn):
    """A positive value: median * exp(sigma * z), z standard normal."""

    distribution: Literal["lognormal"] = Field(description="The distribution: `lognormal`.")
    median: Expression = Field(description="The median (> 0).")
    sigma: Expression = Field(description="The sd of its logarithm (> 0).")


class Normal(_Drawn):
    """A value with mean `mean` and sd `sd`."""

    distribution: Literal["normal"] = Field(description="The distribution: `normal`.")
    mean: Expression = Field(description="The mean.")
    sd: Expression = Field(description="The standard deviation (> 0).")


class Bernoulli(_Drawn):
    """1 with probability `p` (clipped to [0, 1]), else 0."""

    distribution: Literal["bernoulli"] = Field(description="The distribution: `bernoulli`.")
    p: Expression = Field(description="The probability of 1.")


class Uniform(_Drawn):
    """A value uniform between `low` and `high`."""

    distribution: Literal["uniform"] = Field(description="The distribution: `uniform`.")
    low: Expression = Field(description="The lower end.")
    high: Expression = Field(description="The upper end (>= low).")


class Constant(_Drawn):
    """Always `value`."""

    distribution: Literal["constant"] = Field(description="The distribution: `constant`.")
    value: Expression = Field(description="The value.")


Distribution = Annotated[
    Poisson | LogNormal | Normal | Bernoulli | Uniform | Constant,
    Field(discriminator="distribution"),
]

_INPUTS = (
    "Input id -> its distribution at each data point. The value is clipped to the input's "
    "declared range and rounded when it is an integer or boolean input."
)


class EpisodeModel(_Strict):
    """What happens in one episode: stretches between data points and the inputs drawn there."""

    difficulty: str | None = Field(
        None, pattern=_INPUT, description="Input that carries the episode's difficulty."
    )
    reward: str | None = Field(
        None, pattern=_INPUT, description="Input that is 1 at the end point of a rewarded episode."
    )
    skipped: str | None = Field(
        None, pattern=_INPUT, description="Input that is 1 at the end point of a skipped episode."
    )
    elapsed: str | None = Field(
        None, pattern=_INPUT, description="Input that carries the seconds since the episode began."
    )
    duration: Distribution = Field(
        description="Seconds from the episode's start (or its last data point) to a data point."
    )
    inputs: dict[Annotated[str, Field(pattern=_INPUT)], Distribution] = Field(
        default_factory=dict, description=_INPUTS
    )

    def special(self) -> dict[str, str]:
        """The inputs the environment sets itself, by role (difficulty, reward, ...)."""
        roles = {
            "difficulty": self.difficulty,
            "reward": self.reward,
            "skipped": self.skipped,
            "elapsed": self.elapsed,
        }
        return {role: input_id for role, input_id in roles.items() if input_id is not None}


class DeclaredEnvironment(_Strict):
    """A simulated participant's context: protocol, controlled session and episodes."""

    protocol: Protocol = Field(description="The training sessions (see docs/environment.md).")
    session: ControlSessionFile = Field(
        description="The controlled session and its rule-based robot (`mmm control`)."
    )
    episode: EpisodeModel = Field(description="The performance model of one episode.")
