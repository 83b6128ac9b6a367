"""`mmm control`: a session in which the robot follows a controller or a baseline."""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mmm_toolkit import __version__
from mmm_toolkit.cli.cohort_commands import count_argument, seed_argument
from mmm_toolkit.control.problem import ControlProblem
from mmm_toolkit.errors import ContextError, OutputError

if TYPE_CHECKING:
    from mmm_toolkit.api import LoadedModel
    from mmm_toolkit.control.policies import Policy
    from mmm_toolkit.control.robots import Robot
    from mmm_toolkit.control.session import Fit
    from mmm_toolkit.control.session_file import ControlSessionFile
    from mmm_toolkit.environment.context import SimulationContext
    from mmm_toolkit.participants import ClosedLoopEnvironment
    from mmm_toolkit.protocol import Protocol

    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]


def register(subparsers: Subparsers) -> None:
    """Add `control`."""
    parser = subparsers.add_parser(
        "control",
        help="run a session in which the robot follows a controller (or a baseline)",
        description="A controlled session (the study's session 3) with a simulated participant "
        "(--truth) or a person in the terminal (--live). The model-based controller uses the "
        "fit in DIR (its fit.json: variants, parameters, normalization, training data). "
        "Writes OUT/sessions.csv (tidy data), OUT/decisions.csv, OUT/control.yaml and, when "
        "simulated, OUT/true_states.csv.",
    )
    parser.add_argument("file", help="model file (YAML), as given to mmm fit")
    parser.add_argument("--fitted", required=True, type=Path, metavar="DIR", help="mmm fit -o DIR")
    parser.add_argument(
        "--controller",
        choices=("mbc", "rule", "random", "protocol"),
        default="mbc",
        help="mbc (default): model-based; rule: the authors' rule-based robot; random: "
        "uniform over the candidates; protocol: the training protocol's plan",
    )
    parser.add_argument("--horizon", type=count_argument, default=1, metavar="N")
    parser.add_argument("--beam", type=count_argument, default=64, metavar="W")
    parser.add_argument(
        "--robust",
        choices=("mean", "worst"),
        help="score over the fit's ensemble of parameter sets (default: the best fit only)",
    )
    who = parser.add_mutually_exclusive_group(required=True)
    who.add_argument("--truth", type=Path, metavar="TRUTH.yaml", help="a simulated participant")
    who.add_argument("--live", action="store_true", help="a person in the terminal")
    parser.add_argument("--robot", choices=("console", "naoqi"), help="robot adapter")
    parser.add_argument(
        "--seed", type=seed_argument, default=0, metavar="S", help="policy seed (0)"
    )
    parser.add_argument("--participant", default="p01", help="participant id (--live)")
    parser.add_argument("--session-file", type=Path, metavar="F.yaml", help="session limits")
    parser.add_argument("-o", "--output", required=True, type=Path, metavar="OUT")
    parser.set_defaults(func=run_control)


def run_control(args: argparse.Namespace) -> int:
    from mmm_toolkit.api import load_model
    from mmm_toolkit.control.embodied import RobotPolicy
    from mmm_toolkit.control.session import PolicySettings, make_policy, read_fit
    from mmm_toolkit.environment.context import simulation_context
    from mmm_toolkit.participants import closed_loop

    fit = read_fit(args.fitted)
    loaded = load_model(args.file, fit.variants)
    found = simulation_context(loaded.spec)
    environment, protocol = found.environment, found.protocol
    session, source = found.control_session(loaded.spec, args.session_file)
    settings = PolicySettings(args.controller, args.horizon, args.robust, args.beam, args.seed)
    policy, problem = make_policy(loaded, fit, settings, session, protocol)
    meta = _meta(args, fit, session.session, source)
    robot = _robot(args.robot)
    if robot is not None:
        policy = RobotPolicy(policy, problem, robot)
    started = time.perf_counter()
    try:
        if args.live:
            return _live(args, loaded, found, policy, problem, session, meta)
        run = _Run(args, fit, policy, problem, session, closed_loop(environment), protocol, meta)
        return _simulated(run, started)
    finally:
        if robot is not None:
            robot.close()


def _meta(args: argparse.Namespace, fit: Fit, session: int, source: str) -> dict[str, Any]:
    """The settings of the run, for control.yaml."""
    return {
        "tool": f"mmm-toolkit {__version__}",
        "model": str(args.file),
        "variants": list(fit.variants),
        "fitted": str(args.fitted),
        "controller": args.controller,
        "horizon": args.horizon,
        "beam": args.beam,
        "robust": args.robust or "none (the best fit)",
        "seed": args.seed,
        "session": session,
        "session_file": source,
        "robot": args.robot or "none",
    }


def _robot(name: str | None) -> Robot | None:
    from mmm_toolkit.control.robots import make_robot

    return None if name is None else make_robot(name)


@dataclass(frozen=True)
class _Run:
    """What a simulated session needs."""

    args: argparse.Namespace
    fit: Fit
    policy: Policy
    problem: ControlProblem
    session: ControlSessionFile
    environment: ClosedLoopEnvironment
    protocol: Protocol
    meta: dict[str, Any]


def _simulated(run: _Run, started: float) -> int:
    from mmm_toolkit.api import load_model
    from mmm_toolkit.control.session import write_outputs
    from mmm_toolkit.control.simulated import play_controlled
    from mmm_toolkit.participants import answer_scales, read_truth

    args = run.args
    document = _truth_document(args.truth)
    truth_model = load_model(args.file, document.get("variants", list(run.fit.variants)))
    model = truth_model.compile()
    seed = int(document.get("seed", 0))
    controlled = play_controlled(
        truth_model.spec,
        read_truth(args.truth, model),
        run.policy,
        run.problem,
        run.protocol,
        run.environment,
        answer_scales(truth_model.spec, model),
        session=run.session.session,
        participant=str(document.get("participant", "sim")),
        seed=seed,
        label=f"control:{args.controller}:{args.seed}",
    )
    meta = run.meta | {
        "truth": str(args.truth),
        "participant_seed": seed,
        "initial_state": controlled.initial_state,
        "summary": {
            **controlled.summary(),
            "seconds": round(time.perf_counter() - started, 3),
        },
    }
    played = controlled.played
    write_outputs(args.output, played.sessions, played.true_states, controlled.decisions, meta)
    s = meta["summary"]
    print(
        f"{args.output}: {args.controller}, {s['episodes']} episodes, {s['data_points']} data "
        f"points, ended by {s['ended_by']}, mean true cost {s['mean_true_cost']:.4f}"
    )
    return 0


def _truth_document(path: Path) -> dict[str, Any]:
    import yaml

    from mmm_toolkit.errors import DataError

    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as error:
        raise DataError(f"{path}: cannot read the ground truth: {error}") from error
    if not isinstance(document, dict):
        raise DataError(f"{path}: not a ground truth file (truth.yaml of mmm simulate-cohort)")
    return document


def _live(
    args: argparse.Namespace,
    loaded: LoadedModel,
    found: SimulationContext,
    policy: Policy,
    problem: ControlProblem,
    session: ControlSessionFile,
    meta: dict[str, Any],
) -> int:
    """A person in the terminal: the declared session, or ``contexts.<name>.terminal``."""
    from mmm_toolkit.control.session import SESSIONS_FILE, decision_table, write_decisions

    terminal = _terminal(found)
    out: Path = args.output
    sessions = out / SESSIONS_FILE
    if sessions.exists():
        raise OutputError(f"{sessions} exists; choose another output folder")
    out.mkdir(parents=True, exist_ok=True)
    outcome, rows = terminal.controlled_session(
        loaded.spec,
        found.protocol,
        policy,
        participant=args.participant,
        session=session.session,
        out=sessions,
        seed=args.seed,
    )
    decisions = decision_table(problem, getattr(policy, "decisions", []))
    meta |= {"participant": args.participant, "outcome": str(outcome), "rows": rows}
    write_decisions(out, decisions, meta)
    print(f"{out}: {rows} rows, {decisions['decision'].nunique()} decisions, {outcome}")
    return 0


def _terminal(found: SimulationContext) -> Any:
    """The module whose ``controlled_session`` runs a live session in this context."""
    if found.declared:
        return import_module("mmm_toolkit.environment.terminal")
    try:
        return import_module(f"mmm_toolkit.contexts.{found.name}.terminal")
    except ModuleNotFoundError:
        raise ContextError(f"context '{found.name}' has no live terminal session") from None
