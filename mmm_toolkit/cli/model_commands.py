"""Commands on model files: validate, params, diagram, schema, and the shipped models."""

from __future__ import annotations

import argparse
import json
import re
import sys
import textwrap
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import yaml

from mmm_toolkit.errors import InputUnreadableError, Location, Problem, Severity
from mmm_toolkit.spec.loader import load_model_document, shipped_names
from mmm_toolkit.spec.model import ModelSpec
from mmm_toolkit.spec.parameters import Group, ParameterInfo, parameter_table
from mmm_toolkit.validate import ValidationReport, validate_document

if TYPE_CHECKING:
    # Generic only to type checkers; argparse's class cannot be subscripted at run time.
    Subparsers = argparse._SubParsersAction[argparse.ArgumentParser]


def register(subparsers: Subparsers) -> None:
    """Add `validate`, `params`, `diagram`, `schema` and `models`."""
    _register_validate(subparsers)
    _register_params(subparsers)
    _register_diagram(subparsers)
    _register_schema(subparsers)
    _register_models(subparsers)


def _add_variant_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="V",
        help="apply the named variant of the model file; repeat to compose, applied in order",
    )


def _add_format_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--format", choices=("text", "json"), default="text", help="output format (default text)"
    )


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


# --- validate ------------------------------------------------------------------------------


def _register_validate(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check model files and report every problem with file:line:col",
        description=(
            "Check model files against the schema and the semantic rules, and report every "
            "problem of every file. Exit 0 when all are valid (warnings allowed), 1 when one "
            "has errors, 2 when one cannot be read."
        ),
    )
    parser.add_argument(
        "files", nargs="+", metavar="FILE", help="model YAML file or shipped model name"
    )
    _add_variant_option(parser)
    _add_format_option(parser)
    parser.set_defaults(func=_validate)


@dataclass(frozen=True)
class FileResult:
    """What `mmm validate` found in one file."""

    file: str
    variants: tuple[str, ...]
    problems: tuple[Problem, ...]
    unreadable: bool = False

    @property
    def errors(self) -> int:
        return sum(p.severity is Severity.ERROR for p in self.problems)

    @property
    def warnings(self) -> int:
        return sum(p.severity is Severity.WARNING for p in self.problems)

    @property
    def valid(self) -> bool:
        return not self.unreadable and self.errors == 0

    def summary(self) -> str:
        label = self.file
        if self.variants:
            label += f" (variants: {', '.join(self.variants)})"
        if self.unreadable:
            return f"{label}: unreadable"
        if self.valid:
            warnings = f" ({_plural(self.warnings, 'warning')})" if self.warnings else ""
            return f"{label}: valid{warnings}"
        counts = [_plural(self.errors, "error")]
        if self.warnings:
            counts.append(_plural(self.warnings, "warning"))
        return f"{label}: {', '.join(counts)}"

    def as_dict(self) -> dict[str, object]:
        return {
            "file": self.file,
            "variants": list(self.variants),
            "valid": self.valid,
            "unreadable": self.unreadable,
            "problems": [p.as_dict() for p in self.problems],
        }


_LOCATED = re.compile(r"^:(\d+):(\d+): (.*)$", re.DOTALL)


def unreadable_problem(source: str, error: InputUnreadableError) -> Problem:
    """The error as a problem, with the line and column its message starts with, if any."""
    message = str(error)
    rest = message[len(source) :] if message.startswith(source) else ": " + message
    located = _LOCATED.match(rest)
    if located:
        line, column, text = located.groups()
        return Problem(Severity.ERROR, "unreadable", Location(source, int(line), int(column)), text)
    return Problem(Severity.ERROR, "unreadable", Location(source), rest.removeprefix(": "))


def validate_file(
    file: str, variants: Sequence[str], every_variant: bool = True
) -> ValidationReport:
    """As api.validate_file, without importing the compiler: these commands never compile."""
    return validate_document(load_model_document(file), variants, every_variant)


def validate_one(file: str, variants: Sequence[str]) -> FileResult:
    """Validate one file; an unreadable file becomes a result with one `unreadable` problem."""
    try:
        report = validate_file(file, variants)
    except InputUnreadableError as error:
        return FileResult(file, tuple(variants), (unreadable_problem(file, error),), True)
    return FileResult(file, tuple(variants), report.problems)


def exit_code(results: Sequence[FileResult]) -> int:
    """2 when a file was unreadable, else 1 when one has errors, else 0."""
    if any(r.unreadable for r in results):
        return 2
    return 0 if all(r.valid for r in results) else 1


def _validate(args: argparse.Namespace) -> int:
    results = [validate_one(file, args.variant) for file in args.files]
    if args.format == "json":
        print(json.dumps({"files": [r.as_dict() for r in results]}, indent=2))
    else:
        for result in results:
            for problem in result.problems:
                print(problem.as_text())
            print(result.summary())
    return exit_code(results)


# --- loading for params and diagram ----------------------------------------------------------


def _load_spec(file: str, variants: Sequence[str]) -> ModelSpec | None:
    """The spec of a valid model; print the problems of an invalid one and return None."""
    # Like api.load_model: of the variants, only those applied are checked beyond their form.
    report = validate_file(file, variants, every_variant=False)  # unreadable: main() exits 2
    if report.spec is not None:
        return report.spec
    for problem in report.problems:
        print(problem.as_text(), file=sys.stderr)
    print(FileResult(file, tuple(variants), report.problems).summary(), file=sys.stderr)
    return None


# --- params --------------------------------------------------------------------------------


def _register_params(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "params",
        help="list the parameters of a model (estimated ones; --all adds fixed ones)",
        description=(
            "List the parameter table of a model: canonical id, group, bounds, initial value, "
            "search scale and whether it is estimated. Exit 1 when the model is invalid."
        ),
    )
    parser.add_argument("file", metavar="FILE", help="model YAML file or shipped model name")
    _add_variant_option(parser)
    _add_format_option(parser)
    parser.add_argument("--all", action="store_true", help="list fixed parameters too")
    parser.add_argument(
        "--template",
        action="store_true",
        help="write a parameter file instead (every estimated parameter at its initial value, "
        "as `mmm simulate --params` reads it)",
    )
    parser.add_argument("-o", "--output", metavar="P.yaml", help="with --template: write to P.yaml")
    parser.set_defaults(func=_params)


_COLUMNS = ("id", "group", "lower", "upper", "initial", "scale", "estimate", "prior")


def _number(value: float) -> str:
    return f"{value:g}"


def _row(info: ParameterInfo) -> tuple[str, ...]:
    return (
        info.id,
        info.group.value,
        _number(info.lower),
        _number(info.upper),
        _number(info.initial),
        info.scale.value,
        "yes" if info.estimate else "no",
        _prior(info),
    )


def _prior(info: ParameterInfo) -> str:
    """`type(a, b)` of the parameter's prior, or nothing."""
    if info.prior is None:
        return ""
    first, second = info.prior.parameters
    return f"{info.prior.type.value}({_number(first)}, {_number(second)})"


def format_table(rows: Sequence[ParameterInfo]) -> str:
    """An aligned text table: text columns left-aligned, numbers right-aligned."""
    cells = [_COLUMNS, *(_row(info) for info in rows)]
    widths = [max(len(row[i]) for row in cells) for i in range(len(_COLUMNS))]
    numeric = {"lower", "upper", "initial"}
    lines = []
    for row in cells:
        parts = [
            cell.rjust(width) if name in numeric else cell.ljust(width)
            for name, cell, width in zip(_COLUMNS, row, widths, strict=True)
        ]
        lines.append("  ".join(parts).rstrip())
    return "\n".join(lines)


def parameter_summary(table: Sequence[ParameterInfo]) -> str:
    """`35 estimated parameters (8 perception, 27 cognition) and 5 decision thresholds; 16 fixed`.

    The first number is the identifiable count of the authors: perception and cognition.
    """
    estimated = [p for p in table if p.estimate]
    perception = sum(p.group is Group.PERCEPTION for p in estimated)
    cognition = sum(p.group is Group.COGNITION for p in estimated)
    decision = [p for p in estimated if p.group is Group.DECISION]
    noun = "decision threshold" if all(p.is_threshold for p in decision) else "decision parameter"
    fixed = sum(not p.estimate for p in table)
    return (
        f"{_plural(perception + cognition, 'estimated parameter')} ({perception} perception, "
        f"{cognition} cognition) and {_plural(len(decision), noun)}; {fixed} fixed"
    )


class _QuotedDumper(yaml.SafeDumper):
    """Writes every string double-quoted: ids hold `<-`, `:` and brackets."""


_QuotedDumper.add_representer(
    str, lambda dumper, text: dumper.represent_scalar("tag:yaml.org,2002:str", text, style='"')
)


def parameter_template(table: Sequence[ParameterInfo], source: str) -> str:
    """A parameter file, `parameters:` and `thresholds:`: the estimated ones at initial values."""
    estimated = [p for p in table if p.estimate]
    sections = {
        "parameters": {p.id: p.initial for p in estimated if not p.is_threshold},
        "thresholds": {p.id: p.initial for p in estimated if p.is_threshold},
    }
    header = (
        f"# Parameter values of {source}: every estimated parameter at its initial value.\n"
        f"# Bounds and scales: mmm params {source}. Read by mmm simulate --params.\n"
    )
    body = "".join(
        f"{name}:\n"
        + textwrap.indent(yaml.dump(values, Dumper=_QuotedDumper, sort_keys=False), "  ")
        for name, values in sections.items()
        if values
    )
    return header + body


def _params(args: argparse.Namespace) -> int:
    spec = _load_spec(args.file, args.variant)
    if spec is None:
        return 1
    table = parameter_table(spec)
    if args.template:
        source = " ".join([args.file, *(f"--variant {v}" for v in args.variant)])
        text = parameter_template(table, source)
        if args.output:
            from mmm_toolkit.output import write_text_atomically

            write_text_atomically(args.output, text)
            count = sum(p.estimate for p in table)
            print(f"{args.output}: {_plural(count, 'estimated parameter')} at initial values")
        else:
            sys.stdout.write(text)
        return 0
    shown = table if args.all else [p for p in table if p.estimate]
    if args.format == "json":
        # Validation leaves only finite numbers, so the output is strict JSON.
        print(json.dumps([p.as_dict() for p in shown], indent=2, allow_nan=False))
    else:
        print(format_table(shown))
        print(parameter_summary(table))
    return 0


# --- diagram -------------------------------------------------------------------------------


def _register_diagram(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "diagram",
        help="draw the path diagram of a model (.svg, .png or Graphviz .dot)",
        description=(
            "Draw the path diagram, layered by module: perception | cognition | decision. "
            "The output format follows the extension of -o: .svg and .png are rendered with "
            "matplotlib, .dot is Graphviz text. Exit 1 when the model is invalid or the "
            "extension is not supported."
        ),
    )
    parser.add_argument("file", metavar="FILE", help="model YAML file or shipped model name")
    _add_variant_option(parser)
    parser.add_argument(
        "-o", "--output", required=True, metavar="OUT", help="out.svg, out.png or out.dot"
    )
    parser.set_defaults(func=_diagram)


def _diagram(args: argparse.Namespace) -> int:
    from mmm_toolkit.diagram import check_suffix, write_diagram
    from mmm_toolkit.graph import build_diagram

    check_suffix(args.output)  # fail before the work, OutputError: exit 1
    spec = _load_spec(args.file, args.variant)
    if spec is None:
        return 1
    graph = build_diagram(spec)
    written = write_diagram(graph, args.output)
    nodes, edges = graph.number_of_nodes(), graph.number_of_edges()
    print(f"{written}: path diagram with {_plural(nodes, 'node')} and {_plural(edges, 'edge')}")
    return 0


# --- schema --------------------------------------------------------------------------------


def _register_schema(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "schema",
        help="write the JSON Schema of model files",
        description=(
            "Write the JSON Schema of model files (for editors, e.g. yaml-language-server) "
            "to standard output or to FILE."
        ),
    )
    parser.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    parser.add_argument(
        "--markdown",
        action="store_true",
        help="write the model-file reference (Markdown) generated from the schema instead",
    )
    parser.set_defaults(func=_schema)


def _schema(args: argparse.Namespace) -> int:
    from mmm_toolkit.output import write_text_atomically
    from mmm_toolkit.spec.json_schema import schema_text
    from mmm_toolkit.spec.schema_docs import schema_markdown

    text = schema_markdown() if args.markdown else schema_text()
    if args.output:
        write_text_atomically(args.output, text)
    else:
        sys.stdout.write(text)
    return 0


# --- models --------------------------------------------------------------------------------


def _register_models(subparsers: Subparsers) -> None:
    parser = subparsers.add_parser(
        "models",
        help="list the shipped models (usable by name wherever a model file is asked for)",
        description=(
            "List the models shipped with the package: name, description and variants. Every "
            "command that takes a model file also takes one of these names."
        ),
    )
    _add_format_option(parser)
    parser.set_defaults(func=_models)


@dataclass(frozen=True)
class ShippedModel:
    """What `mmm models` shows of one shipped model."""

    name: str
    description: str
    variants: tuple[str, ...]

    def as_text(self) -> str:
        variants = ", ".join(self.variants) or "none"
        return f"{self.name}: {self.description}\n  variants: {variants}"


def shipped_model(name: str) -> ShippedModel:
    """The listing of one shipped model, read from its file (shipped files are valid)."""
    data = load_model_document(name).data
    description = " ".join(str(data["model"].get("description", "")).split())
    return ShippedModel(name, description, tuple(data.get("variants") or {}))


def _models(args: argparse.Namespace) -> int:
    models = [shipped_model(name) for name in shipped_names()]
    if args.format == "json":
        print(json.dumps([asdict(m) for m in models], indent=2))
    else:
        print("\n".join(m.as_text() for m in models))
    return 0
