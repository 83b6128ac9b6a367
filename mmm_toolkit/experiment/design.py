"""The design of an in-silico experiment: what every participant of it goes through."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from mmm_toolkit import __version__
from mmm_toolkit.identify.checkpoint import fingerprint
from mmm_toolkit.identify.strategies import Strategy
from mmm_toolkit.spec.loader import resolve_model

#: The session-3 arms every participant plays: the fitted model's controller and the baseline.
MBC, RULE = "mbc", "rule"
#: The oracles: the controller with the true model, the best fixed candidate in hindsight.
TRUE_MBC, BEST_FIXED = "true_mbc", "best_fixed"


@dataclass(frozen=True)
class ExperimentDesign:
    """The participants (cohort seed, count), their fit and the session-3 arms.

    starts: the fit's starts per stage (None: the model file's identification section);
    horizon: the controllers' look-ahead in decisions; extra_horizon: a further arm with the
    fitted model at this horizon (0: none); robust: a further arm scoring over the fit's
    ensemble (mean); oracles: the true-model controller and the best fixed policy too;
    strategies: further identification strategies fitted (without simplification) for the
    per-strategy comparison, beside Approach B with simplification which the controller uses;
    draw: how the ground truths' parameters are drawn (`prior`, `uniform`; None: from the
    priors when the model declares them).
    """

    model: str
    variants: tuple[str, ...]
    participants: int
    seed: int
    starts: int | None = None
    horizon: int = 1
    extra_horizon: int = 0
    robust: bool = False
    oracles: bool = True
    strategies: tuple[Strategy, ...] = ()
    draw: str | None = None

    def as_dict(self) -> dict[str, Any]:
        document = asdict(self)
        document["variants"] = list(self.variants)
        document["strategies"] = list(self.strategies)
        return document

    def key(self) -> str:
        """What a finished participant's checkpoint must match to be reused."""
        fields = {k: v for k, v in self.as_dict().items() if k != "participants"}
        return fingerprint(resolve_model(self.model).read_bytes(), fields, __version__)

    def arms(self) -> list[str]:
        """Every session-3 arm, the two compared first."""
        names = [MBC, RULE]
        if self.extra_horizon:
            names.append(f"mbc_h{self.extra_horizon}")
        if self.robust:
            names.append("mbc_robust")
        if self.oracles:
            names += [TRUE_MBC, BEST_FIXED]
        return names
