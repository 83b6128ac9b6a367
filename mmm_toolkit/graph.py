"""The path diagram: a networkx DiGraph of variables, processes and weighted linkages."""

from __future__ import annotations

import networkx as nx

from mmm_toolkit.spec.model import FAMILY_FIELDS, MODULE_OF_KIND, STATE_KINDS, Kind, ModelSpec
from mmm_toolkit.spec.parameters import kind_of, linkage_parameters, piece_labels
from mmm_toolkit.spec.variants import split_link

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
    for key, term in spec.perception.reasoning.items():
        link = split_link(key)
        if link:
            fields = [getattr(term, name) for name in FAMILY_FIELDS[term.family]]
            estimated = any(f is not None and f.estimate for f in fields)
            _add(
                graph,
                link[1],
                link[0],
                relation="reasoning",
                family=term.family,
                key=key,
                estimated=estimated,
            )
    bounds = spec.cognition.default_bounds
    for key, linkage in spec.cognition.linkages.items():
        link = split_link(key)
        if not link:
            continue
        target_kind = kind_of(link[0])
        default = bounds.get(target_kind.value) if target_kind else None
        parameters = [p.id for p in linkage_parameters(key, linkage, default) if p.estimate]
        _add(
            graph,
            link[1],
            link[0],
            relation="linkage",
            key=key,
            scheduled=linkage.schedule is not None,
            pieces=len(piece_labels(linkage.schedule)) if linkage.schedule else 1,
            estimated=bool(parameters),
            parameters=parameters,
            weight=None if parameters else linkage.initial,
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
