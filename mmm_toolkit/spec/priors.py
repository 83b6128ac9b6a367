"""Parameter priors of a model file (PEtab's objectivePriorType and objectivePriorParameters).

A model's `priors:` section maps keys to priors. A key is a parameter id, an element's key
(a linkage or reasoning term, whose every piece or field it covers), or a pattern in which
`*` stands for any text (`goal.* <- emotion.*`, `* : threshold`); every other character,
brackets included, stands for itself. A parameter takes the prior of its own id, else of its
element's key, else of the first pattern in file order that matches its id.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field


class PriorType(StrEnum):
    """A prior's distribution (PEtab's names); `parameters` gives its two numbers.

    - `uniform`: [low, high] on the natural scale.
    - `normal`: [mean, sd] on the natural scale.
    - `laplace`: [location, scale] on the natural scale.
    - `logNormal`: [mu, sigma] of the natural logarithm (positive parameters only).
    - `logLaplace`: [location, scale] of the natural logarithm (positive parameters only).
    - `parameterScaleUniform`, `parameterScaleNormal`, `parameterScaleLaplace`: as uniform,
      normal and laplace, on the parameter's search scale (log10 for `scale: log10`).
    """

    UNIFORM = "uniform"
    NORMAL = "normal"
    LAPLACE = "laplace"
    LOG_NORMAL = "logNormal"
    LOG_LAPLACE = "logLaplace"
    PARAMETER_SCALE_UNIFORM = "parameterScaleUniform"
    PARAMETER_SCALE_NORMAL = "parameterScaleNormal"
    PARAMETER_SCALE_LAPLACE = "parameterScaleLaplace"


class Prior(BaseModel):
    """A prior: its distribution and two parameters, truncated to the parameter's bounds."""

    # As the spec's StrictModel (spec/model.py imports this module, so not from there).
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    type: PriorType = Field(description="The distribution (PEtab's objectivePriorType).")
    parameters: tuple[float, float] = Field(
        description="Its two parameters: [low, high] for a uniform, else [location, spread]."
    )


PRIORS_DESCRIPTION = (
    "Priors of the parameters (PEtab-style), keyed by parameter id, element key or a pattern "
    "with `*`; used by the cohort draw and, on request, as a MAP penalty of the fit."
)

#: Where a distribution lives: the natural value, its logarithm, or the search scale.
NATURAL, LOG, SEARCH = "natural", "log", "search"
#: The family of each type once on its scale.
UNIFORM, NORMAL, LAPLACE = "uniform", "normal", "laplace"
#: Each type as (family, scale).
FORM_OF_TYPE: dict[PriorType, tuple[str, str]] = {
    PriorType.UNIFORM: (UNIFORM, NATURAL),
    PriorType.NORMAL: (NORMAL, NATURAL),
    PriorType.LAPLACE: (LAPLACE, NATURAL),
    PriorType.LOG_NORMAL: (NORMAL, LOG),
    PriorType.LOG_LAPLACE: (LAPLACE, LOG),
    PriorType.PARAMETER_SCALE_UNIFORM: (UNIFORM, SEARCH),
    PriorType.PARAMETER_SCALE_NORMAL: (NORMAL, SEARCH),
    PriorType.PARAMETER_SCALE_LAPLACE: (LAPLACE, SEARCH),
}

WILDCARD = "*"


def is_pattern(key: str) -> bool:
    return WILDCARD in key


def _pattern(key: str) -> re.Pattern[str]:
    return re.compile(".*".join(re.escape(part) for part in key.split(WILDCARD)))


def matches(key: str, parameter_id: str, element: str) -> bool:
    """Whether the priors' `key` covers the parameter `parameter_id` of `element`."""
    if is_pattern(key):
        return _pattern(key).fullmatch(parameter_id) is not None
    return key in (parameter_id, element)


def prior_of(
    parameter_id: str, element: str, priors: Mapping[str, Prior]
) -> tuple[str, Prior] | None:
    """The key and prior that apply to a parameter (see the module docstring), or None."""
    for key in (parameter_id, element):
        if key in priors and not is_pattern(key):
            return key, priors[key]
    for key, prior in priors.items():
        if is_pattern(key) and matches(key, parameter_id, element):
            return key, prior
    return None
