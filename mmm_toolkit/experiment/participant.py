"""One participant of an experiment: training sessions, fit, stability check, session 3.

:func:`run_participant` runs in a worker process; everything it makes is written under the
participant's folder, and its record last of all (``result.json``): a participant whose record
is there and whose design key matches is finished, and a rerun reuses it. An interrupted fit
resumes from the starts it finished (the fit's own checkpoints under ``fit/checkpoints``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmm_toolkit.api import LoadedModel, load_model
from mmm_toolkit.cohort import Cohort, parameter_draw
from mmm_toolkit.control.session import (
    FIT_FILE,
    Fit,
    PolicySettings,
    oracle_fit,
    read_fit,
)
from mmm_toolkit.environment.context import simulation_context
from mmm_toolkit.experiment.arms import (
    SessionThree,
    arm_record,
    reported_variables,
    write_arm,
)
from mmm_toolkit.experiment.design import BEST_FIXED, MBC, RULE, TRUE_MBC, ExperimentDesign
from mmm_toolkit.identify.engines import stage_runners
from mmm_toolkit.identify.fit import FitOptions, FitOutcome, fit_participant
from mmm_toolkit.identify.outputs import final_variants, write_outputs
from mmm_toolkit.identify.strategies import Strategy
from mmm_toolkit.identify.truth_comparison import compare_with_truth
from mmm_toolkit.output import write_text_atomically
from mmm_toolkit.participants import DrawRule, SimulatedParticipant, answer_scales, closed_loop

RESULT_FILE = "result.json"


@dataclass(frozen=True)
class ParticipantJob:
    """Participant `number` (from 1) of the experiment `design`, written under `folder`."""

    design: ExperimentDesign
    key: str
    number: int
    folder: Path


def finished(job: ParticipantJob) -> dict[str, Any] | None:
    """The participant's record if a run of the same design finished it, else None."""
    path = job.folder / RESULT_FILE
    try:
        record: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if record.get("key") == job.key else None


def participant_folder(root: Path, cohort: Cohort, number: int) -> Path:
    return root / cohort.participant_id(number)


def run_participant(job: ParticipantJob) -> dict[str, Any]:
    """Train, fit, check and control participant `job.number`; its record (also written)."""
    started = time.perf_counter()
    design = job.design
    loaded = load_model(design.model, design.variants)
    cohort = make_cohort(design, loaded)
    participant = cohort.simulate(job.number, job.folder.parent)
    home = job.folder
    outcome = _fit(design, loaded, home / "sessions.csv", home / "fit", "B", simplify=True)
    write_outputs(outcome, home / "fit")
    truth = {**participant.truth.parameters(), **participant.truth.thresholds()}
    record: dict[str, Any] = {
        "participant": participant.id,
        "number": job.number,
        "seed": participant.seed,
        "key": job.key,
        # Both arms meet the same simulated person; the order is the study's counterbalancing.
        "order": [MBC, RULE] if job.number % 2 else [RULE, MBC],
        "training": [s.as_dict() for s in participant.summaries],
        "fit": _fit_record(outcome, participant, truth),
        "strategies": _strategies(design, loaded, home, participant, truth),
        "stability": {k: outcome.stability.get(k) for k in ("verdict", "common_lyapunov")},
        "arms": _arms(design, loaded, cohort, participant, home),
    }
    record["seconds"] = round(time.perf_counter() - started, 3)
    write_text_atomically(home / RESULT_FILE, json.dumps(record, indent=2) + "\n")
    return record


def make_cohort(design: ExperimentDesign, loaded: LoadedModel) -> Cohort:
    """The experiment's cohort: participant n is participant n of `mmm simulate-cohort`."""
    found = simulation_context(loaded.spec)
    context, environment, protocol = found.name, found.environment, found.protocol
    model = loaded.compile()
    return Cohort(
        design.model,
        design.variants,
        design.seed,
        design.participants,
        context,
        protocol,
        None,
        environment,
        model,
        answer_scales(loaded.spec, model),
        rule=DrawRule(draw=parameter_draw(design.draw, model)),
    )


def _fit(
    design: ExperimentDesign,
    loaded: LoadedModel,
    data: Path,
    out: Path,
    strategy: Strategy,
    *,
    simplify: bool,
) -> FitOutcome:
    options = FitOptions(strategy=strategy, simplify=simplify, starts=design.starts)
    with stage_runners(checkpoint_dir=out / "checkpoints") as runner:
        return fit_participant(loaded.source, [data], design.variants, options, runner=runner)


def _fit_record(
    outcome: FitOutcome, participant: SimulatedParticipant, truth: dict[str, float]
) -> dict[str, Any]:
    comparison = compare_with_truth(outcome, {"parameters": truth}, participant.true_states)
    final = outcome.final
    return {
        "strategy": outcome.options.strategy,
        "simplified": outcome.options.simplify,
        "final_variants": final_variants(outcome),
        "n_parameters": len(final.uncertainty.ids),
        "share_algorithm1": float(final.uncertainty.algorithm1.mean()),
        **{k: v for k, v in comparison.items() if k != "participant"},
    }


def _strategies(
    design: ExperimentDesign,
    loaded: LoadedModel,
    home: Path,
    participant: SimulatedParticipant,
    truth: dict[str, float],
) -> dict[str, Any]:
    """The further strategies, fitted without simplification, for the per-strategy tables."""
    records: dict[str, Any] = {}
    for strategy in design.strategies:
        out = home / f"fit_{strategy}"
        outcome = _fit(design, loaded, home / "sessions.csv", out, strategy, simplify=False)
        comparison = compare_with_truth(outcome, {"parameters": truth}, participant.true_states)
        records[strategy] = {
            "train_mse": comparison["train_mse"],
            "test_mse": comparison["test_mse"],
            "share_identified": comparison["share_identified"],
            "share_algorithm1": float(outcome.final.uncertainty.algorithm1.mean()),
            "wall_s": outcome.wall_s,
        }
    return records


def _arms(
    design: ExperimentDesign,
    loaded: LoadedModel,
    cohort: Cohort,
    participant: SimulatedParticipant,
    home: Path,
) -> dict[str, Any]:
    session, _ = simulation_context(loaded.spec).control_session(loaded.spec, None)
    three = SessionThree(
        loaded,
        participant.truth,
        cohort.protocol,
        closed_loop(cohort.environment),
        cohort.scales,
        session,
        participant.id,
        participant.seed,
    )
    variables = reported_variables(cohort.model)
    fitted, seed = read_fit(home / "fit"), participant.seed
    runs = [
        (MBC, fitted, PolicySettings("mbc", design.horizon, seed=seed)),
        (RULE, fitted, PolicySettings("rule", seed=seed)),
    ]
    if design.extra_horizon:
        longer = PolicySettings("mbc", design.extra_horizon, seed=seed)
        runs.append((f"mbc_h{design.extra_horizon}", fitted, longer))
    if design.robust:
        runs.append(
            ("mbc_robust", fitted, PolicySettings("mbc", design.horizon, "mean", seed=seed))
        )
    if design.oracles:
        oracle = _oracle(loaded, participant, home)
        runs.append((TRUE_MBC, oracle, PolicySettings("mbc", design.horizon, seed=seed)))
    arms: dict[str, Any] = {}
    for name, fit, settings in runs:
        policy, problem = three.policy(fit, settings)
        controlled = three.play(name, policy, problem)
        write_arm(home / "session3" / name, controlled, {"arm": name, "fitted": str(fit.path)})
        arms[name] = arm_record(controlled, variables)
    if design.oracles:
        controlled, extra = three.best_fixed()
        write_arm(home / "session3" / BEST_FIXED, controlled, {"arm": BEST_FIXED, **extra})
        arms[BEST_FIXED] = arm_record(controlled, variables) | extra
    return arms


def _oracle(loaded: LoadedModel, participant: SimulatedParticipant, home: Path) -> Fit:
    """A fit whose parameters are the participant's truth: the true-model controller's."""
    truth = participant.truth
    document = oracle_fit(
        truth.model, truth.theta, truth.normalization, loaded.variants, [home / "sessions.csv"]
    )
    folder = home / "oracle"
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomically(folder / FIT_FILE, json.dumps(document, indent=2) + "\n")
    return read_fit(folder)
