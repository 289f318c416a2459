"""Floor JSON loading: the graph it builds and the error for each kind of bad map."""

import copy

import networkx as nx
import pytest
from conftest import corridor_doc, write_json

from routekit.backend.maps import Map, MapObject, Pose, load_floor, load_maps
from routekit.segment.plumbing.errors import MapError


def test_doors_become_places_off_the_track(corridor):
    g = corridor.graph
    assert len(corridor.doors()) == 10
    for door, _office in corridor.doors().items():
        assert g.nodes[door]["kind"] == "door" and g.degree(door) == 1
        (junction,) = g.adj[door]
        assert g.edges[door, junction]["kind"] == "door"
        assert g.nodes[junction]["kind"] != "door"
    # a door at the very end of a segment sits at the segment's end place
    assert set(g.adj["D107"]) == {"E"} and set(g.adj["D108"]) == {"E"} and set(g.adj["D110"]) == {"X2"}


def test_hallway_segments_are_subdivided_at_junctions(corridor):
    g = corridor.graph
    hall = g.edge_subgraph([(u, v) for u, v, k in g.edges(data="kind") if k == "hallway"])
    path = nx.shortest_path(hall, "S", "X1")
    ys = [g.nodes[p]["y"] for p in path]
    assert ys == sorted(ys) and len(path) == 5  # S, junctions at 3, 5, 7, X1
    assert sum(g.edges[a, b]["length"] for a, b in zip(path, path[1:])) == pytest.approx(10)


def test_pose_parse_and_normalise():
    assert Pose.parse("A3@90") == Pose("A3", 90)
    assert Pose("A", -90).heading == 270 and Pose("A", 450).heading == 90
    with pytest.raises(ValueError, match="PLACE@HEADING"):
        Pose.parse("A3")


def test_map_types_hold_grid_and_occupancy_attributes():
    # the same Map serves SAIL-style grids (objects on places, floor/wall on edges) and occupancy graphs
    g = nx.Graph()
    g.add_node("1,1", kind="place", x=1.0, y=1.0, objects=("sofa",))
    g.add_node("1,2", kind="place", x=1.0, y=2.0, objects=())
    g.add_edge("1,1", "1,2", kind="hallway", length=1.0, floor="brick", wall="fish")
    m = Map("grid", g, objects=(MapObject("elevator", 3.5, 7.25),))
    assert m.heading_to("1,1", "1,2") == 90 and m.objects[0].label == "elevator"
    assert Pose("1,1", 180) < Pose("1,1", 270)


def _broken(tmp_path, mutate, name="bad.json"):
    doc = corridor_doc()
    mutate(doc)
    return write_json(tmp_path / name, doc)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["hallways"].append(["E", "Q"]), r"bad\.json: hallway E-Q: dangling edge: no place 'Q'"),
        (
            lambda d: d["places"].append({"id": "S", "kind": "hall_end", "x": 5, "y": 5}),
            r"place 'S': duplicate place id",
        ),
        (
            lambda d: d["doors"].append({"office": "101", "hallway": ["S", "X1"], "at": 2, "side": "left"}),
            r"door 'D101': duplicate id",
        ),
        (
            lambda d: d["doors"].append({"office": "199", "hallway": ["S", "E"], "at": 2, "side": "left"}),
            r"door 'D199': door not on a hallway: no hallway S-E",
        ),
        (
            lambda d: d["doors"].append({"office": "199", "hallway": ["S", "X1"], "at": 12, "side": "left"}),
            r"door 'D199': door not on a hallway: at=12 is outside 0\.\.10 m",
        ),
        (
            lambda d: d["doors"].append({"office": "199", "end": "Q"}),
            r"door 'D199': door not on a hallway: no place 'Q'",
        ),
        (lambda d: d["doors"].append({"office": "199", "end": "X1"}), r'"from" must name'),
        (lambda d: d["places"][0].update(x="ten"), r"place 'S': x must be a finite number, got 'ten'"),
        (lambda d: d["places"][0].update(y=True), r"place 'S': y must be a finite number"),
        (lambda d: d["places"][0].update(kind="lobby"), r"place 'S': kind must be one of"),
        (lambda d: d["doors"][0].update(side="up"), r"door 'D101': side must be"),
        (lambda d: d["hallways"].append(["S", "S"]), r"hallway S-S: a hallway must join two different places"),
        (lambda d: d["hallways"].append(["X1", "S"]), r"hallway X1-S: duplicate hallway"),
        (lambda d: d.update(schema="other/2"), r'"schema" must be'),
        (lambda d: d.pop("doors"), r'"doors" must be a list'),
        (lambda d: d.update(objects=5), r'"objects" must be a list, got int'),
        (lambda d: d.update(objects={"label": "desk"}), r'"objects" must be a list, got dict'),
    ],
)
def test_bad_maps_name_file_element_and_problem(tmp_path, mutate, message):
    path = _broken(tmp_path, mutate)
    with pytest.raises(MapError, match=message) as info:
        load_floor(path)
    assert str(path) in str(info.value)


def test_bad_json_names_the_line(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{\n "schema": "routekit-floor/1",\n "name": oops\n}')
    with pytest.raises(MapError, match=r"bad\.json:3: bad JSON"):
        load_floor(path)


def test_non_utf8_and_missing_file(tmp_path):
    path = tmp_path / "latin.json"
    path.write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(MapError, match="not UTF-8"):
        load_floor(path)
    with pytest.raises(MapError, match="no such map file"):
        load_floor(tmp_path / "missing.json")


def test_load_maps_checks_name_against_file(tmp_path):
    write_json(tmp_path / "corridor.json", corridor_doc())
    assert set(load_maps(tmp_path)) == {"corridor"}
    doc = copy.deepcopy(corridor_doc())
    write_json(tmp_path / "renamed.json", doc)
    with pytest.raises(MapError, match="must agree"):
        load_maps(tmp_path)
    with pytest.raises(MapError, match="no such maps folder"):
        load_maps(tmp_path / "nope")
