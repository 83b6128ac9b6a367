"""The path diagram: DOT text, SVG/PNG files, styling of edges, and `mmm diagram`."""

from __future__ import annotations

import re
from pathlib import Path

import networkx as nx
import pytest
from conftest import SHIPPED_MODEL, TINY_MODEL, WriteYaml

from mmm_toolkit.api import load_model
from mmm_toolkit.cli.main import main
from mmm_toolkit.diagram import (
    FIXED_COLOUR,
    SCHEDULED_COLOUR,
    edge_style,
    layers,
    positions,
    to_dot,
    write_diagram,
)
from mmm_toolkit.errors import OutputError
from mmm_toolkit.spec.model import Kind


@pytest.fixture(scope="module")
def graph() -> nx.DiGraph:
    return load_model(SHIPPED_MODEL).diagram()


def _edge_lines(dot: str) -> dict[tuple[str, str], str]:
    found = re.findall(r'^  "([^"]+)" -> "([^"]+)" (\[.*\]);$', dot, re.MULTILINE)
    return {(source, target): attributes for source, target, attributes in found}


def test_dot_has_every_node_and_edge(graph: nx.DiGraph) -> None:
    dot = to_dot(graph)
    assert dot.startswith('digraph "chess_nao" {') and dot.endswith("}\n")
    for node in graph.nodes:
        assert re.search(rf'^      "{re.escape(node)}" \[label=', dot, re.MULTILINE), node
    assert set(_edge_lines(dot)) == set(graph.edges)


def test_dot_has_a_rank_same_subgraph_per_layer_inside_module_clusters(graph: nx.DiGraph) -> None:
    dot = to_dot(graph)
    assert dot.count("rank=same;") == len(layers(graph))
    for module in ("perception", "cognition", "decision"):
        assert f"subgraph cluster_{module} {{" in dot
    assert (
        dot.index("cluster_perception")
        < dot.index("cluster_cognition")
        < dot.index("cluster_decision")
    )


def test_dot_styles(graph: nx.DiGraph) -> None:
    edges = _edge_lines(to_dot(graph))
    scheduled = edges[("belief.game_difficulty", "goal.quit_game")]
    assert 'style="dashed"' in scheduled and 'label="2 pieces"' in scheduled
    assert f'color="{SCHEDULED_COLOUR}"' in scheduled
    fixed = edges[("pk.game_difficulty", "belief.game_difficulty")]
    assert f'color="{FIXED_COLOUR}"' in fixed and 'style="solid"' in fixed
    estimated = edges[("emotion.frustrated", "goal.quit_game")]
    assert 'style="solid"' in estimated and estimated != fixed
    measured = re.search(r'^      "emotion.bored" (\[.*\]);$', to_dot(graph), re.MULTILINE)
    assert measured and "peripheries=2" in measured.group(1)
    hidden = re.search(
        r'^      "belief.nao_offering_rewards" (\[.*\]);$', to_dot(graph), re.MULTILINE
    )
    assert hidden and "peripheries" not in hidden.group(1)


def test_dot_quotes_special_characters() -> None:
    graph = nx.DiGraph(name='a "quoted" \\ name')
    graph.add_node("input.x", kind=Kind.INPUT, layer=0, concept='say "hi"')
    dot = to_dot(graph)
    assert 'digraph "a \\"quoted\\" \\\\ name" {' in dot
    assert 'tooltip="input.x: say \\"hi\\""' in dot


def test_edge_style_kinds() -> None:
    assert edge_style({"scheduled": True, "pieces": 3, "estimated": True}).dashed
    assert edge_style({"scheduled": True, "pieces": 3}).label == "3 pieces"
    assert edge_style({"estimated": False}).colour == FIXED_COLOUR
    assert edge_style({"estimated": True}).width > edge_style({"estimated": False}).width


def test_positions_are_layered(graph: nx.DiGraph) -> None:
    pos = positions(graph)
    assert set(pos) == set(graph.nodes)
    columns = {graph.nodes[n]["layer"]: x for n, (x, _) in pos.items()}
    assert list(columns) == sorted(columns, key=lambda layer: columns[layer])
    inputs = sorted(y for n, (_, y) in pos.items() if n.startswith("input."))
    assert len(set(inputs)) == len(inputs)  # spread, not stacked


@pytest.mark.parametrize("suffix", [".svg", ".png"])
def test_rendered_files_are_written(graph: nx.DiGraph, tmp_path: Path, suffix: str) -> None:
    target = write_diagram(graph, tmp_path / f"chess{suffix}")
    data = target.read_bytes()
    assert len(data) > 10_000
    if suffix == ".png":
        assert data.startswith(b"\x89PNG")
    else:
        text = data.decode()
        assert "<svg" in text and "quit_game" in text and "perception" in text


def test_unknown_extension(graph: nx.DiGraph, tmp_path: Path) -> None:
    with pytest.raises(OutputError, match=r"use one of \.svg, \.png, \.dot"):
        write_diagram(graph, tmp_path / "chess.pdf")


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["diagram", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("suffix", [".dot", ".svg", ".png"])
def test_command_writes_the_diagram(
    capsys: pytest.CaptureFixture[str], shipped_model: Path, tmp_path: Path, suffix: str
) -> None:
    target = tmp_path / f"out{suffix}"
    code, out, _ = _run(capsys, str(shipped_model), "-o", str(target))
    assert code == 0
    assert target.stat().st_size > 0
    assert out == f"{target}: path diagram with 35 nodes and 39 edges\n"


def test_command_applies_variants(
    capsys: pytest.CaptureFixture[str], shipped_model: Path, tmp_path: Path
) -> None:
    target = tmp_path / "simplified.dot"
    code, _, _ = _run(capsys, str(shipped_model), "--variant", "simplified", "-o", str(target))
    assert code == 0
    dot = target.read_text(encoding="utf-8")
    assert '"goal.get_help"' not in dot and '"goal.quit_game"' in dot


def test_command_unknown_extension_exits_1(
    capsys: pytest.CaptureFixture[str], shipped_model: Path, tmp_path: Path
) -> None:
    code, _, err = _run(capsys, str(shipped_model), "-o", str(tmp_path / "out.jpeg"))
    assert code == 1
    assert ".svg, .png, .dot" in err


def test_command_invalid_model_exits_1(
    capsys: pytest.CaptureFixture[str], write_yaml: WriteYaml, tmp_path: Path
) -> None:
    path = write_yaml(TINY_MODEL.replace("action.g: intention.g", "action.g: intention.none"))
    target = tmp_path / "out.dot"
    code, _, err = _run(capsys, str(path), "-o", str(target))
    assert code == 1
    assert "error [unknown-id]" in err and not target.exists()


def test_command_unwritable_output_exits_1(
    capsys: pytest.CaptureFixture[str], shipped_model: Path, tmp_path: Path
) -> None:
    code, _, err = _run(capsys, str(shipped_model), "-o", str(tmp_path / "no" / "out.svg"))
    assert code == 1
    assert "cannot be written" in err
