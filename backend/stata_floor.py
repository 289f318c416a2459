"""A Stata-style floor directory as a metric semantic map: roadmap, tagged objects, start/goal regions, perception.

The floor's CARMEN occupancy grid (``map/occupancy.cmf.gz``) becomes a roadmap over free space
(:func:`routekit.backend.roadmap.skeleton_roadmap`) loaded into a :class:`~routekit.backend.maps.Map` (node ids
``n0, n1, ...``, metres); ``map/objects.tag`` gives the named objects and ``map/regions.tag`` the regions that the
route columns of ``directions.csv`` (``R<start> to R<goal>``, read by :mod:`routekit.segment.stata`) name as start
and goal; a map-only floor (``map/`` and no ``directions.csv``) loads with no routes. Tag lines are
``tag:NAME polygon:x,y:x,y:...:`` or ``tag:NAME point:x,y:``, in grid cells; an object's polygon of fewer than 3
distinct vertices or of zero area is read as a point object, with a :class:`TagWarning` (a region's is an error: a
region must have an area).

An object is *visible* from a point when the point lies inside it, or a ray on the grid to one of its vertices
crosses no blocking cell (unknown, or occupancy >= :data:`~routekit.backend.roadmap.FREE_BELOW`; the vertex's own
cell may be occupied, since objects sit on walls), within ``max_range`` metres (default 5 m, the original's range).

The roadmap is built once per map and parameters and cached on disk (``<cache>/stata-roadmaps/``, see
:func:`routekit.segment.plumbing.disk_cache.cache_root`), keyed by content only: the occupancy map's bytes (SHA-256), the
roadmap parameters and the source of the code that builds it (:mod:`routekit.backend.roadmap`). Where the floor
directory lies does not enter the key, so two copies of a floor share one entry, and a checkout whose roadmap code
differs never reads another's roadmap. ``info["cached"]`` is true only when this call read the roadmap from the
cache, false when it built it.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from routekit.segment.plumbing.atomic_write import atomic_write_text
from routekit.segment.plumbing.disk_cache import cache_root
from routekit.segment.plumbing.errors import DataDirError, MapError, RoutekitWarning

from .maps import Map, MapObject
from .occupancy import OccupancyGrid, read_carmen_map
from .roadmap import FREE_BELOW, free_space, skeleton_roadmap, visible_points

__all__ = [
    "Tag",
    "TagWarning",
    "StataMap",
    "read_tags",
    "parse_tags",
    "load_stata_map",
    "cached_roadmap",
    "draw_stata_map",
    "stata_map_figure",
    "ROADMAP_SCHEMA",
    "DEFAULT_MAX_RANGE",
]

ROADMAP_SCHEMA = "routekit-roadmap/1"
DEFAULT_MAX_RANGE = 5.0
_TAG_LINE = re.compile(r"^tag:(?P<name>.+?)\s+(?P<kind>polygon|point):(?P<coords>.*)$")


@dataclass(frozen=True, eq=False)
class Tag:
    """A tagged object or region: its name, ``polygon`` or ``point``, vertices in grid cells, shape in metres."""

    name: str
    kind: str
    cells: np.ndarray = field(repr=False)
    shape: Polygon | Point = field(repr=False)
    line: int = 0

    @property
    def centroid(self) -> tuple[float, float]:
        """Centre of the shape, metres."""
        c = self.shape.centroid
        return float(c.x), float(c.y)


class TagWarning(RoutekitWarning):
    """A tag line read in a way its file does not say: a polygon of fewer than 3 distinct vertices or of zero area,
    read as a point object. The message names the file and line."""


def _coordinates(text: str, *, path, line: int) -> np.ndarray:
    """A tag line's ``x,y:x,y:...`` as an ``(n, 2)`` array of grid cells."""
    points = []
    for item in (p for p in text.split(":") if p.strip()):
        xy = item.split(",")
        try:
            if len(xy) != 2:
                raise ValueError
            x, y = float(xy[0]), float(xy[1])
            if not (np.isfinite(x) and np.isfinite(y)):
                raise ValueError
        except ValueError:
            raise MapError(f"bad coordinate {item!r}: expected x,y (grid cells)", path=path, line=line) from None
        points.append((x, y))
    return np.asarray(points, dtype=float).reshape(-1, 2)


def _polygon(
    cells: np.ndarray, *, resolution: float, degenerate: str, path, line: int
) -> tuple[str, np.ndarray, Polygon | Point]:
    """``(kind, cells, shape)`` of a ``polygon:`` line; a degenerate one as a point (see :func:`parse_tags`)."""
    distinct = np.unique(cells, axis=0)
    if not len(distinct):
        raise MapError("a polygon with no vertices", path=path, line=line)
    shape = shapely.make_valid(Polygon(cells * resolution)) if len(distinct) >= 3 else None
    if shape is not None and shape.area > 0:
        return "polygon", cells, shape
    if degenerate == "error":
        problem = (
            f"a polygon needs at least 3 distinct vertices, got {len(distinct)}"
            if shape is None
            else "polygon of zero area"
        )
        raise MapError(problem, path=path, line=line)
    why = "" if shape is None else " (zero area)"
    warnings.warn(
        f"{'<string>' if path is None else path}:{line}: polygon of {len(distinct)} distinct vertices "
        f"read as a point object{why}",
        TagWarning,
        stacklevel=3,
    )
    centre = distinct.mean(axis=0).reshape(1, 2)
    return "point", centre, Point(centre[0] * resolution)


def parse_tags(text: str, *, resolution: float, path=None, degenerate: str = "point") -> list[Tag]:
    """Parse a tag file's text (blank lines and ``#`` comments skipped).

    A ``polygon`` line of fewer than 3 distinct vertices, or whose polygon has zero area, is read as a point object
    (kind ``"point"``, at the mean of its distinct vertices; ``cells`` is that mean as a ``(1, 2)`` array), with one
    :class:`TagWarning` naming the file and line.

    Parameters
    ----------
    text : str
        The tag file's text.
    resolution : float
        Metres per grid cell.
    path : str or Path, optional
        The file the text is from, for messages (``<string>`` when not given).
    degenerate : {"point", "error"}
        What a degenerate polygon line becomes: a point object with a warning, or a :class:`MapError` (regions).

    Raises
    ------
    MapError
        Naming the file and line: a line that is not ``tag:NAME polygon:...`` / ``point:...`` (an unknown kind), a
        coordinate that is not ``x,y`` numbers, a polygon of no vertices (with ``degenerate="error"``: of fewer than
        3 distinct vertices or of zero area), a point with other than one.

    Warns
    -----
    TagWarning
        Once per degenerate polygon line read as a point object.

    Examples
    --------
    >>> tags = parse_tags("tag:sofa polygon:10,10:20,10:20,15:\\ntag:door point:3,4:", resolution=0.1)
    >>> [(t.name, t.kind, round(t.shape.area, 2)) for t in tags]
    [('sofa', 'polygon', 0.25), ('door', 'point', 0.0)]
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     (lamp,) = parse_tags("tag:lamp polygon:4,6:4,6:4,6:4,6:", resolution=0.5)
    >>> lamp.kind, lamp.centroid, lamp.cells.tolist()
    ('point', (2.0, 3.0), [[4.0, 6.0]])
    >>> [(w.category.__name__, str(w.message)) for w in caught]
    [('TagWarning', '<string>:1: polygon of 1 distinct vertices read as a point object')]
    """
    if degenerate not in ("point", "error"):
        raise ValueError(f"degenerate must be 'point' or 'error', not {degenerate!r}")
    tags = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = _TAG_LINE.match(line)
        if m is None:
            raise MapError("expected 'tag:NAME polygon:x,y:x,y:...:' or 'tag:NAME point:x,y:'", path=path, line=number)
        cells = _coordinates(m["coords"], path=path, line=number)
        if m["kind"] == "point":
            if len(cells) != 1:
                raise MapError(f"a point needs one x,y, got {len(cells)}", path=path, line=number)
            kind, shape = "point", Point(cells[0] * resolution)
        else:
            kind, cells, shape = _polygon(cells, resolution=resolution, degenerate=degenerate, path=path, line=number)
        tags.append(Tag(m["name"].strip(), kind, cells, shape, number))
    return tags


def read_tags(path, *, resolution: float, degenerate: str = "point") -> list[Tag]:
    """Read a tag file (``objects.tag``, ``regions.tag``); see :func:`parse_tags`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MapError("no such tag file", path=path) from None
    except UnicodeDecodeError as exc:
        raise MapError(f"not UTF-8 text (byte {exc.start})", path=path) from None
    return parse_tags(text, resolution=resolution, path=path, degenerate=degenerate)


def _regions(tags: list[Tag], path) -> dict[str, Tag]:
    """Region name to tag; every region a polygon with an area (read with ``degenerate="error"``), named once."""
    regions: dict[str, Tag] = {}
    for t in tags:
        if t.kind != "polygon":
            raise MapError(f"region {t.name!r} must be a polygon", path=path, line=t.line)
        if t.name in regions:
            raise MapError(
                f"duplicate region {t.name!r} (first on line {regions[t.name].line})", path=path, line=t.line
            )
        regions[t.name] = t
    return regions


# ---------------------------------------------------------------------------
# roadmap cache


def _roadmap_params(spacing: float, min_spur: float, min_edge: float, free_below: float, min_area: float) -> dict:
    return {
        "spacing": spacing,
        "min_spur": min_spur,
        "min_edge": min_edge,
        "free_below": free_below,
        "min_area": min_area,
    }


def _builder_digest() -> str:
    """SHA-256 of the source that turns an occupancy grid into a roadmap (:mod:`routekit.backend.roadmap`)."""
    from . import roadmap

    return hashlib.sha256(Path(roadmap.__file__).read_bytes()).hexdigest()


def cached_roadmap(
    map_file,
    grid: OccupancyGrid,
    *,
    spacing: float = 1.5,
    min_spur: float = 1.0,
    min_edge: float = 0.5,
    free_below: float = FREE_BELOW,
    min_area: float = 1.0,
    use_cache: bool = True,
) -> tuple[nx.Graph, np.ndarray, dict]:
    """The roadmap of ``grid`` (read from ``map_file``), from the disk cache when it is current.

    Returns ``(graph, free mask, info)`` where ``info`` has ``cache_file``, ``cached`` (bool) and
    ``build_seconds`` (free-space mask and roadmap, in the build that produced the graph).
    """
    map_file = Path(map_file).resolve()
    digest = hashlib.sha256(map_file.read_bytes()).hexdigest()
    params = _roadmap_params(spacing, min_spur, min_edge, free_below, min_area)
    t0 = time.perf_counter()
    free = free_space(
        grid.cells, free_below=free_below, min_area_cells=max(1, int(round(min_area / grid.resolution**2)))
    )
    code = _builder_digest()
    key = hashlib.sha256(json.dumps([ROADMAP_SCHEMA, digest, params, code], sort_keys=True).encode()).hexdigest()[:20]
    cache_file = cache_root() / "stata-roadmaps" / f"{key}.json"
    if use_cache:
        try:
            doc = json.loads(cache_file.read_text())
            if (
                doc.get("schema") == ROADMAP_SCHEMA
                and doc.get("map_sha256") == digest
                and doc.get("params") == params
                and doc.get("code_sha256") == code
            ):
                return (
                    _graph_from_doc(doc, grid.resolution),
                    free,
                    {"cache_file": str(cache_file), "cached": True, "build_seconds": doc["build_seconds"]},
                )
        except (OSError, ValueError, KeyError, TypeError):
            pass
    print(f"building the roadmap of {map_file} ...", file=sys.stderr)
    graph = skeleton_roadmap(free, grid.resolution, spacing=spacing, min_spur=min_spur, min_edge=min_edge)
    seconds = time.perf_counter() - t0
    doc = {
        "schema": ROADMAP_SCHEMA,
        "map_file": str(map_file),
        "map_sha256": digest,
        "params": params,
        "code_sha256": code,
        "build_seconds": seconds,
        "nodes": [[int(n), list(d["cell"])] for n, d in sorted(graph.nodes(data=True))],
        "edges": [[int(u), int(v)] for u, v in sorted(graph.edges)],
    }
    if use_cache:
        atomic_write_text(cache_file, json.dumps(doc))
    # the graph as the cache will give it back (nodes and edges in sorted order): adjacency order breaks ties in
    # the shortest paths and alignments downstream, so a fresh build must not differ from a cached load
    return (
        _graph_from_doc(doc, grid.resolution),
        free,
        {"cache_file": str(cache_file), "cached": False, "build_seconds": seconds},
    )


def _graph_from_doc(doc: dict, resolution: float) -> nx.Graph:
    g = nx.Graph()
    for n, (i, j) in doc["nodes"]:
        g.add_node(n, cell=(i, j), x=i * resolution, y=j * resolution)
    for u, v in doc["edges"]:
        g.add_edge(
            u,
            v,
            kind="roadmap",
            length=float(np.hypot(g.nodes[u]["x"] - g.nodes[v]["x"], g.nodes[u]["y"] - g.nodes[v]["y"])),
        )
    for n, d in g.degree():
        g.nodes[n]["kind"] = "junction" if d >= 3 else "end" if d <= 1 else "waypoint"
    return g


# ---------------------------------------------------------------------------
# the floor


@dataclass(frozen=True, eq=False)
class StataMap:
    """A floor directory's semantic map.

    Attributes
    ----------
    roadmap : Map
        Nodes ``n0, n1, ...`` with ``x``, ``y`` (metres), ``cell``, ``kind``; ``objects`` as :class:`MapObject`
        (centroid, nearest node).
    objects : tuple of Tag
        ``map/objects.tag``, in file order (``roadmap.objects[k]`` is ``objects[k]``).
    regions : dict
        ``map/regions.tag``: region name to polygon :class:`Tag`.
    routes : tuple of (str, str)
        The distinct ``(start region, goal region)`` pairs of ``directions.csv``'s route columns, in column order
        (empty on a map-only floor, which has no ``directions.csv``).
    info : dict
        ``cache_file``, ``cached``, ``build_seconds`` (see :func:`cached_roadmap`) and the roadmap ``params``.
    """

    path: Path
    grid: OccupancyGrid = field(repr=False)
    free: np.ndarray = field(repr=False)
    roadmap: Map = field(repr=False)
    objects: tuple[Tag, ...] = field(repr=False)
    regions: dict[str, Tag] = field(repr=False)
    routes: tuple[tuple[str, str], ...] = ()
    info: dict = field(default_factory=dict, repr=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def blocked(self) -> np.ndarray:
        """Cells that stop a ray: unknown, or occupancy at least the free threshold (``[x, y]``)."""
        if "blocked" not in self._cache:
            threshold = self.info.get("params", {}).get("free_below", FREE_BELOW)
            self._cache["blocked"] = (self.grid.cells < 0) | (self.grid.cells >= threshold)
        return self._cache["blocked"]

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """The grid cell of a point in metres."""
        return int(round(x / self.grid.resolution)), int(round(y / self.grid.resolution))

    def region_nodes(self, name: str) -> list[str]:
        """Roadmap nodes inside a region's polygon (the start or goal places of a route)."""
        if name not in self.regions:
            raise MapError(f"no region {name!r}", path=self.path / "map" / "regions.tag")
        shape = self.regions[name].shape
        g = self.roadmap.graph
        return [n for n in g if shape.covers(Point(g.nodes[n]["x"], g.nodes[n]["y"]))]

    def distance_to_region(self, name: str, x: float, y: float) -> float:
        """Metres from a point to a region (0 inside it)."""
        return float(self.regions[name].shape.distance(Point(x, y)))

    def visible_objects(self, x: float, y: float, *, max_range: float = DEFAULT_MAX_RANGE) -> list[int]:
        """Indices (into :attr:`objects`) of the objects seen from ``(x, y)`` metres (see the module docstring)."""
        if not self.objects:
            return []
        if "vertices" not in self._cache:
            self._cache["vertices"] = np.vstack([np.rint(t.cells).astype(np.int64) for t in self.objects])
            self._cache["owner"] = np.repeat(np.arange(len(self.objects)), [len(t.cells) for t in self.objects])
        vertices, owner = self._cache["vertices"], self._cache["owner"]
        seen = visible_points(self.blocked, self.cell(x, y), vertices, max_cells=max_range / self.grid.resolution)
        found = set(owner[seen].tolist())
        here = Point(x, y)
        found.update(k for k, t in enumerate(self.objects) if t.kind == "polygon" and t.shape.covers(here))
        return sorted(found)

    def seen_from(self, node: str, *, max_range: float = DEFAULT_MAX_RANGE) -> tuple[int, ...]:
        """:meth:`visible_objects` from a roadmap node, memoised per node and range."""
        key = ("seen", node, max_range)
        if key not in self._cache:
            d = self.roadmap.graph.nodes[node]
            self._cache[key] = tuple(self.visible_objects(d["x"], d["y"], max_range=max_range))
        return self._cache[key]


def load_stata_map(
    path,
    *,
    spacing: float = 1.5,
    min_spur: float = 1.0,
    min_edge: float = 0.5,
    free_below: float = FREE_BELOW,
    min_area: float = 1.0,
    use_cache: bool = True,
) -> StataMap:
    """Load a Stata-style floor directory's map: roadmap (cached), objects, regions and routes.

    Parameters
    ----------
    path : str or Path
        The floor directory: ``map/occupancy.cmf.gz``, ``map/objects.tag``, ``map/regions.tag`` and, unless the
        floor is map-only, ``directions.csv`` (read and checked by :func:`routekit.segment.stata.load_stata_floor`;
        without it :attr:`StataMap.routes` is empty and the name is the directory's).
    spacing, min_spur, min_edge : float
        Roadmap parameters, metres (:func:`~routekit.backend.roadmap.skeleton_roadmap`).
    free_below : float
        Occupancy below which a cell is free.
    min_area : float
        Free regions smaller than this (square metres) are dropped.
    use_cache : bool
        Read and write the roadmap cache.

    Raises
    ------
    DataDirError
        When the directory or a map file is missing, or a route names a region the regions file lacks (or
        ``directions.csv``, when present, is malformed).
    MapError
        For a bad line of a tag file (file and line), a region that is a point or a degenerate polygon.

    Warns
    -----
    TagWarning
        For each degenerate polygon line of ``objects.tag``, read as a point object (:func:`parse_tags`).
    """
    from routekit.segment.stata import check_floor_dir, load_stata_floor

    path = check_floor_dir(path, directions=False)
    # without directions.csv, a map-only floor; the directions give the routes and the floor's name, and their
    # annotations are no part of the map (not read here)
    floor = load_stata_floor(path, annotations=False) if (path / "directions.csv").is_file() else None
    map_file = path / "map" / "occupancy.cmf.gz"
    grid = read_carmen_map(map_file)
    regions_file = path / "map" / "regions.tag"
    regions = _regions(read_tags(regions_file, resolution=grid.resolution, degenerate="error"), regions_file)
    objects = tuple(read_tags(path / "map" / "objects.tag", resolution=grid.resolution))
    directions = floor.directions if floor is not None else []
    routes = tuple(dict.fromkeys((d.start_region, d.goal_region) for d in directions))
    for start, goal in routes:
        for name in (start, goal):
            if name not in regions:
                raise DataDirError(
                    f"route {start} to {goal}: no region {name!r} in {regions_file}",
                    path=path / "directions.csv",
                    line=1,
                )
    graph, free, info = cached_roadmap(
        map_file,
        grid,
        spacing=spacing,
        min_spur=min_spur,
        min_edge=min_edge,
        free_below=free_below,
        min_area=min_area,
        use_cache=use_cache,
    )
    graph = nx.relabel_nodes(graph, {n: f"n{n}" for n in graph})
    info["params"] = _roadmap_params(spacing, min_spur, min_edge, free_below, min_area)
    ids = list(graph)
    xy = np.array([[graph.nodes[n]["x"], graph.nodes[n]["y"]] for n in ids]).reshape(-1, 2)
    map_objects = []
    for t in objects:
        cx, cy = t.centroid
        nearest = ids[int(np.argmin(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)))] if ids else None
        map_objects.append(MapObject(label=t.name, x=cx, y=cy, place=nearest))
    floor_name = (floor.floor if floor is not None else None) or path.name
    roadmap = Map(name=floor_name, graph=graph, objects=tuple(map_objects), source=str(map_file))
    return StataMap(path, grid, free, roadmap, objects, regions, routes, info)


# ---------------------------------------------------------------------------
# drawing


_PLACE_STYLE = {  # place kind: marker, colour, marker size (points); drawn in this order, the last on top
    "region": ("*", "#ffd21f", 12.0),
    "open": ("o", "#17becf", 7.0),
    "intersection": ("^", "#e6007e", 7.5),
    "end": ("X", "#6a3d9a", 6.5),
    "door": ("s", "#a6611a", 4.5),
}
_PLACE_LEGEND = {"region": "region anchor", "open": "open area"}
_SEGMENT_COLOUR = "#ff9f1c"
_LABEL_SIZE = 6.0
_LABEL_GAP = 1.2  # metres: an object's label this close to a drawn label of the same name is left out


def _outline(shape) -> tuple:
    """x and y of a polygon's exterior (the convex hull's for what make_valid split into several parts)."""
    ring = shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior
    return ring.xy


def _place_kinds(place) -> list[str]:
    """Every kind a place has (an intersection may also anchor a region), not only the one :attr:`Place.kind` shows."""
    flags = {
        "intersection": place.intersection,
        "door": bool(place.doors),
        "end": place.end,
        "region": bool(place.regions),
        "open": place.open_area,
    }
    return [k for k, on in flags.items() if on]


def _halo(width: float = 1.6) -> list:
    """A white outline that keeps a label legible over lines and markers."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground="white")]


def _draw_regions(ax, floor: StataMap) -> list:
    """Region outlines and names; the names' text artists."""
    names = []
    for name, region in floor.regions.items():
        xs, ys = _outline(region.shape)
        ax.fill(xs, ys, color="#2ca02c", alpha=0.18, zorder=1)
        ax.plot(xs, ys, color="#2ca02c", lw=0.8, zorder=1)
        cx, cy = region.centroid
        names.append(
            ax.annotate(
                name,
                (cx, cy),
                fontsize=6.5,
                color="#145a14",
                ha="center",
                va="bottom",
                xytext=(0, 4),
                textcoords="offset points",
                fontweight="bold",
                zorder=9,
                path_effects=_halo(2.0),
            )
        )  # above the region's anchor, near its centroid
    return names


def _draw_roadmap(ax, g: nx.Graph) -> None:
    from matplotlib.collections import LineCollection

    ax.add_collection(
        LineCollection(
            [[(g.nodes[u]["x"], g.nodes[u]["y"]), (g.nodes[v]["x"], g.nodes[v]["y"])] for u, v in g.edges],
            colors="#1f4fbf",
            linewidths=0.6,
            zorder=3,
        )
    )
    xy = np.array([[d["x"], d["y"]] for _, d in g.nodes(data=True)]).reshape(-1, 2)
    ax.plot(xy[:, 0], xy[:, 1], ".", color="#1f4fbf", ms=2, zorder=3)


_LABEL_OFFSETS = (
    ((2, 2), "left", "bottom"),
    ((2, -2), "left", "top"),
    ((-2, 2), "right", "bottom"),
    ((-2, -2), "right", "top"),
)


def _label_objects(ax, floor: StataMap, skip, taken: list) -> None:
    """Name the objects but those ``skip`` holds (doors, drawn as places): at most one label per name within
    :data:`_LABEL_GAP` metres, each beside its object where it overlaps no label drawn before (``taken``: the
    window extents of those, extended here), else left out. Call once the figure's layout is final."""
    renderer = ax.figure.canvas.get_renderer()
    drawn: dict[str, list[tuple[float, float]]] = {}
    for t in floor.objects:
        if skip(t.name):
            continue
        cx, cy = t.centroid
        near = drawn.setdefault(t.name, [])
        if any(np.hypot(cx - x, cy - y) < _LABEL_GAP for x, y in near):
            continue
        for offset, ha, va in _LABEL_OFFSETS:
            text = ax.annotate(
                t.name,
                (cx, cy),
                fontsize=_LABEL_SIZE,
                color="#8b1a1a",
                ha=ha,
                va=va,
                zorder=8.5,
                xytext=offset,
                textcoords="offset points",
                path_effects=_halo(),
            )
            box = text.get_window_extent(renderer)
            if not any(box.overlaps(other) for other in taken):
                taken.append(box)
                near.append((cx, cy))
                break
            text.remove()


def _draw_objects(ax, floor: StataMap) -> None:
    from matplotlib.collections import LineCollection

    points = np.array([[t.shape.x, t.shape.y] for t in floor.objects if t.kind == "point"]).reshape(-1, 2)
    ax.plot(points[:, 0], points[:, 1], "o", color="#d62728", ms=2.5, zorder=4)
    outlines = [np.column_stack(_outline(t.shape)) for t in floor.objects if t.kind == "polygon"]
    ax.add_collection(LineCollection(outlines, colors="#d62728", linewidths=0.6, zorder=4))


def _draw_places(ax, floor: StataMap, places) -> list:
    """Corridor segments under the roadmap and a marker per place kind over it; the legend's handles."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    g = floor.roadmap.graph
    runs = [[(g.nodes[n]["x"], g.nodes[n]["y"]) for n in d["nodes"]] for *_, d in places.segments.edges(data=True)]
    ax.add_collection(
        LineCollection(runs, colors=_SEGMENT_COLOUR, linewidths=2.8, alpha=0.65, zorder=2, capstyle="round")
    )
    handles = [
        Line2D(
            [],
            [],
            color=_SEGMENT_COLOUR,
            lw=2.8,
            alpha=0.65,
            label=f"corridor segments ({places.segments.number_of_edges()})",
        )
    ]
    kinds = {n: _place_kinds(p) for n, p in places.places.items()}
    for z, (kind, (marker, colour, size)) in enumerate(_PLACE_STYLE.items()):
        xy = np.array([[places.places[n].x, places.places[n].y] for n, ks in kinds.items() if kind in ks])
        style = {"marker": marker, "color": colour, "ms": size, "mec": "black", "mew": 0.4, "ls": "none"}
        if len(xy):
            ax.plot(xy[:, 0], xy[:, 1], zorder=7 + 0.1 * z, **style)
        handles.append(Line2D([], [], label=f"{_PLACE_LEGEND.get(kind, kind)} ({len(xy)})", **style))
    return handles


def _legend(ax, floor: StataMap, extra: list) -> None:
    """Roadmap, places (``extra``), objects and regions, outside the axes on the right."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    g = floor.roadmap.graph
    handles = [
        Line2D([], [], color="#1f4fbf", lw=0.8, marker=".", ms=4, label=f"roadmap ({g.number_of_nodes()} nodes)"),
        *extra,
        Line2D(
            [], [], color="#d62728", lw=0.8, marker="o", ms=3, label=f"objects ({len(floor.objects)}), names in red"
        ),
        Patch(
            facecolor="#2ca02c",
            alpha=0.35,
            edgecolor="#2ca02c",
            label=f"regions ({len(floor.regions)}), names in green",
        ),
    ]
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7, frameon=True
    )


def draw_stata_map(floor: StataMap, output, *, title: str | None = None, labels: bool = True, places=None) -> None:
    """Draw a floor (:func:`stata_map_figure`: occupancy grid, roadmap, objects with names, regions, a legend) and
    save it at 200 dpi, as PNG or by the suffix of ``output`` (``.png``, ``.svg``, ``.pdf``)."""
    import matplotlib.pyplot as plt

    from routekit.segment.plumbing.atomic_write import atomic_output

    fig = stata_map_figure(floor, title=title, labels=labels, places=places)
    try:
        suffix = str(output).rsplit(".", 1)[-1].lower() if "." in str(output) else "png"
        with atomic_output(output, "wb", encoding=None) as fh:
            fig.savefig(fh, format=suffix, dpi=SAVE_DPI, bbox_inches="tight", pad_inches=0.1)
    finally:
        plt.close(fig)


SAVE_DPI = 200
"""Resolution :func:`draw_stata_map` saves at: an object's 6-point label is about 17 pixels tall."""


def stata_map_figure(floor: StataMap, *, title: str | None = None, labels: bool = True, places=None):
    """The figure :func:`draw_stata_map` saves (the caller closes it): axes in metres, a legend of every kind of
    thing drawn with its count.

    Parameters
    ----------
    floor : StataMap
    title : str, optional
        Default: the floor's name and figures.
    labels : bool, default True
        Name the objects (not doors when ``places`` is given: they are drawn as places), one label per name
        within 1.2 m, each beside its object where it overlaps no other label and no place marker (else left out).
    places : PlaceGraph, optional
        :func:`routekit.backend.stata_places.place_graph` of the floor, drawn over the roadmap: its corridor
        segments as thick lines and each place kind with its own marker, counted in the legend.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .draw import point_boxes
    from .stata_places import is_door_name

    grid = floor.grid
    res = grid.resolution
    cells = grid.cells
    shade = np.where(cells < 0, 0.55, np.where(floor.free, 1.0, np.where(floor.blocked & (cells >= 0.5), 0.0, 0.8)))
    width, height = grid.size_x * res, grid.size_y * res
    scale = 14 / max(width, height)
    fig, ax = plt.subplots(figsize=(max(5, width * scale + 1) + 2.2, max(5, height * scale + 0.5)))
    ax.imshow(
        shade.T,
        origin="lower",
        cmap="gray",
        vmin=0,
        vmax=1,
        extent=(0, width, 0, height),
        interpolation="nearest",
        zorder=0,
    )
    region_names = _draw_regions(ax, floor)
    g = floor.roadmap.graph
    _draw_roadmap(ax, g)
    _draw_objects(ax, floor)
    handles = [] if places is None else _draw_places(ax, floor, places)
    _legend(ax, floor, handles)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        title
        or f"{floor.roadmap.name}: roadmap of {g.number_of_nodes()} nodes, {g.number_of_edges()} "
        f"edges; {len(floor.objects)} objects, {len(floor.regions)} regions"
        + ("" if places is None else f"; {len(places.places)} places"),
        fontsize=9,
    )
    fig.tight_layout()
    if labels:
        ax.apply_aspect()
        renderer = fig.canvas.get_renderer()
        taken = [t.get_window_extent(renderer) for t in region_names]
        if places is not None:  # keep the names off the place markers
            taken += point_boxes(ax, [(p.x, p.y) for p in places.places.values()], 6)
        _label_objects(ax, floor, is_door_name if places is not None else lambda name: False, taken)
    return fig
