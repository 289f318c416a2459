"""Map-only floors (issue 33, item 3): a floor directory with ``map/`` and no ``directions.csv`` or ``annotations/``
loads as a map and as an environment; a command that needs directions says so in one line naming the missing file."""

from __future__ import annotations

import json
import shutil
import warnings

import networkx as nx
import numpy as np
import pytest
import test_follow_stata as hand
from conftest import shared_data

from routekit.backend.maps import Pose
from routekit.backend.occupancy import write_carmen_map
from routekit.backend.stata.floor_map import load_stata_map
from routekit.backend.stata.places import place_graph
from routekit.backend.stata.tags import TagWarning
from routekit.follow.stata.environment import stata_environment
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import DataDirError
from routekit.segment.stata import load_stata_floor


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture
def floors(tmp_path, cache):
    """The hand-made floor of test_follow_stata (directions, annotations, map) and a copy of its ``map/`` only."""
    full = hand.make_floor(tmp_path / "full")
    maponly = tmp_path / "maponly"
    shutil.copytree(full / "map", maponly / "map")
    return full, maponly


def tag_warnings(caught) -> list[str]:
    return [str(w.message) for w in caught if issubclass(w.category, TagWarning)]


def test_a_map_only_floor_loads_as_a_map_and_as_an_environment(floors):
    full, maponly = floors
    whole, bare = load_stata_map(full), load_stata_map(maponly)
    assert whole.routes == (("R1", "R2"), ("R3", "R2")) and bare.routes == ()
    assert (whole.roadmap.name, bare.roadmap.name) == ("Test Floor", "maponly")  # no CSV to name it: the folder
    assert nx.utils.graphs_equal(whole.roadmap.graph, bare.roadmap.graph)
    assert [t.name for t in bare.objects] == [t.name for t in whole.objects] and bare.regions.keys() == {
        "R1",
        "R2",
        "R3",
    }
    env = stata_environment(maponly)
    assert env.name == "maponly" and env.places.counts() == stata_environment(full).places.counts()
    assert env.region_distance("R2", env.start_node("R2")) == 0.0  # regions, anchors, measures: all from the map
    assert env.perceive(Pose(env.start_node("R1"), 0.0)).places


def test_a_map_file_missing_is_still_one_line_naming_it(floors):
    _, maponly = floors
    (maponly / "map" / "regions.tag").unlink()
    with pytest.raises(DataDirError) as info:
        load_stata_map(maponly)
    assert info.value.location_message() == f"{maponly}: not a Stata-style floor directory: map/regions.tag is missing"
    with pytest.raises(DataDirError, match="no such floor directory"):
        load_stata_map(maponly.parent / "nowhere")


def needs_directions(maponly) -> str:
    return (
        f"routekit: error: {maponly}/directions.csv: no such file (this command needs the floor's directions; "
        f"{maponly} has a map only)"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["policy", "eval", "--env", "stata", "--data", "{dir}", "--json"],
        ["policy", "train", "--env", "stata", "--data", "{dir}", "-o", "{tmp}/policy.json"],
        ["policy", "decode", "--env", "stata", "--data", "{dir}", "--direction", "0", "-o", "{tmp}/d.png"],
        ["sdc", "eval", "--data", "{dir}"],
        ["sdc", "train", "--data", "{dir}", "-o", "{tmp}/sdc.crf"],
    ],
    ids=lambda argv: " ".join(argv[:2]),
)
def test_a_command_that_needs_directions_says_so_in_one_line(floors, tmp_path, capsys, argv):
    _, maponly = floors
    assert main([a.format(dir=maponly, tmp=tmp_path) for a in argv]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == [needs_directions(maponly)]
    assert not any(tmp_path.glob("*.json")) and not any(tmp_path.glob("*.png")) and not any(tmp_path.glob("*.crf"))


def test_the_directions_loader_refuses_a_map_only_floor_naming_the_csv(floors):
    full, maponly = floors
    with pytest.raises(DataDirError) as info:
        load_stata_floor(maponly)
    assert info.value.path == str(maponly / "directions.csv")
    assert f"error: {info.value.location_message()}" == needs_directions(maponly).removeprefix("routekit: ")
    (full / "directions.csv").unlink()  # annotations but no directions: not "a map only"
    with pytest.raises(DataDirError, match="has a map and annotations but no directions"):
        load_stata_floor(full)
    shutil.rmtree(maponly / "map")  # neither map nor directions: the first missing file, as before
    with pytest.raises(DataDirError, match="not a Stata-style floor directory: directions.csv is missing"):
        load_stata_floor(maponly)


def test_map_show_draws_a_map_only_floor(floors, tmp_path, capsys):
    full, maponly = floors
    out = tmp_path / "m.png"
    assert main(["map", "show", "--stata", str(maponly), "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["routes"] == 0 and summary["floor"] == "maponly" and summary["regions"] == 3
    assert summary["places"] == place_graph(load_stata_map(full)).counts()
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------
# open areas become places


def farthest_from_places(pg, g) -> float:
    """Metres along the roadmap from the wide nodes (more than ``open_clearance`` of free space) to their nearest
    place, at the most."""
    along = nx.multi_source_dijkstra_path_length(g, set(pg.places), weight="length")
    return max(along[n] for n in g if pg.clearance[n] > pg.params["open_clearance"])


def spread_places(pg) -> list[str]:
    """The open-area places that are not a junction cluster's representative."""
    return [n for n, p in pg.places.items() if p.open_area and p.cluster == -1]


def assert_spread(pg, g) -> None:
    """Every wide node lies within ``open_spacing`` of a place; the spread places are wide and farther apart."""
    spacing = pg.params["open_spacing"]
    assert farthest_from_places(pg, g) <= spacing
    spread = spread_places(pg)
    assert all(pg.clearance[n] > pg.params["open_clearance"] for n in spread)
    for a in spread:
        near = nx.single_source_dijkstra_path_length(g, a, cutoff=spacing, weight="length")
        assert not set(near) & set(spread) - {a}, a


def test_a_wide_hall_carries_places_along_it(tmp_path, cache):
    """A 30 m x 8 m hall, map only: its skeleton is one line down the middle with an end at each side, the only
    places before open areas were spread (the midline's middle lay 7 m from both)."""
    root = tmp_path / "hall"
    (root / "map").mkdir(parents=True)
    cells = np.ones((320, 100), dtype=np.float32)
    cells[10:310, 10:90] = 0.0
    write_carmen_map(root / "map" / "occupancy.cmf.gz", cells, 0.1)
    (root / "map" / "regions.tag").write_text("tag:R1 polygon:12,40:30,40:30,60:12,60:\n")
    (root / "map" / "objects.tag").write_text("")
    floor = load_stata_map(root)
    g = floor.roadmap.graph
    pg = place_graph(floor)
    assert_spread(pg, g)
    assert len(spread_places(pg)) >= 2 and pg.counts()["open"] == len(spread_places(pg))
    xs = sorted(pg.places[n].x for n in pg.places)
    assert max(np.diff(xs)) <= 2 * pg.params["open_spacing"]  # places all down the hall, none more than 8 m apart


# ---------------------------------------------------------------------------
# the real floors


def test_floor_8_as_a_map_only_copy_is_the_same_map_without_routes(tmp_path, cache):
    data = shared_data("stata8")
    copy = tmp_path / "stata8-map"
    copy.mkdir()
    (copy / "map").symlink_to(data / "map")
    whole, bare = load_stata_map(data), load_stata_map(copy)
    assert len(whole.routes) == 10 and whole.roadmap.name == "Stata 8th Floor"  # its directions still read
    assert bare.routes == () and nx.utils.graphs_equal(whole.roadmap.graph, bare.roadmap.graph)
    assert place_graph(whole).places == place_graph(bare).places


@pytest.fixture(scope="module")
def stata1():
    """stata1-map (the open-plan 1st floor, map only) as an environment, and the warnings its loading gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = stata_environment(shared_data("stata1-map"))
    return env, caught


def test_stata1_map_loads_with_one_warning_for_its_degenerate_polygon(stata1):
    env, caught = stata1
    objects_tag = shared_data("stata1-map") / "map" / "objects.tag"
    assert tag_warnings(caught) == [f"{objects_tag}:40: polygon of 1 distinct vertices read as a point object"]
    assert env.floor.routes == () and env.name == "stata1-map"
    (monitor,) = [t for t in env.floor.objects if t.line == 40]
    assert (monitor.name, monitor.kind) == ("monitor", "point")  # read as a point object, not dropped
    with warnings.catch_warnings(record=True) as again:
        warnings.simplefilter("always")
        load_stata_map(shared_data("stata1-map"))
    assert len(tag_warnings(again)) == 1 and "objects.tag:40:" in tag_warnings(again)[0]


def test_stata1_open_areas_carry_places_spread_over_them(stata1):
    """Floor 1 is open-plan: every roadmap node with more than 2 m of free space around it lies within 4 m along
    the roadmap of a place (before: 5.5 m, with one place per open junction cluster)."""
    env, _ = stata1
    assert_spread(env.places, env.graph)
    assert spread_places(env.places)
