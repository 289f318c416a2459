"""The embedded office corpus: every gold path reaches its goal, and the figures the office issue asks for."""

import networkx as nx
import pytest
from conftest import OFFICE

from routekit.backend.gold_paths import check_instructions
from routekit.backend.maps import load_maps
from routekit.segment.corpus import corpus_stats


@pytest.fixture(scope="module")
def stats(office):
    return corpus_stats(office[0])


def test_every_gold_path_reaches_its_goal(office):
    instructions, maps = office
    assert check_instructions(instructions, maps) == []


def test_size_and_shape_match_the_paper(stats):
    assert stats["instructions"] >= 427 and stats["maps"] >= 3
    assert stats["steps_per_instruction"] >= 1.8
    assert stats["cross_sentence_steps"] >= 150
    assert stats["distinct_trigram_ratio"] >= 0.30


def test_label_distribution_is_shaped_like_table_3(stats):
    counts = stats["label_counts"]
    assert len(counts) == 15  # every label is used
    top_two = sorted(counts, key=counts.get, reverse=True)[:2]
    assert set(top_two) == {"GHR1", "GHL1"}
    assert counts["GHR1"] > counts["GHL1"]
    steps = stats["steps"]
    assert counts["GHL2"] / steps < 0.02 and counts["GHR2"] / steps < 0.02
    assert counts["GHRZ"] > counts["GHR2"] and counts["GHLZ"] > counts["GHL2"]
    lengths = stats["label_mean_length"]
    mean_length = sum(lengths[l] * counts[l] for l in counts) / steps
    assert lengths["EDSZ"] > mean_length  # "people do not use a short phrase" for EDSZ


def test_floors_differ_and_have_loops_t_junctions_dead_ends_and_25_doors():
    floors = load_maps(OFFICE / "maps")
    assert len(floors) >= 3
    halls = {}
    for name, floor in floors.items():
        g = floor.graph
        assert len(floor.doors()) >= 25, name
        hall = nx.Graph([(u, v) for u, v, k in g.edges(data="kind") if k == "hallway"])
        # contract the door junctions away to see the hallway topology
        core = {n for n in hall if g.nodes[n]["kind"] != "junction"}
        topo = nx.Graph()
        for n in core:
            for nbr in hall[n]:
                prev, cur = n, nbr
                while cur not in core:
                    prev, cur = cur, next(x for x in hall[cur] if x != prev)
                topo.add_edge(n, cur)
        degrees = dict(topo.degree())
        assert nx.cycle_basis(topo), f"{name} has no loop"
        assert 3 in degrees.values(), f"{name} has no T-junction"
        assert any(d == 1 for d in degrees.values()), f"{name} has no dead end"
        halls[name] = topo
    names = sorted(halls)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not nx.is_isomorphic(halls[a], halls[b]), f"{a} and {b} have the same layout"
