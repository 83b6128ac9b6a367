"""A cohort of simulated participants: what they share, and one participant drawn and written.

`mmm simulate-cohort` and `mmm experiment` draw their participants here, so participant
number n of a cohort seed is the same ground truth and the same sessions in both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mmm_toolkit import __version__
from mmm_toolkit.compile.model import CompiledModel
from mmm_toolkit.data.sessions import Scale, validate_sessions
from mmm_toolkit.errors import DataError, Severity
from mmm_toolkit.participants import (
    AnswerModel,
    DrawRule,
    Environment,
    NormalizationRule,
    ParameterDraw,
    SimulatedParticipant,
    draw_ground_truth,
    participant_seed,
    simulate_participant,
    write_participant,
)
from mmm_toolkit.priors import ModelPriors
from mmm_toolkit.protocol import Protocol


def parameter_draw(
    choice: str | None, model: CompiledModel, say: Callable[[str], object] = lambda _: None
) -> ParameterDraw:
    """The draw of step 2: the choice, else `prior` when the model declares priors."""
    has_priors = len(ModelPriors.of(model)) > 0
    if choice == "prior" and not has_priors:
        say(f"note: model '{model.name}' declares no priors: every parameter is drawn uniformly")
    return "prior" if choice != "uniform" and has_priors else "uniform"


@dataclass(frozen=True)
class Cohort:
    """Everything the participants of one cohort share, and how to record it."""

    model_path: str
    variants: tuple[str, ...]
    seed: int
    size: int
    context: str
    protocol: Protocol
    protocol_file: str | None
    environment: Environment
    model: CompiledModel
    scales: dict[str, Scale]
    answers: AnswerModel = field(default_factory=AnswerModel)
    rule: DrawRule = field(default_factory=DrawRule)
    normalization: NormalizationRule = "data_maxima"

    def participant_id(self, number: int) -> str:
        width = max(3, len(str(self.size)))
        return f"sim{number:0{width}d}"

    def meta(self) -> dict[str, Any]:
        return {
            "cohort_seed": self.seed,
            "model": self.model_path,
            "variants": list(self.variants),
            "context": self.context,
            "protocol": self.protocol.name,
            "protocol_file": self.protocol_file or f"{self.context} default",
            "answer_noise_sd": self.answers.noise_sd,
            "parameter_draw": self.rule.draw,
            "tool": f"mmm-toolkit {__version__}",
        }

    def simulate(self, number: int, output: Path) -> SimulatedParticipant:
        """Draw, play, check and write participant `number` (from 1) into output/<id>."""
        seed = participant_seed(self.seed, number)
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
            normalization=self.normalization,
            label=f"sim:{self.seed}:{number}",
        )
        problems = validate_sessions(participant.sessions, pid)
        errors = [p for p in problems if p.severity is Severity.ERROR]
        if errors:  # a bug of the context or of this tool, not of the user's input
            raise DataError(f"participant {pid}: invalid tidy data: {errors[0].as_text()}")
        meta = {**self.meta(), "participant_number": number, "draw": report.as_dict()}
        write_participant(participant, output, meta)
        return participant
