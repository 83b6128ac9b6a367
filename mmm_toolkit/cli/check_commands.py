"""`mmm check`: stability of a model under one parameter set (exit 0 stable, 1 unstable)."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from mmm_toolkit.cli.model_commands import _add_format_option, _add_variant_option
from mmm_toolkit.errors import InputUnreadableError, MMMError

if TYPE_CHECKING:
    from mmm_toolkit.control.stability import StabilityReport

    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]

#: Exit codes: stable, unstable; an input that cannot be used is 2 (InputUnreadableError).
EXIT_STABLE, EXIT_UNSTABLE = 0, 1


def register(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "check",
        help="stability of a model under a parameter set: per-mode spectral radii, "
        "reachable modes, a Lyapunov certificate",
        description="Stability of the model's one-step map as compiled, per mode of the "
        "scheduled weights, the modes the inputs can reach, and a common quadratic Lyapunov "
        "function for switching between them (see docs/stability.md). Exit 0 stable, "
        "1 unstable, 2 an input that cannot be used.",
    )
    parser.add_argument("file", help="model file (YAML)")
    _add_variant_option(parser)
    parser.add_argument("--params", required=True, help="parameter values by id (YAML)")
    parser.add_argument(
        "--normalization",
        help="divisor per normalized input (YAML); default: perceived inputs up to 1",
    )
    parser.add_argument(
        "--input-ranges",
        metavar="R.yaml",
        help="[low, high] per input id, replacing the declared ranges",
    )
    _add_format_option(parser)
    parser.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    try:
        report = _report(args)
    except InputUnreadableError:
        raise
    except MMMError as error:  # exit 1 means unstable here, so every bad input is 2
        raise InputUnreadableError(str(error)) from error
    if args.format == "json":
        document = {"model": args.file, "variants": list(args.variant), "params": args.params}
        print(json.dumps({**document, **report.as_dict()}, indent=2))
    else:
        print(format_report(report))
    return EXIT_UNSTABLE if report.verdict == "unstable" else EXIT_STABLE


def _report(args: argparse.Namespace) -> StabilityReport:
    from mmm_toolkit.api import load_model
    from mmm_toolkit.control.stability import analyse
    from mmm_toolkit.files import (
        parameter_theta,
        read_mapping_file,
        read_parameters,
        read_range_file,
    )
    from mmm_toolkit.simulate import input_ids

    loaded = load_model(args.file, args.variant)
    model = loaded.compile()
    theta = parameter_theta(model, read_parameters(args.params), loaded.base_parameter_ids())
    normalization = (
        input_ids(
            model, read_mapping_file(args.normalization, "a normalization", ("normalization",))
        )
        if args.normalization
        else None
    )
    ranges = read_range_file(args.input_ranges, "input ranges") if args.input_ranges else {}
    known = set(model.inputs.ids)
    ranges = {
        k if k in known or f"input.{k}" not in known else f"input.{k}": v for k, v in ranges.items()
    }
    return analyse(loaded.spec, model, theta, normalization=normalization, input_ranges=ranges)


def format_report(report: StabilityReport) -> str:
    data = report.as_dict()
    lines = [f"verdict: {report.verdict} ({report.explanation})"]
    lines.append(
        f"common Lyapunov function: {data['common_lyapunov']} ({data['lyapunov_method']}, "
        f"{data['lyapunov_constraints']} constraints)"
    )
    lines.append(
        f"paper's check: spectral radius of W {report.paper_w_spectral_radius:.4g} -> "
        f"{data['paper_w_verdict']}"
    )
    lines.append("modes (spectral radius of the step map; of the paper's W):")
    for mode in report.modes:
        marks = ["reachable" if mode.reachable else "not reachable"]
        if mode.spectral_radius >= 1 and mode.reachable:
            marks.append("persistent" if mode.persistent else "transient")
        lines.append(
            f"  {mode.mode}: {mode.spectral_radius:.4f}; W {mode.paper_w_spectral_radius:.4f}"
            f"  [{', '.join(marks)}]"
        )
    state = "converged" if report.box_converged else "widened to infinity where still growing"
    lines.append(f"reachable selector values ({state}):")
    lines.extend(
        f"  {variable_id}: [{low:.4g}, {high:.4g}]"
        for variable_id, (low, high) in report.selector_bounds.items()
    )
    return "\n".join(lines)
