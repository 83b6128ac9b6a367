"""Shared fixtures: the repository root, the shipped model, and small model files in tmp_path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from entry_points import serve_checkout_entry_points

from mmm_toolkit.api import LoadedModel, load_model
from mmm_toolkit.participants import DrawRule, draw_candidates

REPO_ROOT = Path(__file__).resolve().parent.parent
SHIPPED_MODEL = REPO_ROOT / "models" / "chess_nao.yaml"

# The plug-ins this checkout declares, whatever the installed metadata says (see entry_points).
serve_checkout_entry_points(REPO_ROOT / "pyproject.toml")

#: A small valid model without warnings: every kind once, a scheduled weight, one intention.
TINY_MODEL = """\
mmm: 1
model:
  name: tiny
variables:
  input.x:
    concept: an input
  input.flag:
    concept: a flag
    type: boolean
  rpk.x:
    concept: reasoned x
  pk.x:
    concept: perceived x
  belief.x:
    concept: believed x
    range: [-1, 1]
    measured: true
    question: {text: how sure of x}
  goal.g:
    concept: a goal
    range: [-1, 1]
    measured: true
    question: {text: how much you want g}
  emotion.e:
    concept: an emotion
    range: [-1, 1]
    measured: true
    question: {text: how you feel}
  constant.c:
    concept: a trait
    value: 1
  intention.g:
    concept: intends g
  action.g:
    concept: does g
perception:
  reasoning:
    rpk.x <- input.x:
      family: affine
      slope: {bounds: [0, 2]}
    rpk.x <- input.flag:
      family: boolean
      if_true: {bounds: [0, 1]}
      if_false: {bounds: [-1, 0]}
cognition:
  self_weights:
    goal: 0.9
    emotion: 0.9
  default_bounds:
    goal: [-0.5, 0.5]
    emotion: [-0.5, 0.5]
  linkages:
    pk.x <- rpk.x: 1
    belief.x <- pk.x: 1
    emotion.e <- belief.x: {schedule: sign}
    goal.g <- emotion.e: estimate
    goal.g <- constant.c: estimate
decision:
  intentions:
    intention.g:
      terms: {goal.g: 1}
      threshold: {bounds: [-2, 2], initial: 0.5}
  actions:
    action.g: intention.g
"""

#: A parameter file of the tiny model: every estimated parameter, inside its bounds.
TINY_PARAMETERS = """\
"rpk.x <- input.x : slope": 1
"rpk.x <- input.flag : if_true": 0.5
"rpk.x <- input.flag : if_false": -0.5
emotion.e <- belief.x [neg]: 0.1
emotion.e <- belief.x [pos]: 0.2
goal.g <- emotion.e: 0.1
goal.g <- constant.c: 0.1
"intention.g : threshold": 0.5
"""

WriteYaml = Callable[..., Path]


def write_file(path: Path, content: str | bytes) -> Path:
    """Write text (UTF-8) or bytes to `path` and return it."""
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


@pytest.fixture
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture
def shipped_model() -> Path:
    return SHIPPED_MODEL


@pytest.fixture
def tiny_model_text() -> str:
    return TINY_MODEL


@pytest.fixture
def write_yaml(tmp_path: Path) -> WriteYaml:
    """write_yaml(text, name="model.yaml") -> the path of a new file in tmp_path."""

    def write(text: str | bytes, name: str = "model.yaml") -> Path:
        return write_file(tmp_path / name, text)

    return write


def line_of(text: str, needle: str, occurrence: int = 1) -> int:
    """1-based line of the `occurrence`-th appearance of `needle` in `text`."""
    index = -1
    for _ in range(occurrence):
        index = text.index(needle, index + 1)
    return text[:index].count("\n") + 1


@pytest.fixture(scope="session")
def chess() -> LoadedModel:
    """The shipped model with the variants of the study's session 3."""
    return load_model(SHIPPED_MODEL, ("simplified", "bias_bored"))


@pytest.fixture(scope="session")
def theta(chess: LoadedModel) -> np.ndarray:
    """A parameter set of `chess` by the draw rule, thresholds at their nominal values."""
    model = chess.compile()
    return np.asarray(draw_candidates(model, DrawRule(), np.random.default_rng(4), 1)[0])
