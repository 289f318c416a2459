"""The CRF paper's 15 action labels, executed on a map: ``go(label, pose, floor)``.

Section 3 of *Semantic Discourse Segmentation and Labeling for Route
Instructions* defines an action as up to three moves with respect to one
landmark: (M1) advance to it, (M2) turn left/right to face it, (M3) enter it.
Each label names the landmark unambiguously, so ``go`` is deterministic:
given a pose it returns the one pose the action ends in, or None when the
action cannot be executed there (Section 4.1.2).

Geometry. At a place, every edge is seen at a *relative angle* from the
robot's heading: within 45 degrees is *ahead*, 45 to 135 to the left is
*left*, 45 to 135 to the right is *right*, the rest is *behind*. Advancing
(M1) means following the hallway edge ahead from place to place, taking the
heading of each edge, until no hallway continues ahead: that last place is
*the end of the hallway*. Call the places passed ``n0`` (where the robot
stands), ``n1``, ..., ``nk`` (the end).

Decisions where the paper is silent (also in ``annotations/README.md``):

* Ordinals count landmarks at ``n1 .. nk``, never at ``n0``: "the first
  hallway on the right" lies ahead, so a branch beside the robot (often the
  hallway it has just turned out of) does not count; neither does anything
  behind it.
* Hallways and doors are counted separately: a door and a hallway at the same
  place are "the first door" and "the first hallway" independently.
* ``Z`` ("at the end") looks at ``nk`` only. If the robot already stands at
  the end (no hallway ahead), ``nk = n0``, so "turn left at the end" still works
  when it is facing the end wall.
* Two doors on one side of one junction cannot occur (the floor format puts
  each door at its own junction unless it faces another door across the hall).
* A door is a dead end: after entering one, every label returns None.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from routekit.segment.labels import ACTION_LABELS, check_action_label
from routekit.segment.plumbing.errors import UnknownLabelError

from .maps import Map, Pose

__all__ = ["go", "execute", "execute_sequence", "Move", "relative_side", "forward_walk", "bind", "GoFunction"]

GoFunction = Callable[[str, Pose], "Pose | None"]
"""``go`` bound to a map: ``(label, pose) -> end pose or None``."""

_ORDINAL = {"1": 1, "2": 2, "3": 3}


@dataclass(frozen=True)
class Move:
    """One executed action: where it ended and the places it passed through (start and end included)."""

    label: str
    start: Pose
    end: Pose
    path: tuple[str, ...]


def relative_side(relative_angle: float) -> str:
    """``"ahead"``, ``"left"``, ``"right"`` or ``"behind"`` for an angle relative to the heading (degrees)."""
    a = (relative_angle + 180.0) % 360.0 - 180.0
    if abs(a) <= 45.0:
        return "ahead"
    if 45.0 < a < 135.0:
        return "left"
    if -135.0 < a < -45.0:
        return "right"
    return "behind"


def _branches(floor: Map, place: str, heading: float) -> dict[str, list[tuple[float, str, str]]]:
    """Edges at ``place`` grouped by side: ``{side: [(|deviation from the side's axis|, neighbour, edge kind)]}``."""
    g = floor.graph
    out: dict[str, list[tuple[float, str, str]]] = {"ahead": [], "left": [], "right": [], "behind": []}
    for nbr, data in g.adj[place].items():
        rel = (floor.heading_to(place, nbr) - heading + 180.0) % 360.0 - 180.0
        side = relative_side(rel)
        axis = {"ahead": 0.0, "left": 90.0, "right": -90.0, "behind": 180.0}[side]
        out[side].append((abs(abs(rel) - abs(axis)), nbr, data.get("kind", "hallway")))
    for items in out.values():
        items.sort()
    return out


def forward_walk(floor: Map, pose: Pose) -> list[tuple[str, float]]:
    """The places ``n0 .. nk`` passed when advancing along the hallway, each with the heading on arrival.

    Follows the hallway edge most nearly ahead from each place until none is
    within 45 degrees; stops early rather than circle a loop of gentle bends.
    """
    key = ("walk", pose.place, pose.heading)  # exact: the walk starts with this very heading
    cached = floor._cache.get(key)
    if cached is not None:
        return cached
    walk = [(pose.place, pose.heading)]
    seen = {pose.place}
    place, heading = pose.place, pose.heading
    while True:
        ahead = [b for b in _branches(floor, place, heading)["ahead"] if b[2] == "hallway"]
        if not ahead or ahead[0][1] in seen:
            break
        nxt = ahead[0][1]
        heading = floor.heading_to(place, nxt)
        place = nxt
        seen.add(place)
        walk.append((place, heading))
    floor._cache[key] = walk
    return walk


def _side_branch(floor: Map, place: str, heading: float, side: str, kind: str) -> str | None:
    for _, nbr, k in _branches(floor, place, heading)[side]:
        if k == kind:
            return nbr
    return None


def execute(label: str, pose: Pose, floor: Map) -> Move | None:
    """Execute one action label from ``pose``; the :class:`Move`, or None if it cannot be done.

    See :func:`go` for the meaning of each label.
    """
    check_action_label(label, ACTION_LABELS)
    if pose.place not in floor.graph:
        raise UnknownLabelError(f"pose {pose} is not on map {floor.name!r}")
    key = ("move", label, pose.place, pose.heading)  # exact: a hit is what _execute would return
    if key in floor._cache:
        return floor._cache[key]
    move = _execute(label, pose, floor)
    floor._cache[key] = move
    return move


def _execute(label: str, pose: Pose, floor: Map) -> Move | None:
    if floor.graph.nodes[pose.place].get("kind") == "door":
        return None
    walk = forward_walk(floor, pose)
    places = [p for p, _ in walk]
    kind = "hallway" if label.startswith("GH") else "door"
    side = {"L": "left", "R": "right", "S": "ahead"}[label[2]]
    which = label[3]

    def arrive(i: int, target: str) -> Move:
        here, _ = walk[i]
        return Move(
            label,
            pose,
            Pose(target if kind == "door" else here, floor.heading_to(here, target)),
            tuple(places[: i + 1]) + ((target,) if kind == "door" else ()),
        )

    if which == "Z":
        i = len(walk) - 1
        here, heading = walk[i]
        target = _side_branch(floor, here, heading, side, kind)
        return None if target is None else arrive(i, target)
    wanted = _ORDINAL[which]
    seen = 0
    for i in range(1, len(walk)):
        here, heading = walk[i]
        target = _side_branch(floor, here, heading, side, kind)
        if target is not None:
            seen += 1
            if seen == wanted:
                return arrive(i, target)
    return None


def go(label: str, pose: Pose, floor: Map) -> Pose | None:
    """Execute one action label from ``pose`` on ``floor``: the end pose, or None if it cannot be done.

    The labels (the CRF paper, Section 3 and Table 3):

    ``GHL1``, ``GHL2`` / ``GHR1``, ``GHR2``
        Advance to the first / second hallway on the left / right, then turn
        to face it. Ends at the intersection, facing down the new hallway.
    ``GHLZ`` / ``GHRZ``
        Advance to the end of the hallway, then turn left / right into the
        hallway there.
    ``EDL1``, ``EDL2``, ``EDL3`` / ``EDR1``, ``EDR2``, ``EDR3``
        Advance to the first / second / third door on the left / right, turn
        to face it, and enter it. Ends at the door, facing into the office.
    ``EDLZ`` / ``EDRZ``
        Advance to the end of the hallway and enter the door on the left /
        right there.
    ``EDSZ``
        Advance to the end of the hallway and enter the door straight ahead.

    Ordinals count only what lies ahead; hallways and doors are counted
    apart; see the module docstring for every case the paper leaves open.

    Raises
    ------
    UnknownLabelError
        If ``label`` is not one of the 15 labels, or the pose is not on the map.

    Examples
    --------
    >>> import networkx as nx
    >>> from routekit.backend.maps import Map, Pose
    >>> g = nx.Graph()
    >>> for n, x, y, kind in [("S", 0, 0, "hall_end"), ("J", 0, 5, "junction"), ("E", 0, 10, "hall_end"),
    ...                       ("D1", 1, 5, "door")]:
    ...     g.add_node(n, x=x, y=y, kind=kind)
    >>> g.nodes["D1"]["office"] = "101"
    >>> g.add_edge("S", "J", kind="hallway"); g.add_edge("J", "E", kind="hallway")
    >>> g.add_edge("J", "D1", kind="door")
    >>> floor = Map("tiny", g)
    >>> go("EDR1", Pose("S", 90), floor)
    Pose(place='D1', heading=0.0)
    >>> go("EDL1", Pose("S", 90), floor) is None
    True
    """
    move = execute(label, pose, floor)
    return None if move is None else move.end


def execute_sequence(labels: Sequence[str], pose: Pose, floor: Map) -> tuple[list[Move], int | None]:
    """Execute labels one after another; ``(moves done, index of the first that failed or None)``."""
    moves: list[Move] = []
    for k, label in enumerate(labels):
        move = execute(label, pose, floor)
        if move is None:
            return moves, k
        moves.append(move)
        pose = move.end
    return moves, None


def bind(floor: Map) -> GoFunction:
    """``go`` with the map fixed, the ``(label, pose) -> pose | None`` form Algorithm 4.1 calls."""

    def bound(label: str, pose: Pose) -> Pose | None:
        return go(label, pose, floor)

    bound.__doc__ = f"go(label, pose) on map {floor.name!r}"
    return bound
