"""The rendered path diagram: nothing overlaps, links pass no node, rpk/pk/bias labels differ.

Checked on the layout coordinates that `diagram.render` measured from the drawn boxes.
"""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import pytest
from conftest import SHIPPED_MODEL

from mmm_toolkit.api import load_model
from mmm_toolkit.diagram import Layout, node_label, render


@pytest.fixture(scope="module", params=[(), ("simplified",)], ids=["complete", "simplified"])
def layout(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Layout:
    graph = load_model(SHIPPED_MODEL, request.param).diagram()
    path: Path = tmp_path_factory.mktemp("diagram") / "d.png"
    drawn = render(graph, path, "png")
    assert set(drawn.nodes) == set(graph.nodes)
    assert set(drawn.edges) == set(graph.edges)
    assert len(drawn.labels) == sum(bool(d.get("scheduled")) for *_, d in graph.edges(data=True))
    return drawn


def test_no_two_node_boxes_overlap(layout: Layout) -> None:
    for (a, box_a), (b, box_b) in combinations(layout.nodes.items(), 2):
        assert not box_a.overlaps(box_b), (a, b)


def test_no_edge_label_covers_a_node_or_another_label(layout: Layout) -> None:
    for edge, label in layout.labels.items():
        for node, box in layout.nodes.items():
            assert not label.overlaps(box), (edge, node)
    for (a, box_a), (b, box_b) in combinations(layout.labels.items(), 2):
        assert not box_a.overlaps(box_b), (a, b)


def test_links_pass_no_node_but_their_ends(layout: Layout) -> None:
    for (source, target), points in layout.edges.items():
        for node, box in layout.nodes.items():
            if node not in (source, target):
                assert not box.contains(points).any(), ((source, target), node)


def test_links_start_and_end_at_their_boxes(layout: Layout) -> None:
    for (source, target), points in layout.edges.items():
        start, end = layout.nodes[source], layout.nodes[target]
        assert start.grown(0.05, 0.05).contains(points[:1]).all(), (source, target)
        assert end.grown(0.05, 0.05).contains(points[-1:]).all(), (source, target)


def test_rpk_pk_and_bias_of_one_concept_are_labelled_apart() -> None:
    labels = {
        node_label(n) for n in ("rpk.game_difficulty", "pk.game_difficulty", "bias.game_difficulty")
    }
    assert labels == {"rpk: game_difficulty", "pk: game_difficulty", "bias: game_difficulty"}
    assert node_label("emotion.bored") == "bored"
