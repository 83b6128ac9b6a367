"""Drawing the path diagram: Graphviz DOT text, and SVG/PNG rendered with matplotlib.

`graph.build_diagram` builds the networkx graph; this module only draws it. Both outputs share
one style: columns by layer (graph.LAYER_OF_KIND) grouped into the three modules, nodes filled
by kind, measured states with a double (DOT) or thick (matplotlib) border and a bold label,
scheduled weights dashed with their piece count, fixed links thin grey, estimated ones solid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from mmm_toolkit.compile.model import BoolArray, FloatArray
from mmm_toolkit.errors import OutputError
from mmm_toolkit.graph import LAYER_OF_KIND
from mmm_toolkit.output import write_atomically, write_text_atomically
from mmm_toolkit.spec.model import MODULE_OF_KIND, Kind, Module

SUPPORTED_SUFFIXES: tuple[str, ...] = (".svg", ".png", ".dot")

#: Fill colour of each kind (light tints, so that black labels stay readable).
KIND_COLOURS: dict[Kind, str] = {
    Kind.INPUT: "#cfe2f3",
    Kind.RPK: "#9fc5e8",
    Kind.PK: "#d9ead3",
    Kind.BIAS: "#b6d7a8",
    Kind.CONSTANT: "#e6e6e6",
    Kind.BELIEF: "#fff2cc",
    Kind.EMOTION: "#f4cccc",
    Kind.GOAL: "#fce5cd",
    Kind.INTENTION: "#d9d2e9",
    Kind.ACTION: "#b4a7d6",
}

MODULE_COLOURS: dict[Module, str] = {
    Module.PERCEPTION: "#f3f8fc",
    Module.COGNITION: "#f6fbf3",
    Module.DECISION: "#f7f5fb",
}

ESTIMATED_COLOUR = "#222222"
FIXED_COLOUR = "#9a9a9a"
SCHEDULED_COLOUR = "#7b3294"


@dataclass(frozen=True)
class EdgeStyle:
    """How one edge is drawn, in terms both back ends understand."""

    colour: str
    width: float
    dashed: bool
    label: str


def edge_style(data: dict[str, Any]) -> EdgeStyle:
    """Scheduled: dashed with the piece count; fixed: thin grey; estimated: solid dark."""
    if data.get("scheduled"):
        return EdgeStyle(SCHEDULED_COLOUR, 1.4, True, f"{data.get('pieces', '?')} pieces")
    if data.get("estimated"):
        return EdgeStyle(ESTIMATED_COLOUR, 1.2, False, "")
    return EdgeStyle(FIXED_COLOUR, 0.6, False, "")


#: Kinds that share their names with the input or belief they derive from: labelled with the
#: kind, so that `rpk: game_difficulty`, `pk: ...` and `bias: ...` differ.
PREFIXED_KINDS = frozenset({Kind.RPK, Kind.PK, Kind.BIAS})


def node_label(node: str) -> str:
    """The name part of an id, after the kind for rpk, pk and bias (else colour and column)."""
    kind, _, name = node.partition(".")
    if not name:
        return node
    return f"{kind}: {name}" if kind in PREFIXED_KINDS else name


def layers(graph: nx.DiGraph) -> dict[int, list[str]]:
    """Nodes of each used layer, in declaration order, layers in ascending order."""
    result: dict[int, list[str]] = {}
    for node, data in graph.nodes(data=True):
        result.setdefault(int(data["layer"]), []).append(node)
    return dict(sorted(result.items()))


def layer_kinds(graph: nx.DiGraph) -> dict[int, list[Kind]]:
    """The kinds present in each used layer, in LAYER_OF_KIND order."""
    present = {data["kind"] for _, data in graph.nodes(data=True)}
    result: dict[int, list[Kind]] = {}
    for kind, layer in LAYER_OF_KIND.items():
        if kind in present:
            result.setdefault(layer, []).append(kind)
    return dict(sorted(result.items()))


def positions(graph: nx.DiGraph) -> dict[str, tuple[float, float]]:
    """x = column of the node's layer (unused layers skipped), y spread evenly over the height.

    Each node sits in the middle of an equal share of the column, so columns with different
    node counts interleave instead of lining up, and straight links rarely cross other boxes.
    """
    by_layer = layers(graph)
    tallest = max((len(nodes) for nodes in by_layer.values()), default=1)
    result: dict[str, tuple[float, float]] = {}
    for column, nodes in enumerate(by_layer.values()):
        share = tallest / len(nodes)
        for row, node in enumerate(nodes):
            result[node] = (float(column), tallest / 2 - (row + 0.5) * share)
    return result


# --- DOT -----------------------------------------------------------------------------------


def _quote(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def _attributes(values: dict[str, str | float]) -> str:
    parts = [f"{k}={_quote(v) if isinstance(v, str) else f'{v:g}'}" for k, v in values.items()]
    return f"[{', '.join(parts)}]"


def _dot_node(node: str, data: dict[str, Any]) -> str:
    attributes: dict[str, str | float] = {
        "label": node_label(node),
        "fillcolor": KIND_COLOURS[data["kind"]],
        "tooltip": f"{node}: {data.get('concept', '')}",
    }
    if data.get("measured"):
        attributes.update(peripheries=2, penwidth=1.6, fontname="Helvetica-Bold")
    return f"      {_quote(node)} {_attributes(attributes)};"


def _dot_edge(source: str, target: str, data: dict[str, Any]) -> str:
    style = edge_style(data)
    attributes: dict[str, str | float] = {
        "color": style.colour,
        "penwidth": style.width,
        "style": "dashed" if style.dashed else "solid",
    }
    if style.label:
        attributes.update(label=style.label, fontcolor=style.colour)
    if data.get("key"):
        attributes["tooltip"] = str(data["key"])
    return f"  {_quote(source)} -> {_quote(target)} {_attributes(attributes)};"


def _dot_module(graph: nx.DiGraph, module: Module, by_layer: dict[int, list[str]]) -> list[str]:
    kinds = layer_kinds(graph)
    lines: list[str] = []
    for layer, nodes in by_layer.items():
        if MODULE_OF_KIND[kinds[layer][0]] is not module:
            continue
        names = " / ".join(k.value for k in kinds[layer])
        lines += [f"    subgraph layer_{layer} {{", "      rank=same;", f"      // {names}"]
        lines += [_dot_node(node, graph.nodes[node]) for node in nodes]
        lines.append("    }")
    if not lines:
        return []
    header = [
        f"  subgraph cluster_{module.value} {{",
        f"    label={_quote(module.value)};",
        f"    style=filled; color={_quote('#cccccc')}; fillcolor={_quote(MODULE_COLOURS[module])};",
    ]
    return [*header, *lines, "  }"]


def to_dot(graph: nx.DiGraph) -> str:
    """Graphviz DOT text of the diagram: one cluster per module, one rank=same per layer."""
    name = str(graph.graph.get("name") or "mmm")
    lines = [
        f"digraph {_quote(name)} {{",
        "  graph [rankdir=LR, newrank=true, nodesep=0.25, ranksep=0.9, "
        f"fontname=Helvetica, label={_quote(name)}, labelloc=t];",
        '  node [shape=box, style="rounded,filled", fontname=Helvetica, fontsize=10];',
        "  edge [fontname=Helvetica, fontsize=8, arrowsize=0.7];",
    ]
    by_layer = layers(graph)
    for module in Module:
        lines += _dot_module(graph, module, by_layer)
    lines += [_dot_edge(s, t, d) for s, t, d in graph.edges(data=True)]
    lines.append("}")
    return "\n".join(lines) + "\n"


# --- matplotlib ----------------------------------------------------------------------------

_COLUMN_WIDTH = 2.3  # inches per layer: room for a label of about 25 characters
_ROW_HEIGHT = 0.55  # inches per node in the tallest layer


def _figure(graph: nx.DiGraph) -> tuple[Any, Any]:
    # A bare Figure, not pyplot: no global backend switch and no display needed; savefig
    # renders PNG with Agg and SVG with the SVG backend.
    from matplotlib.figure import Figure

    by_layer = layers(graph)
    tallest = max((len(nodes) for nodes in by_layer.values()), default=1)
    width = max(6.0, _COLUMN_WIDTH * len(by_layer))
    height = max(4.0, _ROW_HEIGHT * tallest + 2.2)
    figure = Figure(figsize=(width, height), dpi=150)
    axes = figure.subplots()
    axes.set_axis_off()
    return figure, axes


def _draw_modules(axes: Any, graph: nx.DiGraph, pos: dict[str, tuple[float, float]]) -> None:
    """A shaded band behind the columns of each module, and a header over each column."""
    kinds = layer_kinds(graph)
    ys = [y for _, y in pos.values()] or [0.0]
    top, bottom = max(ys) + 0.9, min(ys) - 0.6
    columns: dict[Module, list[int]] = {}
    for column, layer in enumerate(kinds):
        columns.setdefault(MODULE_OF_KIND[kinds[layer][0]], []).append(column)
        header = " / ".join(k.value for k in kinds[layer])
        axes.text(column, top - 0.35, header, ha="center", va="center", fontsize=8, color="#555")
    for module, used in columns.items():
        axes.axvspan(
            min(used) - 0.45, max(used) + 0.45, color=MODULE_COLOURS[module], zorder=0, lw=0
        )
        middle = (min(used) + max(used)) / 2
        axes.text(middle, top, module.value, ha="center", va="bottom", fontsize=11, weight="bold")
    axes.set_ylim(bottom, top + 0.5)
    axes.set_xlim(-0.6, len(kinds) - 0.4)


def _draw_nodes(
    graph: nx.DiGraph, pos: dict[str, tuple[float, float]], axes: Any
) -> dict[str, Any]:
    """Nodes as rounded label boxes; returns the Text artists (their boxes are measured)."""
    texts: dict[str, Any] = {}
    for node, data in graph.nodes(data=True):
        measured = bool(data.get("measured"))
        bbox = {
            "boxstyle": "round,pad=0.35",
            "facecolor": KIND_COLOURS[data["kind"]],
            "edgecolor": "#000000" if measured else "#666666",
            "linewidth": 2.2 if measured else 0.8,
        }
        drawn = nx.draw_networkx_labels(
            graph,
            pos,
            labels={node: node_label(node)},
            font_size=8,
            font_weight="bold" if measured else "normal",
            bbox=bbox,
            ax=axes,
        )
        texts.update(drawn)
    for text in texts.values():
        text.set_zorder(3)  # over the links, which end at the box edges anyway
    return texts


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle in data coordinates."""

    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, other: Box) -> bool:
        return (
            self.x0 < other.x1 and other.x0 < self.x1 and self.y0 < other.y1 and other.y0 < self.y1
        )

    def contains(self, points: FloatArray) -> BoolArray:
        x, y = points[:, 0], points[:, 1]
        inside: BoolArray = (x > self.x0) & (x < self.x1) & (y > self.y0) & (y < self.y1)
        return inside

    def grown(self, margin_x: float, margin_y: float) -> Box:
        return Box(self.x0 - margin_x, self.y0 - margin_y, self.x1 + margin_x, self.y1 + margin_y)


@dataclass
class Layout:
    """Where everything of a rendered diagram is, in data coordinates (checked by the tests)."""

    nodes: dict[str, Box] = field(default_factory=dict)
    edges: dict[tuple[str, str], FloatArray] = field(default_factory=dict)  # polyline (n, 2)
    labels: dict[tuple[str, str], Box] = field(default_factory=dict)


#: Bends tried for a link, in order: straight first, then ever stronger either way. A link
#: takes the first that passes no other node (links back to an earlier column start bent).
_BENDS = (0.0, 0.12, -0.12, 0.25, -0.25, 0.4, -0.4, 0.55, -0.55, 0.75, -0.75, 1.0, -1.0)
_SAMPLES = 120
#: Where along a link its label may sit, tried in order.
_LABEL_SPOTS = (0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8, 0.15, 0.85)


def _data_box(extent: Any, axes: Any) -> Box:
    (x0, y0), (x1, y1) = axes.transData.inverted().transform(extent.get_points())
    return Box(min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))


def _curve(start: FloatArray, end: FloatArray, bend: float, scale: FloatArray) -> FloatArray:
    """A quadratic Bezier from start to end bulging by `bend` times the length, sampled.

    The bulge is perpendicular in inches (`scale` = inches per data unit), so it looks the
    same however the axes are stretched.
    """
    a, b = start * scale, end * scale
    delta = b - a
    control = (a + b) / 2 + bend * np.array([-delta[1], delta[0]])
    t = np.linspace(0.0, 1.0, _SAMPLES)[:, None]
    points = (1 - t) ** 2 * a + 2 * t * (1 - t) * control + t**2 * b
    result: FloatArray = points / scale
    return result


def _clipped(points: FloatArray, source: Box, target: Box) -> FloatArray:
    """The part of a sampled link between the source box and the target box."""
    first = int(np.argmin(source.contains(points)))
    inside_target = target.contains(points)
    last = len(points) - 1 - int(np.argmin(inside_target[::-1]))
    return points[first : last + 1] if last > first else points[[first, last]]


def _route(
    edge: tuple[str, str], boxes: dict[str, Box], pos: dict[str, tuple[float, float]], scale: Any
) -> FloatArray:
    """The first bend whose link passes no node but its ends; the least crowded if none."""
    source, target = edge
    start, end = np.array(pos[source]), np.array(pos[target])
    # A little clearance around the boxes: a link grazing a box reads as entering it.
    others = [box.grown(0.04, 0.08) for node, box in boxes.items() if node not in edge]
    bends = _BENDS if end[0] > start[0] else _BENDS[1:]
    best: tuple[int, FloatArray] | None = None
    for bend in bends:
        path = _clipped(_curve(start, end, bend, scale), boxes[source], boxes[target])
        hits = sum(bool(box.contains(path).any()) for box in others)
        if hits == 0:
            return path
        if best is None or hits < best[0]:
            best = (hits, path)
    assert best is not None
    return best[1]


def _draw_edges(
    graph: nx.DiGraph, pos: dict[str, tuple[float, float]], axes: Any, layout: Layout
) -> None:
    from matplotlib.patches import FancyArrowPatch
    from matplotlib.path import Path as MplPath

    scale = _inches_per_unit(axes)
    for source, target, data in graph.edges(data=True):
        style = edge_style(data)
        points = _route((source, target), layout.nodes, pos, scale)
        layout.edges[(source, target)] = points
        axes.add_patch(
            FancyArrowPatch(
                path=MplPath(points),
                arrowstyle="-|>",
                color=style.colour,
                linewidth=style.width,
                linestyle="--" if style.dashed else "-",
                mutation_scale=9,
                zorder=2,
            )
        )
        if style.label:
            _draw_label(axes, (source, target), style, layout)


def _inches_per_unit(axes: Any) -> FloatArray:
    figure = axes.get_figure()
    width, height = axes.get_position().size * figure.get_size_inches()
    (x0, x1), (y0, y1) = axes.get_xlim(), axes.get_ylim()
    return np.array([width / (x1 - x0), height / (y1 - y0)])


def _draw_label(axes: Any, edge: tuple[str, str], style: EdgeStyle, layout: Layout) -> None:
    """The label at the first spot along the link where it covers no node and no label."""
    points = layout.edges[edge]
    text = axes.text(
        0, 0, style.label, fontsize=6, color=style.colour, ha="center", va="center", zorder=4,
        bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
    )  # fmt: skip
    taken = [*layout.nodes.values(), *layout.labels.values()]
    chosen: Box | None = None
    for spot in _LABEL_SPOTS:
        x, y = points[round(spot * (len(points) - 1))]
        text.set_position((x, y))
        axes.get_figure().draw_without_rendering()
        box = _data_box(text.get_bbox_patch().get_window_extent(), axes)
        if chosen is None:
            chosen = box
        if not any(box.overlaps(other) for other in taken):
            chosen = box
            break
    else:
        x, y = points[len(points) // 2]
        text.set_position((x, y))
    assert chosen is not None
    layout.labels[edge] = chosen


def _legend_handles(graph: nx.DiGraph) -> list[Any]:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    present = {data["kind"] for _, data in graph.nodes(data=True)}
    handles: list[Any] = [
        Patch(facecolor=KIND_COLOURS[k], edgecolor="#666666", label=k.value)
        for k in LAYER_OF_KIND
        if k in present
    ]
    handles += [
        Patch(facecolor="white", edgecolor="black", linewidth=2.2, label="measured (bold)"),
        Line2D([], [], color=ESTIMATED_COLOUR, lw=1.2, label="estimated weight"),
        Line2D([], [], color=FIXED_COLOUR, lw=0.6, label="fixed weight / copy"),
        Line2D([], [], color=SCHEDULED_COLOUR, lw=1.4, ls="--", label="scheduled (n pieces)"),
    ]
    return handles


def render(graph: nx.DiGraph, path: Path, image_format: str = "svg") -> Layout:
    """Draw the diagram with matplotlib into an SVG or PNG file; return where things are."""
    figure, axes = _figure(graph)
    pos = positions(graph)
    _draw_modules(axes, graph, pos)
    texts = _draw_nodes(graph, pos, axes)
    axes.legend(
        handles=_legend_handles(graph),
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=8,
        fontsize=8,
        frameon=False,
    )
    axes.set_title(str(graph.graph.get("name") or ""), fontsize=12, pad=14)
    figure.tight_layout()
    # The boxes are measured once the layout is final: links and labels avoid them.
    figure.draw_without_rendering()
    layout = Layout(
        {n: _data_box(t.get_bbox_patch().get_window_extent(), axes) for n, t in texts.items()}
    )
    _draw_edges(graph, pos, axes, layout)
    figure.savefig(path, format=image_format, bbox_inches="tight")
    return layout


def check_suffix(path: str | Path) -> str:
    """The lower-case suffix of `path`; OutputError naming the supported ones otherwise."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        given = f"'{target.suffix}'" if target.suffix else "a file without extension"
        raise OutputError(
            f"{target}: cannot write a diagram as {given}; "
            f"use one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    return suffix


def write_diagram(graph: nx.DiGraph, path: str | Path) -> Path:
    """Write the diagram to `path`: .dot as DOT text, .svg or .png rendered with matplotlib."""
    target = Path(path)
    suffix = check_suffix(target)
    if suffix == ".dot":
        return write_text_atomically(target, to_dot(graph))
    # The temporary file has no such suffix: the format is given explicitly.
    return write_atomically(target, lambda temporary: render(graph, temporary, suffix[1:]))
