"""The Python API of the toolkit: the same pipeline as the `mmm` commands.

YAML -> validated spec -> path diagram -> compiled model -> simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import networkx as nx

from mmm_toolkit.compile import CompiledModel, compile_model
from mmm_toolkit.errors import SpecError
from mmm_toolkit.graph import build_diagram
from mmm_toolkit.spec.loader import load_model_document
from mmm_toolkit.spec.model import ModelSpec
from mmm_toolkit.spec.parameters import ParameterInfo, parameter_table
from mmm_toolkit.validate import ValidationReport, validate_document


@dataclass(frozen=True)
class LoadedModel:
    """A validated model: its spec with the variants applied, where it came from, its warnings."""

    spec: ModelSpec
    source: str
    variants: tuple[str, ...]
    report: ValidationReport

    def diagram(self) -> nx.DiGraph:
        return build_diagram(self.spec)

    def parameters(self) -> list[ParameterInfo]:
        return parameter_table(self.spec)

    def base_parameter_ids(self) -> frozenset[str]:
        """The parameter ids of the model without its variants (none when none are applied)."""
        base = self.report.base_spec
        if not self.variants or base is None:
            return frozenset()
        return frozenset(p.id for p in parameter_table(base))

    def compile(self) -> CompiledModel:
        """The flat-array form that simulation, identification and control evaluate."""
        return compile_model(self.spec, self.diagram(), self.variants)


def validate_file(path: str | Path, variants: Sequence[str] = ()) -> ValidationReport:
    """Every problem of a model file, each variant applied alone too when none is named.

    Raises InputUnreadableError when the file cannot be read.
    """
    return validate_document(load_model_document(path), variants)


def load_model(path: str | Path, variants: Sequence[str] = ()) -> LoadedModel:
    """Load and validate a model file; raise SpecError listing every problem if it is invalid.

    Of the variants not applied, only the overlays' form is checked (`validate_file` checks
    each one applied alone when none is named).
    """
    report = validate_document(load_model_document(path), variants, every_variant=False)
    if report.spec is None:
        raise SpecError(list(report.problems))
    return LoadedModel(report.spec, str(path), tuple(variants), report)
