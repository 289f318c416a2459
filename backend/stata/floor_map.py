"""A Stata-style floor directory as a metric semantic map: roadmap, tagged objects, start/goal regions, perception.

The floor's CARMEN occupancy grid (``map/occupancy.cmf.gz``) becomes a roadmap over free space
(:func:`routekit.backend.roadmap.skeleton_roadmap`) loaded into a :class:`~routekit.backend.maps.Map` (node ids ``n0,
n1, ...``, metres); ``map/objects.tag`` gives the named objects and ``map/regions.tag`` the regions that the route
columns of ``directions.csv`` (``R<start> to R<goal>``, read by :mod:`routekit.segment.stata`) name as start and goal; a
map-only floor (``map/`` and no ``directions.csv``) loads with no routes. Tag lines (:mod:`routekit.backend.stata.tags`)
are ``tag:NAME polygon:x,y:x,y:...:`` or ``tag:NAME point:x,y:``, in grid cells; an object's polygon of fewer than 3
distinct vertices or of zero area is read as a point object, with a :class:`TagWarning` (a region's is an error: a
region must have an area).

An object is *visible* from a point when the point lies inside it, or a ray on the grid to one of its vertices
crosses no blocking cell (unknown, or occupancy >= :data:`~routekit.backend.roadmap.FREE_BELOW`; the vertex's own
cell may be occupied, since objects sit on walls), within ``max_range`` metres (default 5 m, the original's range).

The roadmap is cached on disk (:mod:`routekit.backend.stata.roadmap_cache`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np
from shapely.geometry import Point

from routekit.segment.plumbing.errors import DataDirError, MapError

from ..maps import Map, MapObject
from ..occupancy import OccupancyGrid, read_carmen_map
from ..roadmap import FREE_BELOW, visible_points
from .roadmap_cache import _roadmap_params, cached_roadmap
from .tags import Tag, _regions, read_tags

__all__ = ["DEFAULT_MAX_RANGE", "StataMap", "load_stata_map"]


DEFAULT_MAX_RANGE = 5.0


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
    routes = _routes(floor, regions, regions_file)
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
    floor_name = (floor.floor if floor is not None else None) or path.name
    roadmap = Map(name=floor_name, graph=graph, objects=_map_objects(graph, objects), source=str(map_file))
    return StataMap(path, grid, free, roadmap, objects, regions, routes, info)


def _routes(floor, regions: dict, regions_file: Path) -> tuple[tuple[str, str], ...]:
    """The distinct ``(start region, goal region)`` pairs of the floor's directions (none without them), each
    region one of ``regions``."""
    directions = floor.directions if floor is not None else []
    routes = tuple(dict.fromkeys((d.start_region, d.goal_region) for d in directions))
    for start, goal in routes:
        for name in (start, goal):
            if name not in regions:
                raise DataDirError(
                    f"route {start} to {goal}: no region {name!r} in {regions_file}",
                    path=floor.path / "directions.csv",
                    line=1,
                )
    return routes


def _map_objects(graph: nx.Graph, objects) -> tuple[MapObject, ...]:
    """Each tagged object at its centroid, attached to its nearest roadmap node."""
    ids = list(graph)
    xy = np.array([[graph.nodes[n]["x"], graph.nodes[n]["y"]] for n in ids]).reshape(-1, 2)
    map_objects = []
    for t in objects:
        cx, cy = t.centroid
        nearest = ids[int(np.argmin(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)))] if ids else None
        map_objects.append(MapObject(label=t.name, x=cx, y=cy, place=nearest))
    return tuple(map_objects)
