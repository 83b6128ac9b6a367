"""`mmm check-identifiability`: structural identifiability of a model file, before any data."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any

from mmm_toolkit.cli.model_commands import _add_format_option, _add_variant_option
from mmm_toolkit.errors import MMMError

if TYPE_CHECKING:
    from mmm_toolkit.identify.identifiability import Fix, Identifiability

    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]

#: Exit codes: full rank, redundant, model unreadable or not analysable.
FULL_RANK, REDUNDANT, NOT_ANALYSABLE = 0, 1, 2


def register(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "check-identifiability",
        help="structural identifiability: which parameters any data of this kind determine",
        description=(
            "The generic rank of the residual Jacobian of the declared cost, on synthetic data "
            "drawn from the model file at random parameter points inside the bounds; the "
            "redundant parameters as groups with the combinations the data determine, and "
            "fixes that resolve them. Exit 0 at full rank, 1 when there are redundancies, "
            "2 when the model cannot be read, is invalid or cannot be analysed."
        ),
    )
    parser.add_argument("file", metavar="FILE", help="model YAML file or shipped model name")
    _add_variant_option(parser)
    _add_format_option(parser)
    parser.add_argument(
        "--seed", type=int, help="seed of the synthetic data and draws (default: the model's)"
    )
    parser.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    from mmm_toolkit.api import load_model
    from mmm_toolkit.identify.identifiability import check_identifiability

    try:
        loaded = load_model(args.file, args.variant)
        seed = loaded.spec.identification.seed if args.seed is None else args.seed
        result, fixes = check_identifiability(loaded, seed)
    except MMMError as error:
        # Exit 1 means "redundant" here, so every input problem is exit 2.
        print(f"mmm check-identifiability: {error}", file=sys.stderr)
        return NOT_ANALYSABLE
    if args.format == "json":
        document = {"model": args.file, "variants": list(args.variant), **result.as_dict()}
        document["fixes"] = [fix.as_dict() for fix in fixes]
        print(json.dumps(document, indent=2))
    else:
        print(_text(args.file, args.variant, result, fixes))
    return FULL_RANK if result.deficiency == 0 else REDUNDANT


def _text(file: str, variants: list[str], result: Identifiability, fixes: list[Fix]) -> str:
    label = file + (f" (variants: {', '.join(variants)})" if variants else "")
    lines = [
        f"{label}: {result.n_parameters} parameters, generic rank {result.rank} "
        f"(seed {result.seed}, tolerance {result.tolerance:g})"
    ]
    if result.excluded:
        lines.append(
            f"  left out: {len(result.excluded)} decision-making parameter(s), identified from "
            "the observed actions (they never touch the state residuals)"
        )
    if not result.redundancies:
        lines.append("  every parameter is structurally identifiable")
    for number, redundancy in enumerate(result.redundancies, 1):
        lines.extend(_group_lines(number, redundancy.as_dict()))
    if fixes:
        lines.append("proposed fixes (the remaining parameters then have full generic rank):")
        lines.extend(f"  {fix.parameter} = {fix.value:g}: {fix.reason}" for fix in fixes)
    return "\n".join(lines)


def _group_lines(number: int, group: dict[str, Any]) -> list[str]:
    lines = [
        f"redundancy {number}: {len(group['parameters'])} parameters, "
        f"{group['null_dimension']} null direction(s), {group['symmetry'].replace('_', ' ')}"
    ]
    lines.extend(f"  - {pid}" for pid in group["parameters"])
    if group["combinations"]:
        lines.append("  the data determine:")
        lines.extend(f"    {text}" for text in group["combinations"])
    else:
        lines.append("  the data determine none of them")
    return lines
