"""An experiment from its design to summary.json and report.md.

Participants run on the chosen engine (this process, local worker processes or a Dask
cluster); each finished one is written at once (its ``result.json``) and reused by a rerun of
the same design, so an interrupted experiment loses at most the participants in progress.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mmm_toolkit import __version__
from mmm_toolkit.api import load_model
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.errors import OutputError
from mmm_toolkit.experiment.arms import reported_variables
from mmm_toolkit.experiment.design import ExperimentDesign
from mmm_toolkit.experiment.participant import (
    ParticipantJob,
    finished,
    make_cohort,
    run_participant,
)
from mmm_toolkit.experiment.summary import summarize
from mmm_toolkit.identify.engines import EngineName, map_participants
from mmm_toolkit.output import write_text_atomically

SUMMARY_FILE, PARTICIPANTS_FOLDER = "summary.json", "participants"
#: The measured states whose trajectories the report draws.
TRAJECTORY_KINDS = ("belief.", "goal.", "emotion.")


@dataclass(frozen=True)
class Engine:
    """Where the participants run (see :func:`~mmm_toolkit.identify.engines.open_workers`)."""

    name: EngineName = "serial"
    workers: int | None = None
    scheduler: str | None = None


def run_experiment(
    design: ExperimentDesign,
    output: Path,
    engine: Engine = Engine(),
    *,
    progress: bool = False,
    say: Callable[[str], None] = lambda _: None,
) -> dict[str, Any]:
    """Run (or resume) the experiment into `output`; its summary (also summary.json)."""
    started = time.perf_counter()
    loaded = load_model(design.model, design.variants)  # a bad model fails before any work
    cohort = make_cohort(design, loaded)
    model = cohort.model
    key = design.key()
    root = output / PARTICIPANTS_FOLDER
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{root}: cannot be made ({error.strerror or error})") from None
    jobs = [
        ParticipantJob(design, key, n, root / cohort.participant_id(n))
        for n in range(1, design.participants + 1)
    ]
    records = {job.number: r for job in jobs if (r := finished(job)) is not None}
    todo = [job for job in jobs if job.number not in records]
    if len(todo) < len(jobs):
        say(f"{len(jobs) - len(todo)} of {len(jobs)} participants finished before: reused")

    def done(job: ParticipantJob, record: dict[str, Any]) -> None:
        arms = record["arms"]
        say(
            f"{record['participant']} done in {record['seconds']:.0f} s: J mbc "
            f"{arms['mbc']['J']:.3f}, rule {arms['rule']['J']:.3f}"
        )

    results = map_participants(
        run_participant,
        todo,
        engine=engine.name,
        workers=engine.workers,
        scheduler=engine.scheduler,
        progress=progress,
        finished=done,
    )
    for job, record in zip(todo, results, strict=True):
        records[job.number] = record
    ordered = [records[job.number] for job in jobs]
    summary = {
        "model": design.model,
        "variants": list(design.variants),
        "seed": design.seed,
        "context": cohort.context,
        "parameter_draw": cohort.rule.draw,
        "participant_seeds": [r["seed"] for r in ordered],
        "design": design.as_dict(),
        "tool": f"mmm-toolkit {__version__}",
        "reported": reported_variables(model, TRAJECTORY_KINDS),
        "control_inputs": list(ControlProblem.from_spec(loaded.spec, model).candidate_ids),
        **summarize(ordered, reported_variables(model), design.arms()),
        "seconds": round(time.perf_counter() - started, 3),
    }
    write_text_atomically(output / SUMMARY_FILE, json.dumps(summary, indent=2) + "\n")
    return summary
