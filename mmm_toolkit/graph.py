"""The path diagram: a networkx DiGraph of variables, processes and weighted linkages."""

from __future__ import annotations

import networkx as nx

from mmm_toolkit.spec.model import MODULE_OF_KIND, STATE_KINDS, Kind, ModelSpec
from mmm_toolkit.spec.resolved import kind_of, resolve

#: Variables that are computed within the instant, without memory of their own.
STATIC_KINDS: frozenset[Kind] = frozenset(
    {Kind.INPUT, Kind.RPK, Kind.PK, Kind.BIAS, Kind.INTENTION, Kind.ACTION}
)

#: Layer of each kind in the drawing (left to right, module by module).
LAYER_OF_KIND: dict[Kind, int] = {
    Kind.INPUT: 0,
    Kind.RPK: 1,
    Kind.PK: 2,
    Kind.BIAS: 2,
    Kind.CONSTANT: 3,
    Kind.BELIEF: 4,
    Kind.EMOTION: 5,
    Kind.GOAL: 6,
    Kind.INTENTION: 7,
    Kind.ACTION: 8,
}


def build_diagram(spec: ModelSpec) -> nx.DiGraph:
    """Nodes are variable ids; edges are reasoning terms, linkages and decision links.

    Every edge has `relation` (reasoning | linkage | intention | action), `key` and `estimated`
    (whether any parameter on it is estimated); linkages also `scheduled`,
    `pieces` (1 unless scheduled) and `parameters` (ids of the estimated ones).

    Edges whose ends are not declared variables are left out: validation reports them, and
    the diagram of a partly wrong model is still useful to draw.
    """
    graph = nx.DiGraph(name=spec.model.name)
    for variable_id, variable in spec.variables.items():
        kind = kind_of(variable_id)
        if kind is None:
            continue
        graph.add_node(
            variable_id,
            kind=kind,
            module=MODULE_OF_KIND[kind],
            layer=LAYER_OF_KIND[kind],
            concept=variable.concept,
            measured=variable.measured,
            state=kind in STATE_KINDS,
            static=kind in STATIC_KINDS,
        )
    _add_edge_set(graph, spec)
    return graph


def _add(graph: nx.DiGraph, source: str, target: str, **attributes: object) -> None:
    if source in graph and target in graph:
        graph.add_edge(source, target, **attributes)


def _add_edge_set(graph: nx.DiGraph, spec: ModelSpec) -> None:
    resolved = resolve(spec)
    for term in resolved.terms:
        if term.ends:
            estimated = any(f is not None and f.value.estimate for f in term.fields)
            _add(
                graph,
                term.source,
                term.target,
                relation="reasoning",
                family=term.family,
                key=term.key,
                estimated=estimated,
            )
    for linkage in resolved.linkages:
        if not linkage.ends:
            continue
        parameters = [p.id for p in linkage.pieces if p.value.estimate]
        _add(
            graph,
            linkage.source,
            linkage.target,
            relation="linkage",
            key=linkage.key,
            scheduled=linkage.scheduled,
            pieces=len(linkage.pieces),
            estimated=bool(parameters),
            parameters=parameters,
            weight=None if parameters else linkage.pieces[0].value.initial,
        )
    for intention_id, intention in spec.decision.intentions.items():
        for state_id, weight in intention.terms.items():
            _add(
                graph,
                state_id,
                intention_id,
                relation="intention",
                key=intention_id,
                estimated=weight.estimate,
                weight=None if weight.estimate else weight.initial,
            )
    for action_id, intention_id in spec.decision.actions.items():
        _add(graph, intention_id, action_id, relation="action", key=action_id, estimated=False)
