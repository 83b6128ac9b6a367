"""`mmm fit`: identify a model from one participant's tidy data, simplify it, report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from mmm_toolkit.errors import ParameterError

if TYPE_CHECKING:
    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]

STRATEGY_CHOICES = ("conventional", "A", "B")
OPTIMIZER_CHOICES = ("lm", "trf", "lbfgsb", "de")


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError("a seed is a whole number >= 0")
    return value


def register(subparsers: Subparsers) -> None:
    """Add `fit`."""
    parser = subparsers.add_parser(
        "fit",
        help="fit a model to one participant's data, simplify it, report",
        description="Multi-start identification (strategy conventional, A or B), structural "
        "identifiability, standard errors and the automatic simplification loop. Writes "
        "DIR/fit.json, DIR/model.yaml (the final model), DIR/parameters.yaml and DIR/report.md.",
    )
    parser.add_argument("model", help="model file (YAML) or shipped model name")
    parser.add_argument("data", nargs="+", help="tidy session files of one participant")
    parser.add_argument("--variant", action="append", default=[], metavar="V")
    parser.add_argument("--strategy", choices=STRATEGY_CHOICES, default="B")
    parser.add_argument("--no-simplify", action="store_true", help="keep the model as given")
    parser.add_argument("--starts", type=_positive, metavar="N", help="starts per stage")
    parser.add_argument("--seed", type=_seed, metavar="S", help="default: the model file's")
    parser.add_argument("--optimizer", choices=OPTIMIZER_CHOICES, default="lm")
    parser.add_argument("--split", choices=("authors", "chronological"), default="authors")
    parser.add_argument("--workers", type=_positive, metavar="N", help="local worker processes")
    parser.add_argument("--scheduler", metavar="ADDR", help="a Dask scheduler address")
    parser.add_argument(
        "--prior-penalty",
        action="store_true",
        default=None,
        help="add the model's parameter priors to the cost (MAP); default: the model file's "
        "identification.prior_penalty",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="DIR")
    parser.set_defaults(func=run_fit)


def run_fit(args: argparse.Namespace) -> int:
    from mmm_toolkit.identify.engines import choose_engine, stage_runners
    from mmm_toolkit.identify.fit import FitOptions, fit_participant
    from mmm_toolkit.identify.outputs import write_outputs
    from mmm_toolkit.identify.report import write_report

    if args.workers and args.scheduler:
        raise ParameterError("give --workers or --scheduler, not both")
    options = FitOptions(
        strategy=args.strategy,
        simplify=not args.no_simplify,
        starts=args.starts,
        seed=args.seed,
        optimizer=args.optimizer,
        split=args.split,
        prior_penalty=args.prior_penalty,
    )

    def say(text: str) -> None:
        if not args.quiet:
            print(f"mmm fit: {text}", file=sys.stderr)

    with stage_runners(
        engine=choose_engine(args.workers, args.scheduler),
        workers=args.workers,
        scheduler=args.scheduler,
        # Finished starts are kept here: a rerun of an interrupted fit resumes from them.
        checkpoint_dir=args.output / "checkpoints",
        progress=not args.quiet,
    ) as runner:
        outcome = fit_participant(
            args.model, args.data, args.variant, options, runner=runner, progress=say
        )
    written = [*write_outputs(outcome, args.output), write_report(outcome, args.output)]
    final = outcome.final
    identified = int(final.uncertainty.identified.sum())
    print(
        f"{args.output}: {len(final.uncertainty.ids)} parameters, {identified} identified; "
        f"train MSE {final.mse('train'):.4g}, test MSE {final.mse('test'):.4g}; "
        f"{', '.join(p.name for p in written)}"
    )
    if final.residuals.cost.prior_penalty:
        objective = final.objective("train")
        print(
            f"MAP objective (train) {objective['with_penalty']:.4g} = weighted SSE "
            f"{objective['sse']:.4g} + prior penalty {objective['prior_penalty']:.4g}"
        )
    return 0
