"""Validation of model files in two stages: the schema, then semantic checks on the graph."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mmm_toolkit.errors import Problem, Severity
from mmm_toolkit.spec.loader import Document
from mmm_toolkit.spec.model import ModelSpec
from mmm_toolkit.spec.variants import apply_variants
from mmm_toolkit.validate.checks import run_checks
from mmm_toolkit.validate.schema import validate_schema


@dataclass(frozen=True)
class ValidationReport:
    """All problems of one file (with variants applied), and the spec when there is one."""

    source: str
    variants: tuple[str, ...]
    spec: ModelSpec | None
    problems: tuple[Problem, ...]

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.problems if p.severity is Severity.ERROR]

    @property
    def warnings(self) -> list[Problem]:
        return [p for p in self.problems if p.severity is Severity.WARNING]

    @property
    def ok(self) -> bool:
        return self.spec is not None and not self.errors


def _order(problem: Problem) -> tuple[int, int, int]:
    stage = 0 if problem.check == "schema" else 1
    return (stage, problem.location.line, problem.location.column)


def validate_document(document: Document, variants: Sequence[str] = ()) -> ValidationReport:
    """Validate the base document, then the document with the variants applied, in order."""
    base = validate_schema(document)
    problems = list(base.problems)
    spec = base.spec
    target = document
    if variants and base.spec is not None:
        target, variant_problems = apply_variants(document, variants)
        problems.extend(variant_problems)
        merged = validate_schema(target)
        problems.extend(merged.problems)
        spec = merged.spec
        base = merged
    if spec is not None:
        problems.extend(run_checks(spec, target, base.invalid_ids))
    unique = list(dict.fromkeys(problems))
    unique.sort(key=_order)
    clean = spec if not any(p.severity is Severity.ERROR for p in unique) else None
    return ValidationReport(document.source, tuple(variants), clean, tuple(unique))
