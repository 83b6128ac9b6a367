"""Validation of model files in two stages: the schema, then semantic checks on the graph."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from mmm_toolkit.errors import Problem, Severity
from mmm_toolkit.spec.loader import Document
from mmm_toolkit.spec.model import ModelSpec
from mmm_toolkit.spec.variants import added_elements, apply_variants
from mmm_toolkit.validate.checks import run_checks
from mmm_toolkit.validate.schema import SchemaResult, validate_schema


@dataclass(frozen=True)
class ValidationReport:
    """All problems of one file (with variants applied), and the spec when there is one."""

    source: str
    variants: tuple[str, ...]
    spec: ModelSpec | None
    problems: tuple[Problem, ...]
    #: the spec without the variants (the base model), when its schema passed
    base_spec: ModelSpec | None = None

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


def validate_document(
    document: Document, variants: Sequence[str] = (), every_variant: bool = True
) -> ValidationReport:
    """Validate the base document, then the document with the variants applied, in order.

    Without variants (and with every_variant), every variant the file declares is also
    checked, each applied alone to the base; its problems are reported where they are in the
    file, and the spec is the base's. The schema stage checks every overlay in any case.
    """
    base = validate_schema(document)
    problems = list(base.problems)
    if variants:
        spec, variant_problems = _checked(document, base, variants)
        problems.extend(variant_problems)
    else:
        spec, base_problems = _checked(document, base, ())
        problems.extend(base_problems)
        names = _declared_variants(base)
        for name in names if every_variant else ():
            others = added_elements(document, [n for n in names if n != name])
            _, variant_problems = _checked(document, base, (name,), others)
            problems.extend(
                replace(p, message=f"with variant '{name}': {p.message}")
                for p in variant_problems
                if p not in problems
            )
    unique = list(dict.fromkeys(problems))
    unique.sort(key=_order)
    clean = spec if not any(p.severity is Severity.ERROR for p in unique) else None
    return ValidationReport(document.source, tuple(variants), clean, tuple(unique), base.spec)


def _declared_variants(base: SchemaResult) -> list[str]:
    """The variants whose overlays passed the schema (the others are reported already)."""
    if base.spec is None:
        return []
    return [name for name in base.spec.variants if name not in base.invalid_variants]


def _checked(
    document: Document,
    base: SchemaResult,
    variants: Sequence[str],
    added_elsewhere: frozenset[str] = frozenset(),
) -> tuple[ModelSpec | None, list[Problem]]:
    """The spec with the variants applied and the problems beyond the base schema's."""
    if base.spec is None:
        return None, []
    if not variants:
        return base.spec, run_checks(base.spec, document, base.invalid_ids)
    set_aside = [name for name in variants if name in base.invalid_variants]
    if set_aside:
        # Applying a broken overlay would only repeat what the schema stage said about it.
        return None, []
    target, problems = apply_variants(document, variants, added_elsewhere)
    merged = validate_schema(target)
    problems.extend(merged.problems)
    if merged.spec is not None:
        problems.extend(run_checks(merged.spec, target, merged.invalid_ids, with_variants=True))
    return merged.spec, problems
