"""A controlled session: the robot's policy from a fit, the session's files.

:func:`read_fit` reads what ``mmm fit -o DIR`` writes (``DIR/fit.json``: the input model's
variants, every parameter of it per well-fitting set, the normalization, the training data);
:func:`make_policy` builds a controller or a baseline from it; :func:`write_outputs` writes
the session in the tidy format, the true states (simulated sessions) and ``decisions.csv``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd
import yaml
from pydantic import ValidationError

from mmm_toolkit.api import LoadedModel
from mmm_toolkit.compile.model import CompiledModel, FloatArray
from mmm_toolkit.control.baselines import RandomPolicy, RuleBasedPolicy, protocol_policy
from mmm_toolkit.control.controller import Controller, Estimate, ModelBasedPolicy, Robust, Search
from mmm_toolkit.control.policies import DecisionRecord, Policy
from mmm_toolkit.control.prediction import Lookahead, training_rows
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.control.session_file import ControlSessionFile as ControlSessionFile
from mmm_toolkit.data.sessions import data_points, read_sessions, write_sessions
from mmm_toolkit.errors import DataError
from mmm_toolkit.protocol import Protocol

ControllerName = Literal["mbc", "rule", "random", "protocol"]
FIT_FILE, SESSION_FILE = "fit.json", "control_session.yaml"
SESSIONS_FILE, TRUE_STATES_FILE, DECISIONS_FILE = (
    "sessions.csv",
    "true_states.csv",
    "decisions.csv",
)


# --- the fit ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Fit:
    """The part of a fit a controller uses."""

    path: Path
    variants: tuple[str, ...]
    normalization: dict[str, float]
    parameters: dict[str, float]  # every parameter of the input model with the variants
    ensemble: tuple[dict[str, float], ...]  # well-fitting sets, best first
    data: tuple[Path, ...]  # the training sessions

    def thetas(self, loaded: LoadedModel, robust: bool) -> FloatArray:
        """(B, P): the ensemble when robust, else the best fit alone."""
        model = loaded.compile()
        sets = self.ensemble if robust else (self.parameters,)
        return np.array([model.parameter_vector(values) for values in sets])

    def training(self) -> pd.DataFrame:
        return training_rows([data_points(read_sessions(path)) for path in self.data])


def read_fit(directory: str | Path) -> Fit:
    """DIR/fit.json; data paths relative to DIR when they are not found as given."""
    folder = Path(directory)
    path = folder / FIT_FILE
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        parameters = _values(document["parameters_in_input_model"])
        ensemble = tuple(_values(e["parameters_in_input_model"]) for e in document["ensemble"])
        normalization = _values(document["normalization"])
        data = tuple(_data_path(folder, entry["path"]) for entry in document["data"])
        variants = tuple(str(v) for v in document.get("variants", []))
    except OSError as error:
        raise DataError(f"{path}: cannot read the fit: {error.strerror}") from error
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise DataError(
            f"{path}: not a fit of `mmm fit` ({type(error).__name__}: {error}); "
            "see docs/control.md for the fields a controller reads"
        ) from error
    if not ensemble:
        raise DataError(f"{path}: the ensemble is empty; it holds at least the best fit")
    return Fit(path, variants, normalization, parameters, ensemble, data)


def _values(mapping: Mapping[str, Any]) -> dict[str, float]:
    return {str(k): float(v) for k, v in mapping.items()}


def _data_path(folder: Path, text: str) -> Path:
    given = Path(text)
    return given if given.exists() or given.is_absolute() else folder / given


# --- the session file of a context --------------------------------------------------------------


def read_session_file(path: str | Path | None, context: str) -> tuple[ControlSessionFile, str]:
    """The given file, or the context's ``data/control_session.yaml``; and where it came from."""
    if path is None:
        resource = resources.files(f"mmm_toolkit.contexts.{context}").joinpath(
            f"data/{SESSION_FILE}"
        )
        if not resource.is_file():
            raise DataError(f"context '{context}' has no data/{SESSION_FILE}; give --session-file")
        text, source = resource.read_text(encoding="utf-8"), f"{context} default"
    else:
        try:
            text, source = Path(path).read_text(encoding="utf-8"), str(path)
        except OSError as error:
            raise DataError(f"{path}: cannot read: {error.strerror}") from error
    try:
        return ControlSessionFile.model_validate(yaml.safe_load(text)), source
    except (yaml.YAMLError, ValidationError) as error:
        raise DataError(f"{source}: not a control session file: {error}") from error


# --- policies -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class PolicySettings:
    controller: ControllerName = "mbc"
    horizon: int = 1
    robust: Robust | None = None
    beam: int = 64
    seed: int = 0


def make_policy(
    loaded: LoadedModel,
    fit: Fit,
    settings: PolicySettings,
    session: ControlSessionFile,
    protocol: Protocol,
) -> tuple[Policy, ControlProblem]:
    """The robot's policy for one session, and the control problem it decides."""
    model = loaded.compile()
    problem = ControlProblem.from_spec(loaded.spec, model)
    rng = np.random.default_rng(settings.seed)
    if settings.controller == "rule":
        return RuleBasedPolicy(problem, session.limits, session.rule_based, rng), problem
    if settings.controller == "random":
        return RandomPolicy(problem, session.limits, rng), problem
    if settings.controller == "protocol":
        return protocol_policy(protocol, session.protocol_session, rng), problem
    thetas = fit.thetas(loaded, robust=settings.robust is not None)
    lookahead = Lookahead.fit(loaded.spec, problem, fit.training())
    search = Search(settings.horizon, settings.robust or "mean", beam=settings.beam)
    controller = Controller(problem, lookahead, thetas, search)
    estimate = Estimate(problem, thetas, fit.normalization)
    return ModelBasedPolicy(controller, estimate, session.limits), problem


# --- outputs ------------------------------------------------------------------------------------


def decision_table(problem: ControlProblem, decisions: Sequence[DecisionRecord]) -> pd.DataFrame:
    """One row per decision and candidate weighed: values, cost, status, chosen, reason."""
    rows = []
    for record in decisions:
        for candidate, cost, status in zip(
            record.candidates, record.cost, record.status, strict=True
        ):
            values = problem.candidates[candidate]
            rows.append(
                {
                    "decision": record.number,
                    "time": record.time,
                    "after_episode": record.episode,
                    "candidate": candidate,
                    **{i: _plain(v) for i, v in zip(problem.candidate_ids, values, strict=True)},
                    "predicted_cost": cost,
                    "constraints": status,
                    "chosen": candidate == record.choice,
                    "reason": record.reason if candidate == record.choice else "",
                }
            )
    columns = ["decision", "time", "after_episode", "candidate", *problem.candidate_ids]
    columns += ["predicted_cost", "constraints", "chosen", "reason"]
    return pd.DataFrame(rows, columns=columns)


def _plain(value: float) -> int | float:
    return int(value) if float(value).is_integer() else float(value)


def true_cost(problem: ControlProblem, true_states: pd.DataFrame) -> float:
    """The objective on the true states, averaged over the session's data points."""
    if true_states.empty:
        return math.nan
    ids = [problem.model.slots[s] for s in problem.term_slots]
    values = true_states[ids].to_numpy(float)[:, None, :]
    full = np.zeros((len(values), 1, len(problem.model.slots)))
    full[:, :, problem.term_slots] = values
    return float(np.mean(problem.cost(full, np.ones(1))))


def write_outputs(
    folder: Path,
    sessions: pd.DataFrame,
    true_states: pd.DataFrame,
    decisions: pd.DataFrame,
    meta: Mapping[str, Any],
) -> None:
    """A simulated session: sessions.csv, true_states.csv, decisions.csv and control.yaml."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_sessions(sessions, folder / SESSIONS_FILE)
        true_states.to_csv(folder / TRUE_STATES_FILE, index=False, float_format="%.17g")
    except OSError as error:
        raise DataError(f"{folder}: cannot write: {error}") from error
    write_decisions(folder, decisions, meta)


def write_decisions(folder: Path, decisions: pd.DataFrame, meta: Mapping[str, Any]) -> None:
    """decisions.csv and control.yaml (a live session writes its sessions.csv as it goes)."""
    from mmm_toolkit.files import write_yaml

    try:
        decisions.to_csv(folder / DECISIONS_FILE, index=False, float_format="%.17g")
        write_yaml(
            folder / "control.yaml", dict(meta), header="A controlled session (mmm control)."
        )
    except OSError as error:
        raise DataError(f"{folder}: cannot write: {error}") from error


def oracle_fit(
    model: CompiledModel,
    theta: FloatArray,
    normalization: Mapping[str, float],
    variants: Sequence[str],
    data: Sequence[Path],
) -> dict[str, Any]:
    """A fit.json document whose fit is a known parameter set (e.g. a simulated truth).

    The controller then uses the true model: the best case a fit can reach, for evaluations.
    """
    values = {pid: float(v) for pid, v in zip(model.parameter_ids, theta, strict=True)}
    return {
        "model": "oracle",
        "variants": list(variants),
        "final_variants": list(variants),
        "strategy": "oracle: the known parameters",
        "seed": None,
        "data": [{"path": str(path)} for path in data],
        "normalization": dict(normalization),
        "parameters_in_input_model": values,
        "ensemble": [{"cost": 0.0, "parameters_in_input_model": values}],
    }
