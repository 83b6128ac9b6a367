"""Lower a validated spec and its path diagram to a CompiledModel."""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx
import numpy as np

from mmm_toolkit.compile.model import (
    FAMILY_AFFINE,
    FAMILY_BOOLEAN,
    FAMILY_EXPONENTIAL,
    CognitionTable,
    CompiledModel,
    DecisionTable,
    InputTable,
    LinkageTable,
    PerceptionTable,
    as_index,
)
from mmm_toolkit.errors import CompileError
from mmm_toolkit.graph import build_diagram
from mmm_toolkit.spec.model import (
    STATE_KINDS,
    Access,
    Comparison,
    FixedDivisor,
    Kind,
    ModelSpec,
    Normalization,
    VariableType,
)
from mmm_toolkit.spec.parameters import ParameterInfo, resolved_table
from mmm_toolkit.spec.resolved import ParameterKey, ResolvedLinkage, ResolvedParameter, resolve

_FAMILY_CODE = {
    "affine": FAMILY_AFFINE,
    "exponential": FAMILY_EXPONENTIAL,
    "boolean": FAMILY_BOOLEAN,
}
_SLOT_KINDS = (Kind.RPK, Kind.PK, Kind.BIAS, Kind.BELIEF, Kind.GOAL, Kind.EMOTION, Kind.CONSTANT)


class _Lowering:
    def __init__(self, spec: ModelSpec, graph: nx.DiGraph) -> None:
        self.spec = spec
        self.graph = graph
        self.resolved = resolve(spec)
        self.table: list[ParameterInfo] = resolved_table(self.resolved)
        self.param_index = {p.key: i for i, p in enumerate(self.resolved.parameters())}
        kinds = nx.get_node_attributes(graph, "kind")
        self.kind_of: dict[str, Kind] = kinds
        self.slots = [n for kind in _SLOT_KINDS for n in graph if kinds[n] is kind]
        self.slot = {variable_id: i for i, variable_id in enumerate(self.slots)}
        self.input_ids = [n for n in graph if kinds[n] is Kind.INPUT]
        self.input_col = {variable_id: i for i, variable_id in enumerate(self.input_ids)}

    def param(self, parameter: ResolvedParameter | None) -> int:
        """The theta index of a parameter, -1 for an absent one."""
        if parameter is None:
            return -1
        key: ParameterKey = parameter.key
        try:
            return self.param_index[key]
        except KeyError:
            raise CompileError(f"internal: parameter '{key.id}' missing from the table") from None

    # -- inputs and perception -----------------------------------------------------------

    def inputs(self) -> InputTable:
        variables = [self.spec.variables[i] for i in self.input_ids]
        boolean = [v.type is VariableType.BOOLEAN for v in variables]
        read = {term.source for term in self.resolved.terms}
        read |= {v.captured_by for v in variables if v.captured_by}
        return InputTable(
            ids=tuple(self.input_ids),
            boolean=np.array(boolean, dtype=bool),
            normalize=np.array(
                [
                    v.normalize is Normalization.PARTICIPANT_MAX and not b
                    for v, b in zip(variables, boolean, strict=True)
                ],
                dtype=bool,
            ),
            fixed_divisor=np.array(
                [
                    v.normalize.divide_by
                    if isinstance(v.normalize, FixedDivisor) and not b
                    else 1.0
                    for v, b in zip(variables, boolean, strict=True)
                ],
                dtype=np.float64,
            ),
            keep_last=np.array([v.access is Access.KEEP_LAST for v in variables], dtype=bool),
            captured_by=as_index(
                [self.input_col[v.captured_by] if v.captured_by else -1 for v in variables]
            ),
            read=np.array([i in read for i in self.input_ids], dtype=bool),
        )

    def perception(self) -> PerceptionTable:
        targets, columns, families, params = [], [], [], []
        for term in self.resolved.terms:
            targets.append(self.slot[term.target])
            columns.append(self.input_col[term.source])
            families.append(_FAMILY_CODE[term.family])
            row = [self.param(field) for field in term.fields]
            params.append(row + [-1] * (3 - len(row)))
        rpk = [self.slot[v] for v in self.slots if self.kind_of[v] is Kind.RPK]
        return PerceptionTable(
            target=as_index(targets),
            input=as_index(columns),
            family=as_index(families),
            params=np.asarray(params, dtype=np.int64).reshape(-1, 3),
            rpk_slots=as_index(rpk),
        )

    # -- cognition -----------------------------------------------------------------------

    def cognition(self) -> tuple[LinkageTable, CognitionTable]:
        by_target: dict[str, list[ResolvedLinkage]] = {}
        for linkage in self.resolved.linkages:
            by_target.setdefault(linkage.target, []).append(linkage)
        rows: list[ResolvedLinkage] = []
        targets: list[str] = []
        start, bounds = [0], [0]
        for kinds in ({Kind.PK}, STATE_KINDS, {Kind.BIAS}):
            for target in (v for v in self.slots if self.kind_of[v] in kinds):
                targets.append(target)
                rows.extend(by_target.get(target, []))
                start.append(len(rows))
            bounds.append(len(targets))
        self_params = [
            self.param(self.resolved.self_weight(t)) if self.kind_of[t] in STATE_KINDS else -1
            for t in targets
        ]
        table = CognitionTable(
            targets=as_index([self.slot[t] for t in targets]),
            self_param=as_index(self_params),
            link_start=as_index(start),
            stage_bounds=as_index(bounds),
        )
        return self.linkage_table(rows), table

    def linkage_table(self, rows: Sequence[ResolvedLinkage]) -> LinkageTable:
        source, target, piece_start, piece_param = [], [], [0], list[int]()
        sbp_start, sbp, tbp_start, tbp = [0], list[float](), [0], list[float]()
        for linkage in rows:
            source.append(self.slot[linkage.source])
            target.append(self.slot[linkage.target])
            piece_param.extend(self.param(piece) for piece in linkage.pieces)
            sbp.extend(linkage.source_breakpoints)
            tbp.extend(linkage.target_breakpoints)
            piece_start.append(len(piece_param))
            sbp_start.append(len(sbp))
            tbp_start.append(len(tbp))
        return LinkageTable(
            keys=tuple(linkage.key for linkage in rows),
            source=as_index(source),
            target=as_index(target),
            piece_start=as_index(piece_start),
            piece_param=as_index(piece_param),
            source_bp_start=as_index(sbp_start),
            source_bp=np.asarray(sbp, dtype=np.float64),
            target_bp_start=as_index(tbp_start),
            target_bp=np.asarray(tbp, dtype=np.float64),
        )

    # -- decision ------------------------------------------------------------------------

    def decision(self) -> DecisionTable:
        decision = self.spec.decision
        resolved = self.resolved.intentions
        intentions = [intention.id for intention in resolved]
        term_intention, term_slot, term_param = [], [], []
        for i, intention in enumerate(resolved):
            for state_id, weight in intention.terms:
                term_intention.append(i)
                term_slot.append(self.slot[state_id])
                term_param.append(self.param(weight))
        offsets = [self.param(intention.offset) for intention in resolved]
        signs = [-1.0 if i.comparison is Comparison.LESS else 1.0 for i in resolved]
        return DecisionTable(
            intention_ids=tuple(intentions),
            action_ids=tuple(decision.actions),
            term_intention=as_index(term_intention),
            term_slot=as_index(term_slot),
            term_param=as_index(term_param),
            offset_param=as_index(offsets),
            threshold_param=as_index([self.param(i.threshold) for i in resolved]),
            sign=np.asarray(signs, dtype=np.float64),
            action_intention=as_index([intentions.index(i) for i in decision.actions.values()]),
            selection=decision.selection.value,
        )

    def initial_x(self) -> np.ndarray:
        x = np.zeros(len(self.slots))
        for i, variable_id in enumerate(self.slots):
            variable = self.spec.variables[variable_id]
            value = (
                variable.value if self.kind_of[variable_id] is Kind.CONSTANT else variable.initial
            )
            x[i] = value if value is not None else 0.0
        return x


def compile_model(
    spec: ModelSpec, graph: nx.DiGraph | None = None, variant_names: Sequence[str] = ()
) -> CompiledModel:
    """The flat-array form of a validated spec."""
    lowering = _Lowering(spec, graph if graph is not None else build_diagram(spec))
    linkages, cognition = lowering.cognition()
    slots = lowering.slots
    states = [i for i, v in enumerate(slots) if lowering.kind_of[v] in STATE_KINDS]
    measured = [i for i in states if spec.variables[slots[i]].measured]
    table = lowering.table
    return CompiledModel(
        name=spec.model.name,
        variant_names=tuple(variant_names),
        slots=tuple(slots),
        state_slots=as_index(states),
        measured_slots=as_index(measured),
        initial_x=lowering.initial_x(),
        inputs=lowering.inputs(),
        parameters=tuple(table),
        nominal=np.array([p.initial for p in table], dtype=np.float64),
        estimated=as_index([i for i, p in enumerate(table) if p.estimate]),
        perception=lowering.perception(),
        linkages=linkages,
        cognition=cognition,
        iterations=spec.cognition.iterations_per_step,
        pk_each_iteration=spec.cognition.update_order.value == "pk_each_iteration",
        decision=lowering.decision(),
    )
