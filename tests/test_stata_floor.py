"""The Stata floors' map side: roadmap over an occupancy grid, tags and regions, perception, the roadmap cache."""

from __future__ import annotations

import csv
import json
import math
import warnings

import networkx as nx
import numpy as np
import pytest
from conftest import shared_data
from shapely.geometry import LineString, box

from routekit.backend.occupancy import read_carmen_map, write_carmen_map
from routekit.backend.roadmap import free_space, skeleton_roadmap, visible_points
from routekit.backend.stata import map_figure, roadmap_cache
from routekit.backend.stata.floor_map import load_stata_map
from routekit.backend.stata.places import place_graph
from routekit.backend.stata.tags import TagWarning, parse_tags, read_tags
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import DataDirError, MapError

RES = 0.1
CORRIDOR = (5, 95, 10, 20)  # cells [x0, x1) x [y0, y1): 9 m x 1 m
DOORWAY = (46, 54, 20, 30)  # 0.8 m wide through the 1 m wall above the corridor
ROOM = (42, 58, 30, 55)  # 1.6 m x 2.5 m


def side_room_cells(*, door: bool = True) -> np.ndarray:
    """A corridor with a side room above it, joined by a doorway (or not); everything else is wall."""
    cells = np.ones((100, 60), dtype=np.float32)
    for x0, x1, y0, y1 in (CORRIDOR, ROOM) + ((DOORWAY,) if door else ()):
        cells[x0:x1, y0:y1] = 0.0
    cells[:3, :] = -1.0  # some unknown cells
    return cells


def wall_between() -> object:
    """The wall band between corridor and room, less the doorway, in metres."""
    band = box(0, CORRIDOR[3] * RES, 10, ROOM[2] * RES - RES)
    return band.difference(box(DOORWAY[0] * RES, 0, (DOORWAY[1] - 1) * RES, 10))


def sampled_cells(a, b, resolution=RES, step=0.02):
    """Cells under points sampled every 2 cm along a segment (independent of the Bresenham lines the code uses)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.linspace(0, 1, max(2, int(math.ceil(np.linalg.norm(b - a) / step)) + 1))
    pts = a + t[:, None] * (b - a)
    return np.rint(pts / resolution).astype(int).T


def xy(g, n):
    return g.nodes[n]["x"], g.nodes[n]["y"]


# ---------------------------------------------------------------------------
# roadmap on a hand-drawn grid


def test_roadmap_of_a_corridor_with_a_side_room():
    g = skeleton_roadmap(free_space(side_room_cells()), RES, spacing=1.5)
    kinds = {k: [n for n, kk in g.nodes(data="kind") if kk == k] for k in ("junction", "end", "waypoint")}
    assert nx.is_connected(g) and nx.is_tree(g)  # the layout has no loop
    (junction,) = kinds["junction"]
    jx, jy = xy(g, junction)
    assert DOORWAY[0] * RES <= jx <= DOORWAY[1] * RES and CORRIDOR[2] * RES <= jy < CORRIDOR[3] * RES
    ends = sorted(kinds["end"], key=lambda n: xy(g, n))
    assert len(ends) == 3
    left, room, right = ends
    assert xy(g, left)[0] < 2.0 and xy(g, right)[0] > 8.0  # the corridor's two ends
    assert ROOM[2] * RES <= xy(g, room)[1] < ROOM[3] * RES  # the room's end
    # every 1-2 m: a straight branch of length L holds round(L / 1.5) - 1 waypoints
    lengths = [math.dist(xy(g, junction), xy(g, e)) for e in ends]
    assert len(g) == 4 + sum(round(length / 1.5) - 1 for length in lengths)
    assert all(1.0 <= d <= 2.0 for *_, d in g.edges(data="length"))
    for u, v in g.edges:
        assert g.edges[u, v]["length"] == pytest.approx(math.dist(xy(g, u), xy(g, v)))


def test_no_edge_through_a_wall():
    wall = wall_between()
    closed = skeleton_roadmap(free_space(side_room_cells(door=False)), RES)
    assert nx.number_connected_components(closed) == 2  # no doorway: the room is not reachable
    assert not any(LineString([xy(closed, u), xy(closed, v)]).intersects(wall) for u, v in closed.edges)
    open_ = skeleton_roadmap(free_space(side_room_cells()), RES)
    crossing = [
        (u, v) for u, v in open_.edges if LineString([xy(open_, u), xy(open_, v)]).intersects(box(0, 2.0, 10, 2.9))
    ]
    assert crossing  # the doorway is used ...
    assert not any(LineString([xy(open_, u), xy(open_, v)]).intersects(wall) for u, v in crossing)  # ... only it


def test_bent_corridor_edges_stay_straight_and_free():
    """Nodes far apart along an L-bend: the segment across the corner would cross the wall, so it is split."""
    cells = np.ones((80, 80), dtype=np.float32)
    cells[5:15, 5:75] = 0.0
    cells[5:75, 65:75] = 0.0
    free = free_space(cells)
    g = skeleton_roadmap(free, RES, spacing=4.5)  # waypoints a third of the way along: one pair straddles the bend
    assert nx.is_connected(g)
    for u, v in g.edges:
        xs, ys = sampled_cells(xy(g, u), xy(g, v))
        assert free[xs, ys].all(), (u, v)


def test_visibility_through_a_doorway_not_through_a_wall():
    cells = side_room_cells()
    blocked = (cells < 0) | (cells >= 0.09)
    room_corner = np.array([[50, 50]])  # a point in the room, straight above the doorway
    assert visible_points(blocked, (50, 15), room_corner, max_cells=50).all()  # through the doorway
    assert not visible_points(blocked, (15, 15), room_corner, max_cells=50).any()  # the wall is in the way
    assert not visible_points(blocked, (50, 15), room_corner, max_cells=30).any()  # beyond the range
    on_wall = np.array([[50, 55]])  # the first cell of the room's far wall: the target itself may be occupied
    assert visible_points(blocked, (50, 15), on_wall, max_cells=50).all()
    assert not visible_points(blocked, (50, 15), on_wall + [0, 1], max_cells=50).any()  # one cell deeper: hidden


# ---------------------------------------------------------------------------
# a hand-made floor directory

REGIONS = "tag:R1 polygon:5,10:20,10:20,20:5,20:\ntag:R2 polygon:42,40:58,40:58,55:42,55:\n"
OBJECTS = "tag:sofa polygon:45,48:55,48:55,54:45,54:\ntag:door point:50,25:\ntag:trash point:90,15:\n"


def make_floor_dir(root, cells=None, regions=REGIONS, objects=OBJECTS, routes=("R1 to R2",)):
    (root / "map").mkdir(parents=True, exist_ok=True)
    write_carmen_map(root / "map" / "occupancy.cmf.gz", side_room_cells() if cells is None else cells, RES)
    (root / "map" / "regions.tag").write_text(regions)
    (root / "map" / "objects.tag").write_text(objects)
    with open(root / "directions.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["Timestamp", "Which Subject?", "Which Floor?", *routes])
        w.writerow(["t", "Subject 01", "Test Floor", *["Go to the room." for _ in routes]])
    return root


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_floor_directory_objects_regions_and_perception(tmp_path, cache):
    floor = load_stata_map(make_floor_dir(tmp_path / "f"))
    assert floor.routes == (("R1", "R2"),)
    assert [t.name for t in floor.objects] == ["sofa", "door", "trash"]
    assert [o.label for o in floor.roadmap.objects] == ["sofa", "door", "trash"]
    assert floor.roadmap.name == "Test Floor"
    g = floor.roadmap.graph
    start, goal = floor.region_nodes("R1"), floor.region_nodes("R2")
    assert start and goal and nx.has_path(g, start[0], goal[0])
    assert all(xy(g, n)[1] >= 4.0 for n in goal)
    seen = lambda x, y, **kw: {floor.objects[k].name for k in floor.visible_objects(x, y, **kw)}  # noqa: E731
    assert seen(5.0, 1.5) == {"sofa", "door", "trash"}  # under the doorway: the sofa through it
    assert seen(5.0, 1.5, max_range=3.9) == {"sofa", "door"}  # the trash is 4 m away along the corridor
    assert "sofa" not in seen(1.5, 1.5)  # from the corridor's end the wall hides the room
    assert "sofa" in seen(5.0, 5.0)  # inside the sofa's polygon
    for n in g:
        assert floor.seen_from(n) == tuple(floor.visible_objects(*xy(g, n)))
    assert floor.distance_to_region("R2", 5.0, 5.0) == 0 and floor.distance_to_region("R2", 5.0, 1.5) > 2


@pytest.mark.parametrize(
    "file, text, line, problem",
    [
        ("regions.tag", "tag:R1 polygon:5,10:20,10:20,20:\nR2 polygon:1,1:2,2:3,1:\n", 2, "expected 'tag:NAME"),
        (
            "regions.tag",
            "tag:R1 polygon:5,10:20,10:20,20:\n\ntag:R1 polygon:1,1:2,2:3,1:\n",
            3,
            "duplicate region 'R1'",
        ),
        ("regions.tag", "tag:R1 polygon:5,10:20,10:\n", 1, "at least 3 distinct vertices"),
        (
            "regions.tag",
            "tag:R1 polygon:5,10:20,10:20,20:\ntag:R2 polygon:42,40:42,40:42,40:42,40:\n",
            2,
            "at least 3 distinct vertices, got 1",
        ),
        ("regions.tag", "tag:R1 polygon:1,1:2,2:3,3:\n", 1, "zero area"),
        ("regions.tag", "tag:R1 point:5,10:\n", 1, "must be a polygon"),
        ("objects.tag", "tag:sofa point:1,1:\n# comment\ntag:door point:50,x25:\n", 3, "bad coordinate '50,x25'"),
        ("objects.tag", "tag:door point:1,1:2,2:\n", 1, "a point needs one x,y"),
        ("objects.tag", "tag:wall polygon:\n", 1, "a polygon with no vertices"),
        ("objects.tag", "tag:sofa point:1,1:\ntag:lamp circle:1,1:\n", 2, "expected 'tag:NAME"),
    ],
)
def test_tag_errors_name_file_and_line(tmp_path, cache, capsys, file, text, line, problem):
    root = make_floor_dir(tmp_path / "f")
    (root / "map" / file).write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error", TagWarning)  # a degenerate region is an error, not a warning then an error
        with pytest.raises(MapError, match=problem) as info:
            load_stata_map(root)
    assert (info.value.path, info.value.line) == (str(root / "map" / file), line)
    assert main(["map", "show", "--stata", str(root), "-o", str(tmp_path / "x.png")]) == 1
    assert f"routekit: error: {root / 'map' / file}:{line}: " in capsys.readouterr().err


def tag_warnings(caught) -> list[str]:
    return [str(w.message) for w in caught if issubclass(w.category, TagWarning)]


def test_degenerate_polygon_read_as_a_point_object(tmp_path):
    path = tmp_path / "objects.tag"
    path.write_text("# objects\ntag:sofa polygon:10,10:30,10:30,20:\n\ntag:lamp polygon:40,20:40,20:40,20:40,20:\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sofa, lamp = read_tags(path, resolution=0.05)
    assert tag_warnings(caught) == [f"{path}:4: polygon of 1 distinct vertices read as a point object"]
    assert "objects.tag:4" in tag_warnings(caught)[0]
    assert sofa.kind == "polygon"
    assert (lamp.name, lamp.kind, lamp.line) == ("lamp", "point", 4)
    assert lamp.shape.geom_type == "Point" and lamp.centroid == pytest.approx((2.0, 1.0))
    assert lamp.cells.shape == (1, 2) and lamp.cells.tolist() == [[40.0, 20.0]]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pillar, rail = parse_tags(
            "tag:pillar polygon:1,1:3,3:1,1:\ntag:rail polygon:0,0:10,0:20,0:", resolution=0.1
        )  # no file: the message says so
    assert tag_warnings(caught) == [
        "<string>:1: polygon of 2 distinct vertices read as a point object",
        "<string>:2: polygon of 3 distinct vertices read as a point object (zero area)",
    ]
    assert pillar.cells.tolist() == [[2.0, 2.0]]
    assert rail.kind == "point" and rail.centroid == pytest.approx((1.0, 0.0))  # the mean of the distinct vertices
    with pytest.raises(MapError, match="at least 3 distinct vertices") as info:
        parse_tags("tag:a point:1,1:\ntag:b polygon:1,1:2,2:", resolution=0.1, path=path, degenerate="error")
    assert (info.value.path, info.value.line) == (str(path), 2)


def test_floor_with_a_degenerate_object_polygon_loads_with_one_warning(tmp_path, cache, capsys):
    root = make_floor_dir(tmp_path / "f", objects=OBJECTS + "tag:lamp polygon:70,15:70,15:70,15:70,15:\n")
    objects_tag = root / "map" / "objects.tag"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        floor = load_stata_map(root, use_cache=False)
    assert tag_warnings(caught) == [f"{objects_tag}:4: polygon of 1 distinct vertices read as a point object"]
    lamp = floor.objects[3]
    assert (lamp.name, lamp.kind) == ("lamp", "point") and lamp.centroid == pytest.approx((7.0, 1.5))
    assert floor.roadmap.objects[3].label == "lamp"
    assert "lamp" in {floor.objects[k].name for k in floor.visible_objects(5.0, 1.5)}  # 2 m along the corridor
    capsys.readouterr()
    assert main(["map", "show", "--stata", str(root), "--no-cache", "-o", str(tmp_path / "x.png")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert [e for e in err if "warning" in e.lower()] == [
        f"routekit: warning: {objects_tag}:4: polygon of 1 distinct vertices read as a point object"
    ]


def test_route_naming_a_missing_region(tmp_path, cache):
    root = make_floor_dir(tmp_path / "f", routes=("R1 to R2", "R1 to R9"))
    with pytest.raises(DataDirError, match="no region 'R9'") as info:
        load_stata_map(root)
    assert info.value.path == str(root / "directions.csv") and info.value.line == 1


def test_parse_tags_reads_metres(tmp_path):
    (sofa,) = parse_tags("tag:blue sofa polygon:10,10:30,10:30,20:10,20:", resolution=0.05)
    assert sofa.name == "blue sofa" and sofa.shape.area == pytest.approx(1.0 * 0.5)
    assert sofa.centroid == pytest.approx((1.0, 0.75))
    with pytest.raises(MapError, match="no such tag file") as info:
        read_tags(tmp_path / "absent.tag", resolution=0.1)
    assert info.value.path == str(tmp_path / "absent.tag")


# ---------------------------------------------------------------------------
# the cache


def test_roadmap_cached_once_and_rebuilt_when_the_map_changes(tmp_path, cache, monkeypatch):
    builds = []
    real = roadmap_cache.skeleton_roadmap
    monkeypatch.setattr(roadmap_cache, "skeleton_roadmap", lambda *a, **k: builds.append(1) or real(*a, **k))
    root = make_floor_dir(tmp_path / "f")
    first = load_stata_map(root)
    assert len(builds) == 1 and not first.info["cached"]
    files = list((cache / "stata-roadmaps").glob("*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text())["schema"] == "routekit-roadmap/1"
    again = load_stata_map(root)
    assert len(builds) == 1 and again.info["cached"]
    assert nx.utils.graphs_equal(first.roadmap.graph, again.roadmap.graph)
    assert dict(first.roadmap.graph.nodes(data=True)) == dict(again.roadmap.graph.nodes(data=True))
    load_stata_map(root, spacing=1.0)  # other parameters: another roadmap
    assert len(builds) == 2
    write_carmen_map(root / "map" / "occupancy.cmf.gz", side_room_cells(door=False), RES)  # the door is walled up
    changed = load_stata_map(root)
    assert len(builds) == 3 and not changed.info["cached"]
    assert nx.number_connected_components(changed.roadmap.graph) == 2
    assert load_stata_map(root).info["cached"] and len(builds) == 3
    assert len(list((cache / "stata-roadmaps").glob("*.json"))) == 3  # one file per map content and parameters


def test_a_fresh_roadmap_is_the_graph_a_cached_load_gives(tmp_path, cache, monkeypatch):
    """Nodes, edges and every adjacency in the same order whether this call built the roadmap or read it: the
    order breaks ties downstream (shortest paths, alignments), and the first Stata run on a fresh machine once
    gave other figures than every later run. The skeleton's own insertion order is scrambled here so that it
    differs from the cache's sorted one."""
    real = roadmap_cache.skeleton_roadmap

    def scrambled(*args, **kwargs):
        g = real(*args, **kwargs)
        out = nx.Graph()
        out.add_nodes_from(reversed(list(g.nodes(data=True))))
        out.add_edges_from(reversed(list(g.edges(data=True))))
        return out

    monkeypatch.setattr(roadmap_cache, "skeleton_roadmap", scrambled)
    root = make_floor_dir(tmp_path / "f")
    first, again = load_stata_map(root), load_stata_map(root)
    assert not first.info["cached"] and again.info["cached"]
    order = lambda g: (list(g.nodes), list(g.edges), [list(g.adj[n]) for n in g])  # noqa: E731
    assert order(first.roadmap.graph) == order(again.roadmap.graph)
    assert dict(first.roadmap.graph.nodes(data=True)) == dict(again.roadmap.graph.nodes(data=True))


def test_roadmap_cache_is_keyed_by_content_not_by_where_the_floor_lies(tmp_path, cache, monkeypatch):
    """Issue 28: the cache used to be keyed by the map's path, so every checkout reading the same data folder
    shared entries, and "cached" was true for a roadmap another checkout's code had built. Now: a copy of the floor
    elsewhere reads the same entry; roadmap code that differs builds its own; "cached" is false exactly when this
    call built the roadmap."""
    import shutil

    builds = []
    real = roadmap_cache.skeleton_roadmap
    monkeypatch.setattr(roadmap_cache, "skeleton_roadmap", lambda *a, **k: builds.append(1) or real(*a, **k))
    root = make_floor_dir(tmp_path / "f")
    assert not load_stata_map(root).info["cached"] and len(builds) == 1
    copy = shutil.copytree(root, tmp_path / "elsewhere" / "f")
    assert load_stata_map(copy).info["cached"] and len(builds) == 1  # same content, another path: one entry
    monkeypatch.setattr(roadmap_cache, "_builder_digest", lambda: "0" * 64)  # another checkout's roadmap code
    other = load_stata_map(copy)
    assert not other.info["cached"] and len(builds) == 2
    assert load_stata_map(root).info["cached"] and len(builds) == 2


def test_map_show_draws_a_stata_floor(tmp_path, cache, capsys):
    root = make_floor_dir(tmp_path / "f")
    out = tmp_path / "floor.png"
    assert main(["map", "show", "--stata", str(root), "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    g = load_stata_map(root).roadmap.graph
    assert (summary["nodes"], summary["edges"], summary["components"]) == (len(g), g.number_of_edges(), 1)
    assert (summary["objects"], summary["regions"], summary["routes"]) == (3, 2, 1)
    places = summary["places"]
    assert places == place_graph(load_stata_map(root)).counts()
    assert set(places) == {"places", "intersection", "door", "end", "region", "open", "doors_snapped", "segments"}
    assert places["region"] == 2 and places["door"] == places["doors_snapped"] == 1  # the one door object
    assert places["segments"] >= 1
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plain = tmp_path / "plain.svg"  # without a place graph, in another format
    map_figure.draw_stata_map(load_stata_map(root), plain)
    assert plain.read_text().lstrip().startswith("<?xml")
    assert main(["map", "show", str(plain), "--stata", str(root), "-o", str(out)]) == 2  # a map file and --stata
    assert main(["map", "show", "somefloor.json", "--stata", str(root), "-o", str(out)]) == 1  # no such map file
    assert main(["map", "show", "-o", str(out)]) == 2


# ---------------------------------------------------------------------------
# the real floor


def test_real_floor_roadmap(tmp_path, cache):
    data = shared_data("stata8")
    floor = load_stata_map(data)
    g = floor.roadmap.graph
    assert nx.is_connected(g)
    # the counts below come from the files, read here independently of the loaders
    tag_lines = lambda f: [s for s in (data / "map" / f).read_text().splitlines() if s.strip()]  # noqa: E731
    assert len(floor.objects) == len(tag_lines("objects.tag"))
    assert sorted(floor.regions) == sorted(s.split()[0][len("tag:") :] for s in tag_lines("regions.tag"))
    with open(data / "directions.csv", newline="") as fh:
        header = next(csv.reader(fh))
    routes = [tuple(h.replace(" to ", " ").split()) for h in header if " to " in h]
    assert floor.routes == tuple(routes) and len(routes) == 10
    grid = read_carmen_map(data / "map" / "occupancy.cmf.gz")
    walls = grid.cells >= 0.5
    for u, v in g.edges:
        xs, ys = sampled_cells(xy(g, u), xy(g, v), grid.resolution)
        assert not walls[xs, ys].any(), (u, v)
    lengths = np.array([d for *_, d in g.edges(data="length")])
    assert lengths.max() <= 2.5
    # every region is reachable: a node inside it, or (for a room the grid leaves unexplored) one within 1 m
    for name in floor.regions:
        inside = floor.region_nodes(name)
        gap = min(floor.distance_to_region(name, *xy(g, n)) for n in g)
        assert inside or gap < 1.0, name
    for start, _goal in floor.routes:
        assert floor.region_nodes(start), start  # every route starts on the roadmap


def _stata_labels(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return [(t.get_text(), t.get_fontsize(), t.get_window_extent(renderer)) for t in fig.axes[0].texts]


def test_stata_map_picture_has_a_legend_and_legible_labels_that_do_not_overlap(tmp_path, cache):
    """map show --stata: axes in metres, a legend naming each kind of thing drawn, object labels at least 15
    pixels tall at the saved resolution, none over another or over a place marker (issue 28, item 7)."""
    import matplotlib.pyplot as plt

    from routekit.backend.draw import point_boxes
    from routekit.backend.stata.places import is_door_name

    floor = load_stata_map(make_floor_dir(tmp_path / "f"))
    places = place_graph(floor)
    fig = map_figure.stata_map_figure(floor, places=places)
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        assert legend[0].startswith("roadmap (") and any(t.startswith("objects (3), names") for t in legend)
        assert any(t.startswith("regions (2)") for t in legend) and any(t.startswith("door (1)") for t in legend)
        labels = _stata_labels(fig)
        names = [t for t, *_ in labels]
        assert set(floor.regions) <= set(names)
        assert any(t == o.name for o in floor.objects if not is_door_name(o.name) for t in names)
        for text, size, _ in labels:
            assert size * map_figure.SAVE_DPI / 72 >= 15, text
        for i, (a, _, box_a) in enumerate(labels):
            for b, _, box_b in labels[i + 1 :]:
                assert not box_a.overlaps(box_b), (a, b)
        markers = point_boxes(ax, [(p.x, p.y) for p in places.places.values()], 6)
        for text, _, label_box in labels:
            if text not in floor.regions:
                assert not any(label_box.overlaps(m) for m in markers), text
    finally:
        plt.close(fig)


def test_real_floor_picture_labels_do_not_overlap(tmp_path, cache):
    import matplotlib.pyplot as plt

    floor = load_stata_map(shared_data("stata8"))
    fig = map_figure.stata_map_figure(floor, places=place_graph(floor))
    try:
        labels = _stata_labels(fig)
        assert len(labels) >= 100  # most objects keep a name
        for i, (a, _, box_a) in enumerate(labels):
            for b, _, box_b in labels[i + 1 :]:
                assert not box_a.overlaps(box_b), (a, b)
    finally:
        plt.close(fig)
