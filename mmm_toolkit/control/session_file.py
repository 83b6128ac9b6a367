"""The controlled session of a context as data: its number, limits and rule-based robot.

Kept free of the controller's imports so that a model file can declare one (its
``environment.session``) and the spec can validate it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    from mmm_toolkit.control.policies import SessionLimits


class RuleBasedRobot(BaseModel):
    """The constants of a model-free robot that cycles through difficulty levels."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    difficulty_order: list[int] = Field(min_length=1, description="Levels, in turn.")
    seconds_per_level: float = Field(gt=0, description="How long each level lasts.")
    reward_probability: float = Field(ge=0, le=1, description="Per episode, at its end.")


class ControlSessionFile(BaseModel):
    """A context's controlled session: its number, its limits, the rule-based robot."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    session: int = Field(ge=1, description="The session's number in the data.")
    max_seconds: float | None = Field(None, gt=0, description="No new episode after this.")
    max_episodes: int | None = Field(None, ge=1, description="No new episode after this many.")
    rule_based: RuleBasedRobot = Field(description="The rule-based robot (`--controller rule`).")
    protocol_session: int = Field(
        1, ge=1, description="The training protocol's session `--controller protocol` plays."
    )

    @property
    def limits(self) -> SessionLimits:
        from mmm_toolkit.control.policies import SessionLimits

        return SessionLimits(self.max_seconds, self.max_episodes)
