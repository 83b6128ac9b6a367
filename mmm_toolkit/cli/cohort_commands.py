"""`mmm simulate-cohort`: simulated participants with known ground truths, in the tidy format."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING

from mmm_toolkit.errors import OutputError

if TYPE_CHECKING:
    from mmm_toolkit.cohort import Cohort
    from mmm_toolkit.participants import SimulatedParticipant

    # Generic only to type checkers; argparse's class cannot be subscripted at run time.
    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]

COHORT_FILE = "cohort.yaml"


def register(subparsers: Subparsers) -> None:
    """Add `simulate-cohort`."""
    parser = subparsers.add_parser(
        "simulate-cohort",
        help="simulate participants of a study protocol, with their ground truths",
        description="Draw ground truths of a model (seeded), play them through a study protocol "
        "in the model's context and write per participant DIR/<pid>/sessions.csv (tidy data), "
        "truth.yaml and true_states.csv, and DIR/cohort.yaml.",
    )
    parser.add_argument("file", help="model file (YAML) or shipped model name")
    parser.add_argument(
        "--variant", action="append", default=[], metavar="V", help="variant (repeatable)"
    )
    parser.add_argument("--participants", required=True, type=count_argument, metavar="N")
    parser.add_argument(
        "--seed", required=True, type=seed_argument, metavar="S", help="cohort seed >= 0"
    )
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="DIR")
    parser.add_argument(
        "--protocol", type=Path, metavar="P.yaml", help="protocol file (default: the context's)"
    )
    parser.add_argument(
        "--context",
        help="context plug-in (default: the model's environment section, else model.context)",
    )
    parser.add_argument(
        "--answer-sd",
        type=float,
        default=0.1,
        metavar="SD",
        help="sd of the answer noise on the [-1, 1] scale (default 0.1)",
    )
    parser.add_argument(
        "--normalization",
        choices=("data_maxima", "fixed"),
        default="data_maxima",
        help="data_maxima (default): the study's rule, the maxima of each participant's data; "
        "fixed: the maxima of the typical sessions of the draw",
    )
    parser.add_argument(
        "--draw",
        choices=("prior", "uniform"),
        help="prior (default when the model declares priors): parameters with a prior drawn "
        "from it; uniform: every parameter uniform within its bounds",
    )
    parser.set_defaults(func=run_simulate_cohort)


def count_argument(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a count >= 1, got {text}")
    return value


def seed_argument(text: str) -> int:
    """An argparse type: a seed >= 0."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a seed >= 0, got {text}")
    return value


def run_simulate_cohort(args: argparse.Namespace) -> int:
    from mmm_toolkit.api import load_model
    from mmm_toolkit.cohort import Cohort, parameter_draw
    from mmm_toolkit.environment.context import simulation_context
    from mmm_toolkit.participants import AnswerModel, DrawRule, answer_scales, unused_protocol_ids
    from mmm_toolkit.protocol import load_protocol

    loaded = load_model(args.file, args.variant)
    found = simulation_context(loaded.spec, args.context)
    context, environment, protocol = found.name, found.environment, found.protocol
    if args.protocol:
        protocol = load_protocol(args.protocol)
    model = loaded.compile()
    for variable_id in unused_protocol_ids(protocol, model):
        print(f"note: the protocol names '{variable_id}', which model '{model.name}' lacks")
    cohort = Cohort(
        str(args.file),
        tuple(args.variant),
        args.seed,
        args.participants,
        context,
        protocol,
        str(args.protocol) if args.protocol else None,
        environment,
        model,
        answer_scales(loaded.spec, model),
        AnswerModel(args.answer_sd),
        DrawRule(draw=parameter_draw(args.draw, model, print)),
        normalization=args.normalization,
    )
    started = time.perf_counter()
    participants = [cohort.simulate(n, args.output) for n in range(1, args.participants + 1)]
    seconds = time.perf_counter() - started
    _write_cohort(cohort, args.output, participants, seconds)
    _print_summary(args.output, participants, seconds)
    return 0


def _write_cohort(
    cohort: Cohort, output: Path, participants: list[SimulatedParticipant], seconds: float
) -> None:
    from mmm_toolkit.files import write_yaml

    document = {
        **cohort.meta(),
        "seed": cohort.seed,
        "participant_seed": "SeedSequence([seed, number]).generate_state(1)[0], number from 1",
        "draw_rule": cohort.rule.as_dict(),
        "normalization_rule": cohort.normalization,
        "participants": [
            {
                "id": p.id,
                "seed": p.seed,
                "data_points": sum(s.data_points for s in p.summaries),
                "sessions_quit": [s.session for s in p.summaries if s.ended_by == "quit"],
                "normalization_matches_data": p.normalization_matches_data,
            }
            for p in participants
        ],
        "seconds": round(seconds, 3),
    }
    path = output / COHORT_FILE
    header = f"A simulated cohort (mmm simulate-cohort, seed {cohort.seed})."
    try:
        output.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{output}: cannot be made ({error.strerror or error})") from None
    write_yaml(path, document, header=header)


def _print_summary(output: Path, participants: list[SimulatedParticipant], seconds: float) -> None:
    sessions = [s for p in participants for s in p.summaries]
    points = sum(s.data_points for s in sessions)
    quits = sum(s.ended_by == "quit" for s in sessions)
    cycles = sum(not p.normalization_matches_data for p in participants)
    print(
        f"{output}: {len(participants)} participants, {len(sessions)} sessions "
        f"({quits} ended by quit), {points} data points in {seconds:.2f} s"
    )
    if cycles:
        print(
            f"note: for {cycles} participant(s) the normalization differs from the maxima of "
            "their data (no fixed point); truth.yaml has the one the data were made with"
        )
