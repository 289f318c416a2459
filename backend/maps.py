"""Maps as graphs with metric coordinates, poses, and the office-floor JSON format.

A :class:`Map` is an undirected networkx graph whose nodes are *places* with
``x``, ``y`` in metres and a ``kind``, and whose edges carry a ``kind`` and a
``length``. Nothing in it is office-specific:

* office floors (this module's JSON format) have places of kind
  ``intersection``, ``hall_end``, ``corner``, ``junction`` (where a door branches
  off the hallway track) and ``door`` (with an ``office`` attribute), and edges
  of kind ``hallway`` and ``door`` -- the CRF paper's "track running down the
  halls of the virtual building, with branches into the office doors";
* grid maps (SAIL) put an ``objects`` tuple on places and ``floor`` / ``wall``
  attributes on edges;
* graphs derived from an occupancy grid add :class:`MapObject` entries with
  positions to ``Map.objects``.

A :class:`Pose` is a place plus a heading in degrees, counter-clockwise from
the +x axis (0 = +x, 90 = +y), so four-heading grid poses are the special case
heading in {0, 90, 180, 270}.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from routekit.segment.plumbing.errors import MapError, ParameterError

__all__ = ["Pose", "MapObject", "Map", "load_floor", "load_maps", "FLOOR_SCHEMA", "PLACE_KINDS"]

FLOOR_SCHEMA = "routekit-floor/1"
PLACE_KINDS = ("intersection", "hall_end", "corner")
DOOR_OFFSET_M = 1.0
"""How far a door's place lies from the hallway track (metres); only drawing and side-finding use it."""


@dataclass(frozen=True, order=True)
class Pose:
    """Where the robot is and which way it faces.

    Parameters
    ----------
    place : str
        Id of a place (graph node) of the map.
    heading : float
        Direction of travel in degrees, counter-clockwise from +x, in [0, 360).
    """

    place: str
    heading: float

    def __post_init__(self):
        object.__setattr__(self, "heading", float(self.heading) % 360.0)

    def __str__(self) -> str:
        return f"{self.place}@{self.heading:g}"

    @classmethod
    def parse(cls, text: str) -> Pose:
        """Read ``"A3@90"`` (place, ``@``, heading in degrees)."""
        place, sep, heading = text.rpartition("@")
        try:
            if not sep or not place:
                raise ValueError
            return cls(place, float(heading))
        except ValueError:
            raise ValueError(f"bad pose {text!r}: expected PLACE@HEADING, e.g. A3@90") from None


@dataclass(frozen=True)
class MapObject:
    """A labelled object with a position (metres), e.g. from an occupancy-grid map's tags."""

    label: str
    x: float
    y: float
    place: str | None = None


@dataclass(frozen=True, eq=False)
class Map:
    """A map: a networkx graph of places plus labelled objects.

    Node attributes: ``kind`` (str), ``x``, ``y`` (float, metres) and any others
    (``office`` for doors, ``objects`` for grid places). Edge attributes:
    ``kind`` (str), ``length`` (float, metres) and any others (``floor``,
    ``wall``). Treat the graph as read-only: motion caches derived from it.
    """

    name: str
    graph: nx.Graph
    objects: tuple[MapObject, ...] = ()
    source: str | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def position(self, place: str) -> np.ndarray:
        """``(x, y)`` of a place, in metres."""
        node = self.graph.nodes[place]
        return np.array([node["x"], node["y"]], dtype=float)

    def heading_to(self, a: str, b: str) -> float:
        """Heading (degrees) of the straight line from place ``a`` to place ``b``."""
        d = self.position(b) - self.position(a)
        return math.degrees(math.atan2(d[1], d[0])) % 360.0

    def headings_at(self, place: str) -> list[float]:
        """The headings (degrees, sorted) of the hallway and door edges leaving ``place``: the ways one can face
        along the map there."""
        return sorted({round(self.heading_to(place, nb), 6) % 360.0 for nb in self.graph[place]})

    def is_grid(self) -> bool:
        """Every edge runs along x or y, so every heading along the map is a multiple of 90 degrees (the office
        floors, SAIL's maps)."""
        return all(round(self.heading_to(u, v), 6) % 90.0 == 0.0 for u, v in self.graph.edges())

    def check_heading(self, pose: Pose) -> None:
        """Refuse a pose whose heading the map cannot have: on a grid floor a heading that is not a multiple of 90,
        elsewhere one that is not along an edge leaving the pose's place.

        Raises
        ------
        ParameterError
            Naming the heading and the headings allowed.

        Examples
        --------
        >>> import networkx as nx
        >>> g = nx.Graph()
        >>> g.add_node("A", x=0.0, y=0.0); g.add_node("B", x=5.0, y=0.0)
        >>> g.add_edge("A", "B", kind="hallway", length=5.0)
        >>> Map("tiny", g).check_heading(Pose("A", 45))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        routekit.segment.plumbing.errors.ParameterError: heading 45 at A: tiny is a grid floor, so a heading is a multiple of 90 ...
        """
        h = round(pose.heading, 6) % 360.0
        if self.is_grid():
            if h % 90.0:
                raise ParameterError(
                    f"heading {pose.heading:g} at {pose.place}: {self.name} is a grid floor, so a heading "
                    "is a multiple of 90 (0, 90, 180 or 270)"
                )
            return
        allowed = self.headings_at(pose.place)
        if not any(math.isclose(h, a, abs_tol=1e-6) for a in allowed):
            shown = ", ".join(f"{a:g}" for a in allowed) or "none (no edge leaves it)"
            raise ParameterError(f"heading {pose.heading:g} at {pose.place}: the map's headings there are {shown}")

    def places_of_kind(self, *kinds: str) -> list[str]:
        """Ids of the places whose ``kind`` is one of ``kinds``, in insertion order."""
        return [n for n, k in self.graph.nodes(data="kind") if k in kinds]

    def doors(self) -> dict[str, str]:
        """``{door place id: office id}`` of every door."""
        return {n: d["office"] for n, d in self.graph.nodes(data=True) if d.get("kind") == "door"}

    def office_of(self, place: str) -> str | None:
        """The office a place is the door of, or None."""
        return self.graph.nodes[place].get("office") if place in self.graph else None

    def hallway_poses(self) -> list[Pose]:
        """Every pose on the hallway track that faces along a hallway edge (useful start poses)."""
        poses = []
        for u, v, kind in self.graph.edges(data="kind"):
            if kind == "hallway":
                poses.append(Pose(u, self.heading_to(u, v)))
                poses.append(Pose(v, self.heading_to(v, u)))
        return sorted(poses)


# ---------------------------------------------------------------------------
# Office floor JSON


def _number(value: Any, what: str, where: dict) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(f"{what} must be a finite number, got {value!r}", **where)
    return float(value)


def _string(value: Any, what: str, where: dict) -> str:
    if not isinstance(value, str) or not value:
        raise MapError(f"{what} must be a non-empty string, got {value!r}", **where)
    return value


def _floor_from_json(doc: Any, path: Path | None) -> Map:
    """The map of a parsed ``routekit-floor/1`` document: its places, the hallway track between them (split at the
    junctions where doors branch off) and the doors; a :class:`~routekit.segment.plumbing.errors.MapError` names
    the file and the element that is wrong."""
    src = None if path is None else str(path)
    name = _check_top(doc, src)
    g = nx.Graph(name=name)
    _add_places(g, doc["places"], src)
    # Hallway segments, then doors along them; junctions subdivide the segments.
    segments = _hallway_segments(g, doc["hallways"], src)
    cuts: dict[frozenset, list[tuple[float, str]]] = {k: [] for k in segments}
    doors = _parse_doors(g, doc["doors"], segments, cuts, src)
    _add_track(g, segments, cuts)
    for did, office, x, y, junction in doors:
        g.add_node(did, kind="door", office=office, x=float(x), y=float(y))
        g.add_edge(junction, did, kind="door", length=DOOR_OFFSET_M)
    return Map(name=name, graph=g, objects=_parse_objects(doc.get("objects", []), src), source=src)


def _check_top(doc: Any, src: str | None) -> str:
    """The floor's name, once the top level is an object of this schema with lists of places, hallways, doors."""
    top = {"path": src}
    if not isinstance(doc, dict):
        raise MapError("expected a JSON object at the top level", **top)
    if doc.get("schema") != FLOOR_SCHEMA:
        raise MapError(f'"schema" must be "{FLOOR_SCHEMA}", got {doc.get("schema")!r}', **top)
    name = _string(doc.get("name"), '"name"', top)
    for key in ("places", "hallways", "doors"):
        if not isinstance(doc.get(key), list):
            raise MapError(f'"{key}" must be a list', **top)
    if not isinstance(doc.get("objects", []), list):
        raise MapError(f'"objects" must be a list, got {type(doc["objects"]).__name__}', **top)
    return name


def _add_places(g: nx.Graph, places: list, src: str | None) -> None:
    """Add each place (id, kind of :data:`PLACE_KINDS`, x, y) to ``g``."""
    for i, p in enumerate(places):
        where = {"path": src, "element": f"places[{i}]"}
        if not isinstance(p, dict):
            raise MapError("expected an object", **where)
        pid = _string(p.get("id"), "id", where)
        where["element"] = f"place {pid!r}"
        if pid in g:
            raise MapError("duplicate place id", **where)
        kind = p.get("kind")
        if kind not in PLACE_KINDS:
            raise MapError(f"kind must be one of {', '.join(PLACE_KINDS)}, got {kind!r}", **where)
        g.add_node(pid, kind=kind, x=_number(p.get("x"), "x", where), y=_number(p.get("y"), "y", where))


def _hallway_segments(g: nx.Graph, hallways: list, src: str | None) -> dict[frozenset, tuple[str, str]]:
    """The hallway segments, ``{frozenset of ends: (first end, second end)}`` as written."""
    segments: dict[frozenset, tuple[str, str]] = {}
    for i, h in enumerate(hallways):
        where = {"path": src, "element": f"hallways[{i}]"}
        if not (isinstance(h, list) and len(h) == 2 and all(isinstance(e, str) for e in h)):
            raise MapError('expected ["PLACE", "PLACE"]', **where)
        u, v = h
        where["element"] = f"hallway {u}-{v}"
        for end in (u, v):
            if end not in g:
                raise MapError(f"dangling edge: no place {end!r}", **where)
        if u == v:
            raise MapError("a hallway must join two different places", **where)
        key = frozenset((u, v))
        if key in segments:
            raise MapError("duplicate hallway", **where)
        if np.allclose(_xy(g, u), _xy(g, v)):
            raise MapError("hallway of zero length", **where)
        segments[key] = (u, v)
    return segments


def _parse_doors(g: nx.Graph, doors: list, segments: dict, cuts: dict, src: str | None) -> list[tuple]:
    """Each door as ``(door id, office, x, y, junction)``; the junctions doors need along a segment are added to
    ``cuts`` (segment -> ``(distance from its first end, junction id)``)."""
    out: list[tuple[str, str, float, float, str]] = []
    door_ids: set[str] = set()
    for i, d in enumerate(doors):
        where = {"path": src, "element": f"doors[{i}]"}
        if not isinstance(d, dict):
            raise MapError("expected an object", **where)
        office = _string(d.get("office"), "office", where)
        did = _string(d.get("id", f"D{office}"), "id", where)
        where["element"] = f"door {did!r}"
        if did in g or did in door_ids:
            raise MapError("duplicate id (doors and places share one id space)", **where)
        door_ids.add(did)
        if "end" in d:
            xy, junction = _door_at_end(g, d, segments, where)
        else:
            xy, junction = _door_on_hallway(g, d, segments, cuts, did, where)
        out.append((did, office, xy[0], xy[1], junction))
    return out


def _door_at_end(g: nx.Graph, d: dict, segments: dict, where: dict) -> tuple[np.ndarray, str]:
    """A door at the end of a hallway (``"end"``, and ``"from"`` where the place has several hallway neighbours):
    its position, straight on from the end, and the end place it branches off."""
    end = _string(d["end"], "end", where)
    if end not in g:
        raise MapError(f"door not on a hallway: no place {end!r}", **where)
    nbrs = [n for k, (a, b) in segments.items() for n in (a, b) if end in k and n != end]
    came = d.get("from", nbrs[0] if len(nbrs) == 1 else None)
    if came is None or came not in nbrs:
        raise MapError(
            f'door at the end of a hallway: "from" must name the hallway neighbour of {end!r} '
            "one walks from (needed where the place has several)",
            **where,
        )
    direction = _unit(_xy(g, end) - _xy(g, came))
    return _xy(g, end) + DOOR_OFFSET_M * direction, end


def _door_on_hallway(g: nx.Graph, d: dict, segments: dict, cuts: dict, did: str, where: dict) -> tuple[np.ndarray, str]:
    """A door along a hallway (``"hallway"``, ``"at"`` metres from its first place, ``"side"``): its position,
    beside the track, and the junction it branches off (an end of the segment, or one added to ``cuts``)."""
    h = d.get("hallway")
    if not (isinstance(h, list) and len(h) == 2 and all(isinstance(e, str) for e in h)):
        raise MapError('door needs "hallway": ["PLACE", "PLACE"] and "at", or "end": "PLACE"', **where)
    key = frozenset(h)
    if key not in segments:
        raise MapError(f"door not on a hallway: no hallway {h[0]}-{h[1]}", **where)
    a, b = h
    at = _number(d.get("at"), "at", where)
    length = float(np.linalg.norm(_xy(g, b) - _xy(g, a)))
    if not -1e-9 <= at <= length + 1e-9:
        raise MapError(f"door not on a hallway: at={at:g} is outside 0..{length:g} m", **where)
    side = d.get("side")
    if side not in ("left", "right"):
        raise MapError(f'side must be "left" or "right", got {side!r}', **where)
    direction = _unit(_xy(g, b) - _xy(g, a))
    normal = np.array([-direction[1], direction[0]]) * (1 if side == "left" else -1)
    track = _xy(g, a) + at * direction
    if at <= 1e-9:
        junction = a
    elif at >= length - 1e-9:
        junction = b
    else:
        # distance measured from the segment's canonical first end, so "a"/"b" order does not matter
        u, _ = segments[key]
        t = float(np.linalg.norm(track - _xy(g, u)))
        junction = _junction_for(cuts[key], t, f"J.{did}")
    return track + DOOR_OFFSET_M * normal, junction


def _add_track(g: nx.Graph, segments: dict, cuts: dict) -> None:
    """The hallway edges: each segment split at its junctions (added as places of kind ``junction``), in order."""
    for key, (u, v) in segments.items():
        chain = [u]
        start = _xy(g, u)
        direction = _unit(_xy(g, v) - start)
        for t, jid in sorted(cuts[key]):
            if jid not in g:
                x, y = start + t * direction
                g.add_node(jid, kind="junction", x=float(x), y=float(y))
            chain.append(jid)
        chain.append(v)
        for p, q in zip(chain, chain[1:]):
            g.add_edge(p, q, kind="hallway", length=float(np.linalg.norm(_xy(g, q) - _xy(g, p))))


def _parse_objects(objects: list, src: str | None) -> tuple[MapObject, ...]:
    """The optional ``"objects"``: each a :class:`MapObject` (label, x, y)."""
    out = []
    for i, o in enumerate(objects):
        where = {"path": src, "element": f"objects[{i}]"}
        if not isinstance(o, dict):
            raise MapError("expected an object", **where)
        out.append(
            MapObject(
                label=_string(o.get("label"), "label", where),
                x=_number(o.get("x"), "x", where),
                y=_number(o.get("y"), "y", where),
            )
        )
    return tuple(out)


def _xy(g: nx.Graph, n: str) -> np.ndarray:
    return np.array([g.nodes[n]["x"], g.nodes[n]["y"]], dtype=float)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _junction_for(cuts: list[tuple[float, str]], t: float, new_id: str) -> str:
    """Reuse a junction within 5 cm (doors facing each other share one), else add one."""
    for tt, jid in cuts:
        if abs(tt - t) < 0.05:
            return jid
    cuts.append((t, new_id))
    return new_id


def load_floor(path) -> Map:
    """Load an office floor from ``routekit-floor/1`` JSON, validating it.

    Raises
    ------
    MapError
        Naming the file and element: bad JSON, a dangling edge, a duplicate id,
        a door not on any hallway, a non-numeric coordinate, ...

    Examples
    --------
    >>> import json, tempfile, pathlib
    >>> doc = {"schema": "routekit-floor/1", "name": "tiny",
    ...        "places": [{"id": "S", "kind": "hall_end", "x": 0, "y": 0},
    ...                   {"id": "E", "kind": "hall_end", "x": 0, "y": 10}],
    ...        "hallways": [["S", "E"]],
    ...        "doors": [{"office": "101", "hallway": ["S", "E"], "at": 4, "side": "right"}]}
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tiny.json"
    >>> _ = path.write_text(json.dumps(doc))
    >>> floor = load_floor(path)
    >>> floor.doors()
    {'D101': '101'}
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise MapError("no such map file", path=path) from None
    try:
        doc = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise MapError(f"not UTF-8 text (byte {exc.start})", path=path) from None
    except json.JSONDecodeError as exc:
        raise MapError(f"bad JSON: {exc.msg} (column {exc.colno})", path=path, line=exc.lineno) from None
    return _floor_from_json(doc, path)


def load_maps(folder, names: Iterable[str] | None = None) -> dict[str, Map]:
    """Load ``NAME.json`` floors from a folder: all of them, or just ``names``.

    Raises
    ------
    MapError
        When the folder or a named map is missing, or a map is malformed.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise MapError("no such maps folder", path=folder.absolute())  # the absolute path says where it looked
    if names is None:
        files = sorted(folder.glob("*.json"))
    else:
        files = [folder / f"{n}.json" for n in sorted(set(names))]
    maps = {}
    for f in files:
        m = load_floor(f)
        if m.name != f.stem:
            raise MapError(f'"name" is {m.name!r} but the file is {f.name}; they must agree', path=f)
        maps[m.name] = m
    return maps
