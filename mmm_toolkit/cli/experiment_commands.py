"""`mmm experiment`: the study in silico, from training sessions to the comparison in session 3."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from mmm_toolkit.cli.cohort_commands import count_argument, seed_argument
from mmm_toolkit.errors import ParameterError

if TYPE_CHECKING:
    from mmm_toolkit.identify.strategies import Strategy

    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]


def register(subparsers: Subparsers) -> None:
    """Add `experiment`."""
    parser = subparsers.add_parser(
        "experiment",
        help="the study in silico: train, fit, check, then the controller against the baseline",
        description="Per simulated participant: its two training sessions, the fit (Approach B "
        "with automatic simplification), the stability check, and session 3 from the same "
        "ground truth with the model-based controller and the rule-based robot (and the "
        "oracles: the controller with the true model, the best fixed policy in hindsight). "
        "Writes DIR/summary.json, DIR/report.md with figures and DIR/participants/<id>/; a "
        "rerun resumes from the participants finished.",
    )
    parser.add_argument("model", help="model file (YAML) or shipped model name")
    parser.add_argument("--variant", action="append", default=[], metavar="V")
    parser.add_argument("--participants", required=True, type=count_argument, metavar="N")
    parser.add_argument("--seed", required=True, type=seed_argument, metavar="S")
    parser.add_argument("--starts", type=count_argument, metavar="N", help="fit starts per stage")
    parser.add_argument("--horizon", type=count_argument, default=1, metavar="N")
    parser.add_argument(
        "--extra-horizon", type=count_argument, metavar="N", help="an arm at this horizon too"
    )
    parser.add_argument("--robust", action="store_true", help="an arm over the fit's ensemble")
    parser.add_argument("--no-oracles", action="store_true", help="skip the oracle arms")
    parser.add_argument(
        "--strategies",
        default="",
        metavar="S,S",
        help="further strategies fitted for the per-strategy tables (conventional,A,B)",
    )
    parser.add_argument(
        "--draw",
        choices=("prior", "uniform"),
        help="the ground truths' parameters: from the model's priors (default when it declares "
        "them) or uniform within their bounds",
    )
    parser.add_argument("--workers", type=count_argument, metavar="N", help="worker processes")
    parser.add_argument("--scheduler", metavar="ADDR", help="a Dask scheduler address")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="DIR")
    parser.set_defaults(func=run_experiment_command)


def _strategies(text: str) -> tuple[Strategy, ...]:
    from mmm_toolkit.identify.strategies import STRATEGIES

    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in STRATEGIES]
    if unknown:
        raise ParameterError(f"--strategies: unknown {unknown} (use {', '.join(STRATEGIES)})")
    return tuple(s for n in names for s in STRATEGIES if s == n)


def run_experiment_command(args: argparse.Namespace) -> int:
    from mmm_toolkit.experiment.design import ExperimentDesign
    from mmm_toolkit.experiment.report import write_report
    from mmm_toolkit.experiment.run import Engine, run_experiment
    from mmm_toolkit.identify.engines import choose_engine

    if args.workers and args.scheduler:
        raise ParameterError("give --workers or --scheduler, not both")
    design = ExperimentDesign(
        args.model,
        tuple(args.variant),
        args.participants,
        args.seed,
        starts=args.starts,
        horizon=args.horizon,
        extra_horizon=args.extra_horizon or 0,
        robust=args.robust,
        oracles=not args.no_oracles,
        strategies=_strategies(args.strategies),
        draw=args.draw,
    )

    def say(text: str) -> None:
        if not args.quiet:
            print(f"mmm experiment: {text}", file=sys.stderr, flush=True)

    engine = Engine(choose_engine(args.workers, args.scheduler), args.workers, args.scheduler)
    say(f"{args.participants} participants on {engine.name} ({args.workers or 1} worker(s))")
    summary = run_experiment(design, args.output, engine, progress=not args.quiet, say=say)
    report = write_report(summary, args.output)
    cost = summary["variables"]["J"]
    p = cost["p_value"]
    print(
        f"{report}: J {cost['mbc_mean']:.3f} with the controller, {cost['rule_mean']:.3f} with "
        f"the rule-based robot (difference {cost['difference_pct']:.2f}%, p "
        f"{'n/a' if p is None else f'{p:.3g}'}, lower for {cost['lower_for']} of "
        f"{args.participants})"
    )
    return 0
