"""`mmm simulate-cohort`: simulated participants with known ground truths, in the tidy format."""

from __future__ import annotations

import argparse
import re
import time
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mmm_toolkit import __version__
from mmm_toolkit.errors import ContextError, DataError, OutputError

if TYPE_CHECKING:
    from mmm_toolkit.compile.model import CompiledModel
    from mmm_toolkit.data.sessions import Scale
    from mmm_toolkit.participants import (
        AnswerModel,
        DrawRule,
        Environment,
        ParameterDraw,
        SimulatedParticipant,
    )
    from mmm_toolkit.protocol import Protocol

    # Generic only to type checkers; argparse's class cannot be subscripted at run time.
    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]

COHORT_FILE = "cohort.yaml"
_CONTEXT_NAME = re.compile(r"[a-z_][a-z0-9_]*")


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
    parser.add_argument("--context", help="context plug-in (default: the model's model.context)")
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


def load_context(name: str) -> tuple[Environment, Protocol]:
    """The environment and default protocol of `mmm_toolkit.contexts.<name>.simulation`."""
    if not _CONTEXT_NAME.fullmatch(name):
        raise ContextError(f"'{name}' is not a context name (lower-case letters, digits, _)")
    module_name = f"mmm_toolkit.contexts.{name}.simulation"
    try:
        module = import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is None or not module_name.startswith(error.name):
            raise
        raise ContextError(
            f"context '{name}' has no simulated participants ({module_name} not found)"
        ) from None
    factory, protocol = (
        getattr(module, "environment", None),
        getattr(module, "default_protocol", None),
    )
    if not (callable(factory) and callable(protocol)):
        raise ContextError(f"{module_name} lacks environment() and default_protocol()")
    return factory(), protocol()


def run_simulate_cohort(args: argparse.Namespace) -> int:
    from mmm_toolkit.api import load_model
    from mmm_toolkit.participants import AnswerModel, DrawRule, answer_scales, unused_protocol_ids
    from mmm_toolkit.protocol import load_protocol

    loaded = load_model(args.file, args.variant)
    context = args.context or loaded.spec.model.context
    if not context:
        raise ContextError(f"{args.file}: the model names no model.context; give --context")
    environment, protocol = load_context(context)
    if args.protocol:
        protocol = load_protocol(args.protocol)
    model = loaded.compile()
    for variable_id in unused_protocol_ids(protocol, model):
        print(f"note: the protocol names '{variable_id}', which model '{model.name}' lacks")
    cohort = _Cohort(
        args,
        context,
        protocol,
        environment,
        model,
        answer_scales(loaded.spec, model),
        AnswerModel(args.answer_sd),
        DrawRule(draw=parameter_draw(args.draw, model)),
    )
    started = time.perf_counter()
    participants = [cohort.simulate(n) for n in range(1, args.participants + 1)]
    seconds = time.perf_counter() - started
    _write_cohort(cohort, participants, seconds)
    _print_summary(args.output, participants, seconds)
    return 0


def parameter_draw(choice: str | None, model: CompiledModel) -> ParameterDraw:
    """The draw of step 2: the choice, else `prior` when the model declares priors."""
    from mmm_toolkit.priors import ModelPriors

    has_priors = len(ModelPriors.of(model)) > 0
    if choice == "prior" and not has_priors:
        print(f"note: model '{model.name}' declares no priors: every parameter is drawn uniformly")
    return "prior" if choice != "uniform" and has_priors else "uniform"


@dataclass(frozen=True)
class _Cohort:
    """Everything the participants of one cohort share, and how to record it."""

    args: argparse.Namespace
    context: str
    protocol: Protocol
    environment: Environment
    model: CompiledModel
    scales: dict[str, Scale]
    answers: AnswerModel
    rule: DrawRule

    def participant_id(self, number: int) -> str:
        width = max(3, len(str(self.args.participants)))
        return f"sim{number:0{width}d}"

    def meta(self) -> dict[str, Any]:
        args = self.args
        return {
            "cohort_seed": args.seed,
            "model": str(args.file),
            "variants": list(args.variant),
            "context": self.context,
            "protocol": self.protocol.name,
            "protocol_file": str(args.protocol) if args.protocol else f"{self.context} default",
            "answer_noise_sd": self.answers.noise_sd,
            "parameter_draw": self.rule.draw,
            "tool": f"mmm-toolkit {__version__}",
        }

    def simulate(self, number: int) -> SimulatedParticipant:
        """Draw, play, check and write participant `number` (from 1)."""
        from mmm_toolkit.data.sessions import validate_sessions
        from mmm_toolkit.errors import Severity
        from mmm_toolkit.participants import (
            draw_ground_truth,
            participant_seed,
            simulate_participant,
            write_participant,
        )

        args = self.args
        seed = participant_seed(args.seed, number)
        pid = self.participant_id(number)
        truth, report = draw_ground_truth(
            self.model, self.protocol, self.environment, seed, self.rule
        )
        participant = simulate_participant(
            truth,
            self.protocol,
            self.environment,
            self.scales,
            participant=pid,
            seed=seed,
            answers=self.answers,
            normalization=args.normalization,
            label=f"sim:{args.seed}:{number}",
        )
        problems = validate_sessions(participant.sessions, pid)
        errors = [p for p in problems if p.severity is Severity.ERROR]
        if errors:  # a bug of the context or of this tool, not of the user's input
            raise DataError(f"participant {pid}: invalid tidy data: {errors[0].as_text()}")
        meta = {**self.meta(), "participant_number": number, "draw": report.as_dict()}
        write_participant(participant, args.output, meta)
        return participant


def _write_cohort(
    cohort: _Cohort, participants: list[SimulatedParticipant], seconds: float
) -> None:
    from mmm_toolkit.files import write_yaml

    args = cohort.args
    document = {
        **cohort.meta(),
        "seed": args.seed,
        "participant_seed": "SeedSequence([seed, number]).generate_state(1)[0], number from 1",
        "draw_rule": cohort.rule.as_dict(),
        "normalization_rule": args.normalization,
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
    path = args.output / COHORT_FILE
    header = f"A simulated cohort (mmm simulate-cohort, seed {args.seed})."
    try:
        args.output.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(f"{args.output}: cannot be made ({error.strerror or error})") from None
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
