"""What a SAIL follower sees and the actions grounded in it: perception, grounded actions and the derivation of
their gold readings (:mod:`routekit.backend.sail_grounded` scores candidates with them, and
:mod:`routekit.backend.sail_lexicon` learns from what a path sees).

**Perception** at a pose (:func:`view`): the object of the place, the floor pattern and wall painting of the hall
ahead, the objects of the places down that hall (line of sight, until the hall ends), and the floors of every
hall meeting the place.

**Grounded actions** (:func:`go_grounded`; each deterministic, None where it cannot execute):

* ``FO:X`` -- forward to the first place ahead with object X (at least one step);
* ``FU:Y`` -- forward to the first place ahead where a hall with floor Y meets (other than the one walked in);
* ``FA:Y`` -- forward along floor Y while the hall ahead has floor Y (at least one step);
* ``FI`` -- forward to the next intersection (the first place ahead where three or more halls meet);
* ``TO:X`` / ``TF:Y`` -- turn (left, else right, else around: the first that works) to face a hall with object X
  in sight / with floor Y.

**Gold derivation** (:func:`derive_grounded`): the path is cut into the count labels of
:func:`routekit.backend.sail.derive_labels` (that rule is unchanged); each count label's run is then read by
every grounded action that makes the same move from the same pose, instantiated with the map's own objects and
floors. A run with several readings is *ambiguous*; :func:`grounded_report` counts coverage and ambiguity
(``routekit sail labels --json``, key ``grounded``).
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

from routekit.segment.plumbing.errors import UnknownLabelError

from .maps import Map, Pose
from .sail import derive_labels, forward, go, known_start, load_sail_maps, read_sail_examples, sail_pose, turn

__all__ = [
    "view",
    "sight",
    "objects_at",
    "floors_at",
    "path_perception",
    "go_grounded",
    "grounded_actions",
    "derive_grounded",
    "grounded_report",
    "grounded_label_report",
]

_TURNS = (90, -90, 180)
_MEMO: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _memo(floor: Map) -> dict:
    """A per-map cache of pure perception results (keyed weakly on the map's graph)."""
    got = _MEMO.get(floor.graph)
    if got is None:
        got = _MEMO[floor.graph] = {}
    return got


def sight(floor: Map, pose: Pose) -> tuple[str, ...]:
    """Places down the hall ahead, nearest first, until it ends."""
    memo = _memo(floor)
    key = ("sight", pose)
    if key in memo:
        return memo[key]
    out = []
    seen = {pose.place}
    while (nxt := forward(floor, pose)) is not None and nxt.place not in seen:
        out.append(nxt.place)
        seen.add(nxt.place)
        pose = nxt
    memo[key] = tuple(out)
    return memo[key]


def _ahead_edge(floor: Map, pose: Pose) -> dict | None:
    nxt = forward(floor, pose)
    return None if nxt is None else floor.graph.edges[pose.place, nxt.place]


def objects_at(floor: Map, place: str) -> tuple[str, ...]:
    """The objects at a place."""
    return floor.graph.nodes[place].get("objects", ())


def view(floor: Map, pose: Pose) -> frozenset[str]:
    """Landmark values in view at ``pose``: the hall ahead's floor and wall, the objects down that hall and here.

    >>> from routekit.backend.sail import sail_pose
    >>> m = _toy()
    >>> sorted(view(m, sail_pose(0, 0, 90)))          # facing x+ along the blue hall to the sofa
    ['blue', 'fish', 'sofa']
    """
    memo = _memo(floor)
    key = ("view", pose)
    if key in memo:
        return memo[key]
    seen = set(objects_at(floor, pose.place))
    edge = _ahead_edge(floor, pose)
    if edge is not None:
        seen.update(v for v in (edge.get("floor"), edge.get("wall")) if v)
        for place in sight(floor, pose):
            seen.update(objects_at(floor, place))
    memo[key] = frozenset(seen)
    return memo[key]


def path_perception(floor: Map, path: Sequence[tuple[int, int, int]]) -> frozenset[str]:
    """Every landmark value in view at some pose of a path (poses with unknown heading see their place only)."""
    seen: set[str] = set()
    for x, y, h in path:
        place = f"{x},{y}"
        seen.update(objects_at(floor, place))
        if h != -1:
            seen |= view(floor, sail_pose(x, y, h))
    return frozenset(seen)


def floors_at(floor: Map, place: str, but: str | None = None) -> set[str]:
    """The floors of the halls meeting at a place (but the one from ``but``)."""
    return {d.get("floor") for _, other, d in floor.graph.edges(place, data=True) if other != but and d.get("floor")}


def go_grounded(label: str, pose: Pose, floor: Map) -> Pose | None:
    """Execute a grounded action (see the module docstring); count labels go to :func:`routekit.backend.sail.go`.

    >>> from routekit.backend.sail import sail_pose, sail_triple
    >>> m = _toy()
    >>> sail_triple(go_grounded("FO:sofa", sail_pose(0, 0, 90), m)), go_grounded("FO:lamp", sail_pose(0, 0, 90), m)
    ((2, 0, 90), None)
    """
    memo = _memo(floor)
    key = ("go", label, pose)
    if key not in memo:
        memo[key] = _go_grounded(label, pose, floor)
    return memo[key]


def _go_grounded(label: str, pose: Pose, floor: Map) -> Pose | None:
    kind, _, value = label.partition(":")
    if kind in ("FO", "FU", "FA", "FI"):
        previous = None
        for _ in range(len(floor.graph)):
            edge = _ahead_edge(floor, pose)
            if kind == "FA" and (edge is None or edge.get("floor") != value):
                return pose if previous is not None else None
            nxt = forward(floor, pose)
            if nxt is None:
                return None
            previous, pose = pose, nxt
            if kind == "FO" and value in objects_at(floor, pose.place):
                return pose
            if kind == "FU" and value in floors_at(floor, pose.place, but=previous.place):
                return pose
            if kind == "FI" and floor.graph.degree(pose.place) >= 3:
                return pose
        return None
    if kind in ("TO", "TF"):
        for degrees in _TURNS:
            q = turn(pose, degrees)
            if kind == "TF":
                edge = _ahead_edge(floor, q)
                if edge is not None and edge.get("floor") == value:
                    return q
            elif any(value in objects_at(floor, p) for p in sight(floor, q)):
                return q
        return None
    if ":" in label:
        raise UnknownLabelError(f"unknown grounded SAIL action {label!r}")
    return go(label, pose, floor)


def grounded_actions(floor: Map) -> tuple[str, ...]:
    """Every grounded action instantiated with the map's own objects and floors."""
    objects = sorted({o for _, d in floor.graph.nodes(data=True) for o in d.get("objects", ())})
    floors = sorted({d["floor"] for _, _, d in floor.graph.edges(data=True) if d.get("floor")})
    return (
        tuple(f"FO:{o}" for o in objects)
        + tuple(f"FU:{f}" for f in floors)
        + tuple(f"FA:{f}" for f in floors)
        + ("FI",)
        + tuple(f"TO:{o}" for o in objects)
        + tuple(f"TF:{f}" for f in floors)
    )


def derive_grounded(floor: Map, path: Sequence[tuple[int, int, int]]) -> list[tuple[str, tuple[str, ...]]]:
    """Each gold count label of a path with the grounded actions that make the same move (the derivation rule).

    >>> m = _toy()
    >>> derive_grounded(m, [(0, 0, 90), (1, 0, 90), (2, 0, 90)])
    [('FE', ('FO:sofa', 'FA:blue'))]
    """
    labels = derive_labels(floor, path)
    try:
        pose = known_start(path)
    except ValueError:
        return []
    out = []
    actions = grounded_actions(floor)
    for label in labels:
        end = go(label, pose, floor)
        if end is None:
            break
        is_turn = label.startswith("T")
        readings = tuple(a for a in actions if a.startswith("T") == is_turn and go_grounded(a, pose, floor) == end)
        out.append((label, readings))
        pose = end
    return out


def grounded_report(floor_of: dict[str, Map], examples) -> dict:
    """Coverage and ambiguity of the grounded readings of the gold count labels over ``examples``."""
    runs = explained = readings = forward_runs = forward_explained = whole = 0
    for e in examples:
        derived = derive_grounded(floor_of[e.map], e.path)
        runs += len(derived)
        explained += sum(bool(r) for _, r in derived)
        readings += sum(len(r) for _, r in derived)
        forward_runs += sum(not lab.startswith("T") for lab, _ in derived)
        forward_explained += sum(bool(r) and not lab.startswith("T") for lab, r in derived)
        whole += bool(derived) and all(r for _, r in derived)
    return {
        "labels": runs,
        "with_a_grounded_reading": explained,
        "with_a_grounded_reading_share": round(explained / max(runs, 1), 4),
        "forward_labels": forward_runs,
        "forward_with_a_grounded_reading": forward_explained,
        "ambiguity_readings_per_explained_label": round(readings / max(explained, 1), 3),
        "examples_every_label_grounded": whole,
    }


def grounded_label_report(data_dir) -> dict:
    """:func:`grounded_report` of the single sentences and the paragraphs of a SAIL data directory."""
    from pathlib import Path

    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    return {
        name: grounded_report(maps, read_sail_examples(data_dir / file, maps))
        for name, file in (("single", "SingleSentence.xml"), ("paragraph", "Paragraph.xml"))
    }


def _toy() -> Map:
    """A 3 x 2 SAIL-style map for the doctests: a blue hall (fish wall) along y = 0 from 0,0 to the sofa at 2,0;
    wood halls down from each place of it."""
    import networkx as nx

    g = nx.Graph(name="toy")
    for x in range(3):
        for y in range(2):
            g.add_node(f"{x},{y}", kind="place", x=float(x), y=float(-y), objects=("sofa",) if (x, y) == (2, 0) else ())
    for x in range(2):
        g.add_edge(f"{x},0", f"{x + 1},0", kind="hallway", length=1.0, floor="blue", wall="fish")
    for x in range(3):
        g.add_edge(f"{x},0", f"{x},1", kind="hallway", length=1.0, floor="wood", wall="")
    return Map(name="toy", graph=g, source="toy")
