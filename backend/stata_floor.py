"""A Stata-style floor directory as a metric semantic map: roadmap, tagged objects, start/goal regions, perception.

The floor's CARMEN occupancy grid (``map/occupancy.cmf.gz``) becomes a roadmap over free space
(:func:`routekit.backend.roadmap.skeleton_roadmap`) loaded into a :class:`~routekit.backend.maps.Map` (node ids
``n0, n1, ...``, metres); ``map/objects.tag`` gives the named objects and ``map/regions.tag`` the regions that the
route columns of ``directions.csv`` (``R<start> to R<goal>``, read by :mod:`routekit.segment.stata`) name as start
and goal. Tag lines are ``tag:NAME polygon:x,y:x,y:...:`` or ``tag:NAME point:x,y:``, in grid cells.

An object is *visible* from a point when the point lies inside it, or a ray on the grid to one of its vertices
crosses no blocking cell (unknown, or occupancy >= :data:`~routekit.backend.roadmap.FREE_BELOW`; the vertex's own
cell may be occupied, since objects sit on walls), within ``max_range`` metres (default 5 m, the original's range).

The roadmap is built once per map file and parameters and cached on disk (``<cache>/stata-roadmaps/``, see
:func:`routekit.backend.disk_cache.cache_root`), keyed by the map file's path and invalidated when its content
(SHA-256) changes.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from routekit.segment.atomic_write import atomic_write_text
from routekit.segment.errors import DataDirError, MapError

from .disk_cache import cache_root
from .maps import Map, MapObject
from .occupancy import OccupancyGrid, read_carmen_map
from .roadmap import FREE_BELOW, free_space, skeleton_roadmap, visible_points

__all__ = ["Tag", "StataMap", "read_tags", "parse_tags", "load_stata_map", "cached_roadmap", "draw_stata_map",
           "ROADMAP_SCHEMA", "DEFAULT_MAX_RANGE"]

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


def parse_tags(text: str, *, resolution: float, path=None) -> list[Tag]:
    """Parse a tag file's text (blank lines and ``#`` comments skipped).

    Raises
    ------
    MapError
        Naming the file and line: a line that is not ``tag:NAME polygon:...`` / ``point:...``, a coordinate that
        is not ``x,y`` numbers, a polygon of fewer than 3 vertices or of zero area, a point with other than one.

    Examples
    --------
    >>> tags = parse_tags("tag:sofa polygon:10,10:20,10:20,15:\\ntag:door point:3,4:", resolution=0.1)
    >>> [(t.name, t.kind, round(t.shape.area, 2)) for t in tags]
    [('sofa', 'polygon', 0.25), ('door', 'point', 0.0)]
    """
    tags = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = _TAG_LINE.match(line)
        if m is None:
            raise MapError("expected 'tag:NAME polygon:x,y:x,y:...:' or 'tag:NAME point:x,y:'", path=path,
                           line=number)
        points = []
        for item in (p for p in m["coords"].split(":") if p.strip()):
            xy = item.split(",")
            try:
                if len(xy) != 2:
                    raise ValueError
                x, y = float(xy[0]), float(xy[1])
                if not (np.isfinite(x) and np.isfinite(y)):
                    raise ValueError
            except ValueError:
                raise MapError(f"bad coordinate {item!r}: expected x,y (grid cells)", path=path,
                               line=number) from None
            points.append((x, y))
        cells = np.asarray(points, dtype=float).reshape(-1, 2)
        if m["kind"] == "point":
            if len(cells) != 1:
                raise MapError(f"a point needs one x,y, got {len(cells)}", path=path, line=number)
            shape = Point(cells[0] * resolution)
        else:
            if len(np.unique(cells, axis=0)) < 3:
                raise MapError(f"a polygon needs at least 3 distinct vertices, got {len(np.unique(cells, axis=0))}",
                               path=path, line=number)
            shape = shapely.make_valid(Polygon(cells * resolution))
            if shape.area <= 0:
                raise MapError("polygon of zero area", path=path, line=number)
        tags.append(Tag(m["name"].strip(), m["kind"], cells, shape, number))
    return tags


def read_tags(path, *, resolution: float) -> list[Tag]:
    """Read a tag file (``objects.tag``, ``regions.tag``); see :func:`parse_tags`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MapError("no such tag file", path=path) from None
    except UnicodeDecodeError as exc:
        raise MapError(f"not UTF-8 text (byte {exc.start})", path=path) from None
    return parse_tags(text, resolution=resolution, path=path)


def _regions(tags: list[Tag], path) -> dict[str, Tag]:
    regions: dict[str, Tag] = {}
    for t in tags:
        if t.kind != "polygon":
            raise MapError(f"region {t.name!r} must be a polygon", path=path, line=t.line)
        if t.name in regions:
            raise MapError(f"duplicate region {t.name!r} (first on line {regions[t.name].line})", path=path,
                           line=t.line)
        regions[t.name] = t
    return regions


# ---------------------------------------------------------------------------
# roadmap cache


def _roadmap_params(spacing: float, min_spur: float, min_edge: float, free_below: float,
                    min_area: float) -> dict:
    return {"spacing": spacing, "min_spur": min_spur, "min_edge": min_edge, "free_below": free_below,
            "min_area": min_area}


def cached_roadmap(map_file, grid: OccupancyGrid, *, spacing: float = 1.5, min_spur: float = 1.0,
                   min_edge: float = 0.5, free_below: float = FREE_BELOW, min_area: float = 1.0,
                   use_cache: bool = True) -> tuple[nx.Graph, np.ndarray, dict]:
    """The roadmap of ``grid`` (read from ``map_file``), from the disk cache when it is current.

    Returns ``(graph, free mask, info)`` where ``info`` has ``cache_file``, ``cached`` (bool) and
    ``build_seconds`` (free-space mask and roadmap, in the build that produced the graph).
    """
    map_file = Path(map_file).resolve()
    digest = hashlib.sha256(map_file.read_bytes()).hexdigest()
    params = _roadmap_params(spacing, min_spur, min_edge, free_below, min_area)
    t0 = time.perf_counter()
    free = free_space(grid.cells, free_below=free_below,
                      min_area_cells=max(1, int(round(min_area / grid.resolution ** 2))))
    key = hashlib.sha1(json.dumps([str(map_file), params], sort_keys=True).encode()).hexdigest()[:16]
    cache_file = cache_root() / "stata-roadmaps" / f"{map_file.parent.parent.name or 'floor'}-{key}.json"
    if use_cache:
        try:
            doc = json.loads(cache_file.read_text())
            if doc.get("schema") == ROADMAP_SCHEMA and doc.get("map_sha256") == digest and doc.get("params") == params:
                return _graph_from_doc(doc, grid.resolution), free, {
                    "cache_file": str(cache_file), "cached": True, "build_seconds": doc["build_seconds"]}
        except (OSError, ValueError, KeyError, TypeError):
            pass
    print(f"building the roadmap of {map_file} ...", file=sys.stderr)
    graph = skeleton_roadmap(free, grid.resolution, spacing=spacing, min_spur=min_spur, min_edge=min_edge)
    seconds = time.perf_counter() - t0
    doc = {"schema": ROADMAP_SCHEMA, "map_file": str(map_file), "map_sha256": digest, "params": params,
           "build_seconds": seconds,
           "nodes": [[int(n), list(d["cell"])] for n, d in sorted(graph.nodes(data=True))],
           "edges": [[int(u), int(v)] for u, v in sorted(graph.edges)]}
    if use_cache:
        atomic_write_text(cache_file, json.dumps(doc))
    return graph, free, {"cache_file": str(cache_file), "cached": False, "build_seconds": seconds}


def _graph_from_doc(doc: dict, resolution: float) -> nx.Graph:
    g = nx.Graph()
    for n, (i, j) in doc["nodes"]:
        g.add_node(n, cell=(i, j), x=i * resolution, y=j * resolution)
    for u, v in doc["edges"]:
        g.add_edge(u, v, kind="roadmap", length=float(np.hypot(g.nodes[u]["x"] - g.nodes[v]["x"],
                                                               g.nodes[u]["y"] - g.nodes[v]["y"])))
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
        The distinct ``(start region, goal region)`` pairs of ``directions.csv``'s route columns, in column order.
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


def load_stata_map(path, *, spacing: float = 1.5, min_spur: float = 1.0, min_edge: float = 0.5,
                   free_below: float = FREE_BELOW, min_area: float = 1.0, use_cache: bool = True) -> StataMap:
    """Load a Stata-style floor directory's map: roadmap (cached), objects, regions and routes.

    Parameters
    ----------
    path : str or Path
        The floor directory (``directions.csv``, ``map/occupancy.cmf.gz``, ``map/objects.tag``,
        ``map/regions.tag``).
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
        When the directory or a required file is missing, or a route names a region the regions file lacks.
    MapError
        For a bad line of a tag file (file and line).
    """
    from routekit.segment.stata import load_stata_floor

    path = Path(path)
    floor = load_stata_floor(path)
    map_file = path / "map" / "occupancy.cmf.gz"
    grid = read_carmen_map(map_file)
    regions_file = path / "map" / "regions.tag"
    regions = _regions(read_tags(regions_file, resolution=grid.resolution), regions_file)
    objects = tuple(read_tags(path / "map" / "objects.tag", resolution=grid.resolution))
    routes = tuple(dict.fromkeys((d.start_region, d.goal_region) for d in floor.directions))
    for start, goal in routes:
        for name in (start, goal):
            if name not in regions:
                raise DataDirError(f"route {start} to {goal}: no region {name!r} in {regions_file}",
                                   path=path / "directions.csv", line=1)
    graph, free, info = cached_roadmap(map_file, grid, spacing=spacing, min_spur=min_spur, min_edge=min_edge,
                                       free_below=free_below, min_area=min_area, use_cache=use_cache)
    graph = nx.relabel_nodes(graph, {n: f"n{n}" for n in graph})
    info["params"] = _roadmap_params(spacing, min_spur, min_edge, free_below, min_area)
    ids = list(graph)
    xy = np.array([[graph.nodes[n]["x"], graph.nodes[n]["y"]] for n in ids]).reshape(-1, 2)
    map_objects = []
    for t in objects:
        cx, cy = t.centroid
        nearest = ids[int(np.argmin(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)))] if ids else None
        map_objects.append(MapObject(label=t.name, x=cx, y=cy, place=nearest))
    roadmap = Map(name=floor.floor or path.name, graph=graph, objects=tuple(map_objects), source=str(map_file))
    return StataMap(path, grid, free, roadmap, objects, regions, routes, info)


# ---------------------------------------------------------------------------
# drawing


def draw_stata_map(floor: StataMap, output, *, title: str | None = None, labels: bool = True) -> None:
    """Draw a floor: occupancy grid, roadmap, objects (with names) and regions; save as PNG (or by suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from routekit.segment.atomic_write import atomic_output

    grid = floor.grid
    res = grid.resolution
    cells = grid.cells
    shade = np.where(cells < 0, 0.55, np.where(floor.free, 1.0, np.where(floor.blocked & (cells >= 0.5), 0.0, 0.8)))
    width, height = grid.size_x * res, grid.size_y * res
    scale = 14 / max(width, height)
    fig, ax = plt.subplots(figsize=(max(5, width * scale + 1), max(5, height * scale + 0.5)))
    ax.imshow(shade.T, origin="lower", cmap="gray", vmin=0, vmax=1, extent=(0, width, 0, height),
              interpolation="nearest", zorder=0)
    for name, region in floor.regions.items():
        xs, ys = region.shape.exterior.xy if region.shape.geom_type == "Polygon" else region.shape.convex_hull.exterior.xy
        ax.fill(xs, ys, color="#2ca02c", alpha=0.18, zorder=1)
        ax.plot(xs, ys, color="#2ca02c", lw=0.8, zorder=1)
        cx, cy = region.centroid
        ax.annotate(name, (cx, cy), fontsize=6, color="#145a14", ha="center", va="center", fontweight="bold", zorder=6)
    g = floor.roadmap.graph
    for u, v in g.edges:
        ax.plot([g.nodes[u]["x"], g.nodes[v]["x"]], [g.nodes[u]["y"], g.nodes[v]["y"]], color="#1f4fbf", lw=0.6,
                zorder=2)
    xy = np.array([[d["x"], d["y"]] for _, d in g.nodes(data=True)]).reshape(-1, 2)
    ax.plot(xy[:, 0], xy[:, 1], ".", color="#1f4fbf", ms=2, zorder=3)
    for t in floor.objects:
        if t.kind == "point":
            ax.plot(t.shape.x, t.shape.y, "o", color="#d62728", ms=2.5, zorder=4)
        else:
            xs, ys = t.shape.exterior.xy if t.shape.geom_type == "Polygon" else t.shape.convex_hull.exterior.xy
            ax.plot(xs, ys, color="#d62728", lw=0.6, zorder=4)
        if labels:
            cx, cy = t.centroid
            ax.annotate(t.name, (cx, cy), fontsize=3.5, color="#8b1a1a", ha="left", va="bottom", zorder=5,
                        xytext=(1, 1), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{floor.roadmap.name}: roadmap of {g.number_of_nodes()} nodes, {g.number_of_edges()} "
                 f"edges; {len(floor.objects)} objects, {len(floor.regions)} regions", fontsize=9)
    fig.tight_layout()
    suffix = str(output).rsplit(".", 1)[-1].lower() if "." in str(output) else "png"
    with atomic_output(output, "wb", encoding=None) as fh:
        fig.savefig(fh, format=suffix, dpi=200)
    plt.close(fig)
