"""A context's published results, which an experiment report shows beside its own.

A context package may ship ``data/published_results.yaml`` (see the chess context's): the
session-3 means per variable with the model-based controller and the rule-based robot, and
the identification's MSE and identified share per strategy (conventional, A, B). A context
without it (e.g. one declared in its model file) gets a report without those columns.
"""

from __future__ import annotations

from importlib import resources

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from mmm_toolkit.errors import ContextError

RESOURCE = "data/published_results.yaml"


class SessionThreeRow(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    mbc: float = Field(description="Mean with the model-based controller.")
    rule: float = Field(description="Mean with the rule-based robot.")
    difference_pct: float = Field(description="(rule - mbc) / 2 x 100.")
    p_value: float = Field(description="Paired test over participants.")


class PublishedResults(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    source: str
    session_three: dict[str, SessionThreeRow] = Field(default_factory=dict)
    mse: dict[str, tuple[float, float, float]] = Field(default_factory=dict)
    identified_pct: dict[str, tuple[float, float, float]] = Field(default_factory=dict)


def published_results(context: str) -> PublishedResults | None:
    """The context's published results, or None when its package ships none."""
    try:
        resource = resources.files(f"mmm_toolkit.contexts.{context}").joinpath(RESOURCE)
    except ModuleNotFoundError:
        return None
    if not resource.is_file():
        return None
    try:
        return PublishedResults.model_validate(yaml.safe_load(resource.read_text("utf-8")))
    except (yaml.YAMLError, ValidationError) as error:
        raise ContextError(f"context '{context}': {RESOURCE} is not valid: {error}") from error
