"""A place graph of a Stata-style floor that route directions can talk about: intersections, doors, dead ends and
regions, with the corridor runs between them.

The skeleton roadmap (:func:`routekit.backend.stata.floor_map.load_stata_map`) has a node every 1.5 m and a junction
wherever the medial axis forks -- at short spurs into door recesses and all over the mesh of an open area. People
name fewer, coarser things. :func:`place_graph` marks, on the roadmap's own nodes:

- **intersections**: roadmap junctions joined by edges of at most ``merge`` metres form one cluster; a cluster is an
  intersection when at least three *arms* leave it (an arm is the chain of roadmap nodes from the cluster to the
  next junction or end; an arm that ends in a dead end within ``min_arm`` metres is a spur and does not count) and
  its nodes' clearance (metres to the nearest blocked cell) stays below ``open_clearance`` -- wider than that it is
  an *open area* (a lobby or lounge), whose junctions are places (``open``) but not intersections;
- **ends**: roadmap ends whose arm is at least ``min_arm`` long ("the end of the hall");
- **doors**: every object whose name has the word *door* (``map/objects.tag``), snapped to its nearest roadmap node
  within ``door_snap`` metres; the object's position against the direction of travel says on which side a walker
  passes it (:func:`side_of`);
- **regions**: each region's *anchor*, its node nearest the region's centroid among the nodes inside it (the node
  nearest the region when none lies inside) -- the start and goal places of the routes (:func:`region_anchor`);
- **open areas**, spread: an open area's junction cluster gives one place, which can leave the middle of a wide
  hall (whose skeleton is one line, with no junction) or parts of a lobby far from every place; so the roadmap
  nodes with more than ``open_clearance`` of free space around them that lie farther than ``open_spacing`` metres
  along the roadmap from every other place are thinned to more places, until each lies within that of one
  (:func:`open_area_places`).

The corridor runs between places become the place graph's edges (``segments``: a run of roadmap nodes between two
places, with its length). Nothing here names a floor: every threshold is metres, read from the directory's grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np

__all__ = [
    "Place",
    "PlaceGraph",
    "place_graph",
    "open_area_places",
    "region_anchor",
    "side_of",
    "is_door_name",
    "PLACE_KINDS",
]

PLACE_KINDS = ("intersection", "door", "end", "region", "open")
"""Kinds a place can have, in the order :attr:`Place.kind` picks the one it shows."""


def is_door_name(name: str) -> bool:
    """An object whose name has the word ``door`` or ``doors`` (``door``, ``glass doors``; not ``doorstop``)."""
    return any(w in ("door", "doors") for w in name.lower().replace("_", " ").replace("-", " ").split())


def region_anchor(floor, name: str) -> str:
    """A region's anchor node: inside the region's polygon, nearest its centroid (ties by node order); the node
    nearest the region when none lies inside."""
    g = floor.roadmap.graph
    nodes = list(g)
    order = {n: k for k, n in enumerate(nodes)}
    inside = floor.region_nodes(name)
    if inside:
        cx, cy = floor.regions[name].centroid
        return min(inside, key=lambda n: (float(np.hypot(g.nodes[n]["x"] - cx, g.nodes[n]["y"] - cy)), order[n]))
    return min(nodes, key=lambda n: (floor.distance_to_region(name, g.nodes[n]["x"], g.nodes[n]["y"]), order[n]))


def side_of(heading: float, dx: float, dy: float, *, ahead_within: float = 0.6) -> str:
    """``"left"``, ``"right"`` or ``"ahead"``: where a point offset ``(dx, dy)`` metres lies for a walker facing
    ``heading`` degrees (counter-clockwise from +x); within ``ahead_within`` metres of the line of travel it is
    ``"ahead"`` (a door across the corridor, walked through).

    >>> side_of(0.0, 1.0, 1.0), side_of(0.0, 1.0, -1.0), side_of(90.0, 0.2, 3.0)
    ('left', 'right', 'ahead')
    """
    t = np.radians(heading)
    lateral = -np.sin(t) * dx + np.cos(t) * dy
    if abs(lateral) <= ahead_within:
        return "ahead"
    return "left" if lateral > 0 else "right"


@dataclass(frozen=True)
class Place:
    """A roadmap node that directions can name. ``doors`` are indices into the floor's objects; ``regions`` the
    regions it anchors; ``cluster`` the intersection or open-area cluster id (-1 for none)."""

    node: str
    x: float
    y: float
    intersection: bool = False
    end: bool = False
    open_area: bool = False
    doors: tuple[int, ...] = ()
    regions: tuple[str, ...] = ()
    cluster: int = -1

    @property
    def kind(self) -> str:
        """The first of :data:`PLACE_KINDS` that applies."""
        if self.intersection:
            return "intersection"
        if self.doors:
            return "door"
        if self.end:
            return "end"
        if self.regions:
            return "region"
        return "open"


@dataclass(frozen=True, eq=False)
class PlaceGraph:
    """The places of a floor (see the module docstring).

    Attributes
    ----------
    places : dict
        Roadmap node to :class:`Place`.
    cluster_of : dict
        Roadmap node to the id of the intersection cluster it belongs to (only intersection clusters).
    door_node : dict
        Door object index to the roadmap node it was snapped to.
    clearance : dict
        Roadmap node to metres of free space around it (distance to the nearest blocked cell).
    segments : networkx.Graph
        Places joined by corridor runs: edge attributes ``length`` (metres) and ``nodes`` (the run's roadmap
        nodes, end to end).
    arms : dict
        Intersection place to the first roadmap edge (a frozenset of two nodes) of each of its cluster's arms that
        are not spurs: an unknown-map follower counts the place as an intersection only once three of them are
        known (:meth:`routekit.follow.stata.environment.StataEnvironment.is_target`).
    params : dict
        The thresholds it was built with.
    """

    places: dict = field(repr=False)
    cluster_of: dict = field(repr=False)
    door_node: dict = field(repr=False)
    clearance: dict = field(repr=False)
    segments: nx.Graph = field(repr=False)
    params: dict = field(default_factory=dict)
    arms: dict = field(default_factory=dict, repr=False)

    def counts(self) -> dict:
        """How many places of each kind, intersection clusters and segments (for ``map show --json``)."""
        out = {k: 0 for k in PLACE_KINDS}
        for p in self.places.values():
            out["intersection"] += p.intersection
            out["door"] += bool(p.doors)
            out["end"] += p.end
            out["region"] += bool(p.regions)
            out["open"] += p.open_area
        return {
            "places": len(self.places),
            **out,
            "doors_snapped": len(self.door_node),
            "segments": self.segments.number_of_edges(),
        }


def _arms(g: nx.Graph, cluster: set, is_stop) -> list[tuple[float, str, tuple[str, str]]]:
    """(length, far node, first edge) of every chain leaving ``cluster`` until a node where ``is_stop`` holds."""
    out = []
    for u in cluster:
        for v in g.adj[u]:
            if v in cluster:
                continue
            length, prev, cur = g.edges[u, v]["length"], u, v
            while not is_stop(cur) and g.degree(cur) == 2:
                nxt = next(w for w in g.adj[cur] if w != prev)
                length += g.edges[cur, nxt]["length"]
                prev, cur = cur, nxt
                if cur in cluster:
                    break
            out.append((length, cur, (u, v)))
    return out


def open_area_places(
    g: nx.Graph, clearance: dict, *, open_clearance: float = 2.0, spacing: float = 4.0, taken=()
) -> tuple:
    """Roadmap nodes that spread places over the open areas, in the roadmap's node order.

    The *wide* nodes (more than ``open_clearance`` metres of free space around them) are visited widest first (ties
    by node order); one becomes a place when it lies farther than ``spacing`` metres along the roadmap (edge
    ``length``) from every node of ``taken`` (the places already marked) and every node picked before. So every
    wide node ends within ``spacing`` metres along the roadmap of a place, the picks lie more than ``spacing``
    apart, and they sit where the space is widest -- the middle of a lobby rather than its rim.

    Parameters
    ----------
    g : networkx.Graph
        The roadmap: edges with ``length`` (metres).
    clearance : dict
        Node to metres of free space around it (:attr:`PlaceGraph.clearance`).
    open_clearance : float, default 2.0
        Nodes with more free space around them than this are wide.
    spacing : float, default 4.0
        Metres along the roadmap within which a place covers a wide node.
    taken : iterable of nodes
        Places already marked; a wide node near one needs no other.

    Examples
    --------
    >>> g = nx.path_graph([f"n{k}" for k in range(8)])   # a hall 14 m long, nodes 2 m apart
    >>> nx.set_edge_attributes(g, 2.0, "length")
    >>> wide = {"n0": 1.0, "n1": 2.5, "n2": 3.0, "n3": 3.5, "n4": 3.5, "n5": 3.0, "n6": 2.5, "n7": 1.0}
    >>> open_area_places(g, wide)   # n3 first (widest, then node order), then what lies over 4 m from it
    ('n3', 'n6')
    >>> open_area_places(g, wide, taken=["n1"])   # n1 covers n1 to n3: n4 is the widest left
    ('n4',)
    """
    order = {n: k for k, n in enumerate(g)}
    wide = sorted((n for n in g if clearance[n] > open_clearance), key=lambda n: (-clearance[n], order[n]))
    taken = list(taken)
    near = set(nx.multi_source_dijkstra_path_length(g, taken, cutoff=spacing, weight="length")) if taken else set()
    picked = []
    for n in wide:
        if n not in near:
            picked.append(n)
            near.update(nx.single_source_dijkstra_path_length(g, n, cutoff=spacing, weight="length"))
    return tuple(sorted(picked, key=order.__getitem__))


def place_graph(
    floor,
    *,
    merge: float = 2.5,
    min_arm: float = 2.0,
    open_clearance: float = 2.0,
    door_snap: float = 3.0,
    open_spacing: float = 4.0,
    regions: bool = True,
) -> PlaceGraph:
    """The place graph of a :class:`~routekit.backend.stata.floor_map.StataMap` (module docstring).

    Parameters
    ----------
    floor : StataMap
    merge : float, default 2.5
        Junctions joined by an edge at most this long (metres) are one intersection.
    min_arm : float, default 2.0
        Shorter dead-end arms are spurs: they make no intersection and no end.
    open_clearance : float, default 2.0
        A junction cluster whose widest node has more free space around it than this (metres) is an open area.
    door_snap : float, default 3.0
        A door object farther than this from every roadmap node is left unsnapped.
    open_spacing : float, default 4.0
        Nodes wider than ``open_clearance`` farther than this along the roadmap from every place are thinned to
        more open-area places (:func:`open_area_places`).
    regions : bool, default True
        Mark each region's anchor as a place. False leaves the regions out, so that nothing of the floor's
        annotation of start and goal areas shapes the places (the global decoder's choice: a user's map has no
        such annotation; the decoder adds the start region's anchor itself).

    Examples
    --------
    >>> import networkx as nx
    >>> from types import SimpleNamespace as NS
    >>> g = nx.Graph()
    >>> for n, (x, y) in {"a": (0, 0), "b": (5, 0), "c": (10, 0), "d": (5, 5), "e": (5, -0.5)}.items():
    ...     g.add_node(n, x=float(x), y=float(y), cell=(int(x * 10), int(y * 10)))
    >>> g.add_edges_from([("a", "b"), ("b", "c"), ("b", "d"), ("b", "e")])
    >>> for u, v in g.edges: g.edges[u, v]["length"] = float(np.hypot(g.nodes[u]["x"] - g.nodes[v]["x"],
    ...                                                                  g.nodes[u]["y"] - g.nodes[v]["y"]))
    >>> free = np.zeros((120, 120), bool)   # narrow corridors along the edges (all free: b would be an open area)
    >>> free[:101, :3] = free[48:53, :51] = True
    >>> floor = NS(roadmap=NS(graph=g), free=free, grid=NS(resolution=0.1), objects=(), regions={})
    >>> pg = place_graph(floor)
    >>> sorted((n, p.kind) for n, p in pg.places.items())   # e is a 0.5 m spur: b is a T-junction of 3 arms
    [('a', 'end'), ('b', 'intersection'), ('c', 'end'), ('d', 'end')]
    """
    g = floor.roadmap.graph
    clearance = _clearance(floor, g)
    flags = _Flags()
    flag = flags.flag
    cluster_of, arm_edges = _junction_places(
        g, clearance, flag, merge=merge, min_arm=min_arm, open_clearance=open_clearance
    )
    for n in g:  # the dead ends whose arm is no spur
        if g.degree(n) <= 1 and (not (arm := _arms(g, {n}, lambda m: g.degree(m) != 2)) or arm[0][0] >= min_arm):
            flag(n, end=True)
    ids = list(g)
    door_node = _door_places(floor, g, flag, door_snap=door_snap)
    for name in floor.regions if regions else ():
        flag(region_anchor(floor, name), regions=(name,))
    for n in open_area_places(g, clearance, open_clearance=open_clearance, spacing=open_spacing, taken=list(flags)):
        flag(n, open_area=True)
    places = {n: Place(n, float(g.nodes[n]["x"]), float(g.nodes[n]["y"]), **f) for n, f in flags.items()}
    places = {n: places[n] for n in ids if n in places}
    params = {"merge": merge, "min_arm": min_arm, "open_clearance": open_clearance, "door_snap": door_snap}
    params.update(open_spacing=open_spacing, regions=regions)
    return PlaceGraph(places, cluster_of, door_node, clearance, _segments(g, places), params, arm_edges)


class _Flags(dict):
    """What marks each node a place: ``{node: {flag: value}}``; a tuple value (doors, regions) accumulates."""

    def flag(self, n, **kw) -> None:
        f = self.setdefault(n, {})
        for k, v in kw.items():
            f[k] = f.get(k, ()) + v if isinstance(v, tuple) else v


def _clearance(floor, g: nx.Graph) -> dict:
    """Per roadmap node, the metres of free space around it (to the nearest cell that is not free)."""
    from scipy import ndimage

    res = floor.grid.resolution
    dist = ndimage.distance_transform_edt(floor.free) * res
    clearance = {}
    for n, d in g.nodes(data=True):
        i, j = (int(v) for v in d.get("cell", (round(d["x"] / res), round(d["y"] / res))))
        i = min(max(i, 0), dist.shape[0] - 1)
        j = min(max(j, 0), dist.shape[1] - 1)
        clearance[n] = float(dist[i, j])
    return clearance


def _junction_places(g: nx.Graph, clearance: dict, flag, *, merge: float, min_arm: float, open_clearance: float):
    """Flag each cluster of junctions (joined by edges of at most ``merge`` metres) at its node nearest the
    cluster's mean: an open area when wider than ``open_clearance``, else an intersection when three real arms
    leave it. ``(cluster of each intersection node, the arms' edges of each intersection place)``."""
    junctions = [n for n in g if g.degree(n) >= 3]
    jg = nx.Graph()
    jg.add_nodes_from(junctions)
    jg.add_edges_from(
        (u, v) for u, v, d in g.edges(data=True) if g.degree(u) >= 3 and g.degree(v) >= 3 and d["length"] <= merge
    )
    cluster_of: dict[str, int] = {}
    arm_edges: dict[str, tuple] = {}
    for cid, comp in enumerate(sorted(nx.connected_components(jg), key=lambda c: min(c, key=str))):
        comp = set(comp)
        arms = _arms(g, comp, lambda n: g.degree(n) >= 3)
        real = [a for a in arms if not (g.degree(a[1]) <= 1 and a[0] < min_arm)]
        xs = np.array([[g.nodes[n]["x"], g.nodes[n]["y"]] for n in comp])
        rep = min(comp, key=lambda n: (float(np.hypot(*(xs.mean(0) - (g.nodes[n]["x"], g.nodes[n]["y"])))), str(n)))
        if max(clearance[n] for n in comp) > open_clearance:
            flag(rep, open_area=True, cluster=cid)
        elif len(real) >= 3:
            flag(rep, intersection=True, cluster=cid)
            arm_edges[rep] = tuple(frozenset(a[2]) for a in real)
            for n in comp:
                cluster_of[n] = cid
    return cluster_of, arm_edges


def _door_places(floor, g: nx.Graph, flag, *, door_snap: float) -> dict:
    """Flag every door object's nearest roadmap node (within ``door_snap`` metres); ``{object index: node}``."""
    ids = list(g)
    xy = np.array([[g.nodes[n]["x"], g.nodes[n]["y"]] for n in ids]).reshape(-1, 2)
    door_node = {}
    for k, t in enumerate(floor.objects):
        if not is_door_name(t.name) or not len(xy):
            continue
        cx, cy = t.centroid
        d = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)
        j = int(np.argmin(d))
        if d[j] <= door_snap:
            door_node[k] = ids[j]
            flag(ids[j], doors=(k,))
    return door_node


def _segments(g: nx.Graph, places: dict) -> nx.Graph:
    """Places joined by the corridor runs between them (a run stops at the first place it meets)."""
    seg = nx.Graph()
    seg.add_nodes_from(places)
    for p in places:
        for v in g.adj[p]:
            run, length, prev, cur = [p, v], g.edges[p, v]["length"], p, v
            seen = {p, v}
            while cur not in places:
                nxt = [w for w in g.adj[cur] if w != prev and w not in seen]
                if len(nxt) != 1:
                    break
                length += g.edges[cur, nxt[0]]["length"]
                prev, cur = cur, nxt[0]
                run.append(cur)
                seen.add(cur)
            if cur in places and cur != p and (not seg.has_edge(p, cur) or seg.edges[p, cur]["length"] > length):
                seg.add_edge(p, cur, length=float(length), nodes=tuple(run))
    return seg
