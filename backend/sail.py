"""SAIL (MacMahon et al. 2006; Chen & Mooney 2011 release): maps, primitive moves, action labels, examples.

Maps: ``map-{grid,jelly,l}.xml`` have ``<node x y item>`` and ``<edge node1 node2 wall floor>``. They load into
the project's :class:`~routekit.backend.maps.Map`: a place ``"x,y"`` per node (kind ``place``, coordinates ``(x, -y)`` so
that +y is up, ``objects`` the node's item), a ``hallway`` edge per edge with its ``floor`` and ``wall``.

Headings: SAIL's are a compass on screen coordinates (0 = y-, 90 = x+, 180 = y+, 270 = x-; "turn left" takes 90
to 0). routekit's are counter-clockwise from +x with +y up, so ``ours = (90 - sail) mod 360`` (:func:`sail_pose`).

Primitive moves (the corpus's own): FORWARD one place along an edge, LEFT and RIGHT turns of 90 degrees.

Action labels, in the CRF paper's spirit (few, each executable by ``go`` deterministically), designed from the
paths: a maximal run of turns becomes its net rotation -- ``TL`` (left), ``TR`` (right), ``TA`` (around) --, and
a maximal run of k forward moves becomes ``FE`` ("to the end of the hall": k >= 2 and no edge ahead where it
stops) or else ``F1`` ... ``F8`` (k places; runs in the corpus are at most 8 long). :func:`go` executes them.

Token labels: a sentence's gold labels are aligned to its tokens by :func:`align_labels`: the tokens are split
into as many contiguous chunks as there are labels, choosing the split that puts the most cue words of each
label in its chunk (:data:`CUES`; ties go to the earliest split), and each chunk is tagged ``B-``/``I-`` with
its label. A sentence whose path does not move has no labels and all its tokens are ``O``.
"""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import networkx as nx
import numpy as np

from routekit.segment.plumbing.errors import DataDirError, UnknownLabelError
from routekit.segment.tokenize import tokenize

from .maps import Map, Pose

__all__ = [
    "SAIL_LABELS",
    "SAIL_MAPS",
    "SailExample",
    "load_sail_map",
    "load_sail_maps",
    "read_sail_examples",
    "sail_pose",
    "sail_triple",
    "forward",
    "turn",
    "replay_primitives",
    "derive_labels",
    "go",
    "align_labels",
    "CUES",
    "execute_labels",
    "known_start",
    "reproduces",
    "label_report",
]

SAIL_MAPS = ("grid", "jelly", "l")
MAX_RUN = 8
SAIL_LABELS = ("TL", "TR", "TA", "FE") + tuple(f"F{k}" for k in range(1, MAX_RUN + 1))
_UNIT = {0.0: (1, 0), 90.0: (0, 1), 180.0: (-1, 0), 270.0: (0, -1)}


def sail_pose(x: int, y: int, heading: int) -> Pose:
    """routekit's pose for SAIL's ``(x, y, heading)`` (heading -1, unknown, is not a pose: raise)."""
    if heading not in (0, 90, 180, 270):
        raise ValueError(f"SAIL heading {heading} is not one of 0, 90, 180, 270")
    return Pose(f"{x},{y}", (90 - heading) % 360)


def sail_triple(pose: Pose) -> tuple[int, int, int]:
    """SAIL's ``(x, y, heading)`` for a routekit pose (the inverse of :func:`sail_pose`).

    >>> sail_triple(sail_pose(3, 5, 180))
    (3, 5, 180)
    """
    x, y = (int(v) for v in pose.place.split(","))
    return x, y, int(90 - pose.heading) % 360


def _parse_xml(path: Path, what: str) -> ET.Element:
    """The root element of an XML file, or a :class:`DataDirError` naming the file (and line) and the problem."""
    try:
        return ET.parse(path).getroot()
    except FileNotFoundError:
        raise DataDirError(f"no such {what}", path=path) from None
    except ET.ParseError as exc:
        raise DataDirError(f"bad XML: {exc}", path=path, line=exc.position[0]) from None


def load_sail_map(path) -> Map:
    """Load one SAIL map XML file.

    Raises
    ------
    DataDirError
        Naming the file and element: unreadable XML, a non-integer coordinate, an edge to an unknown node.
    """
    path = Path(path)
    root = _parse_xml(path, "SAIL map file")
    name = root.get("name")
    if root.tag != "map" or not name:
        raise DataDirError('expected a <map name="..."> root element', path=path)
    g = nx.Graph(name=name)
    for i, node in enumerate(root.iter("node")):
        try:
            x, y = int(node.get("x")), int(node.get("y"))
        except (TypeError, ValueError):
            raise DataDirError(
                f"node {i}: x and y must be integers, got {node.get('x')!r}, {node.get('y')!r}",
                path=path,
                element=f"node[{i}]",
            ) from None
        item = node.get("item") or ""
        g.add_node(f"{x},{y}", kind="place", x=float(x), y=float(-y), objects=(item,) if item else ())
    for i, edge in enumerate(root.iter("edge")):
        a, b = edge.get("node1"), edge.get("node2")
        for end in (a, b):
            if end not in g:
                raise DataDirError(f"dangling edge: no node {end!r}", path=path, element=f"edge[{i}]")
        g.add_edge(a, b, kind="hallway", length=1.0, floor=edge.get("floor") or "", wall=edge.get("wall") or "")
    return Map(name=name.lower(), graph=g, source=str(path))


def load_sail_maps(data_dir) -> dict[str, Map]:
    """The three SAIL maps of a data directory, by lower-case name (``grid``, ``jelly``, ``l``)."""
    data_dir = Path(data_dir)
    if not (data_dir / "maps").is_dir():
        raise DataDirError("not a SAIL data directory (no maps/ folder)", path=data_dir)
    return {m: load_sail_map(data_dir / "maps" / f"map-{m}.xml") for m in SAIL_MAPS}


def forward(floor: Map, pose: Pose) -> Pose | None:
    """FORWARD: one place along the edge straight ahead, or None if there is none."""
    dx, dy = _UNIT[pose.heading]
    x, y = (int(v) for v in pose.place.split(","))
    target = f"{x + dx},{y - dy}"  # SAIL's y grows downward
    return Pose(target, pose.heading) if floor.graph.has_edge(pose.place, target) else None


def turn(pose: Pose, degrees: float) -> Pose:
    """LEFT is +90, RIGHT is -90 (counter-clockwise positive)."""
    return Pose(pose.place, pose.heading + degrees)


def replay_primitives(floor: Map, path: Sequence[tuple[int, int, int]]) -> tuple[list[str], list[int]]:
    """The primitive move of each step between consecutive poses of a corpus path, and the steps that are not one.

    A step from heading -1 (unknown, a paragraph's first pose) is an ``INIT`` turn; a step that no primitive
    makes is ``None`` in the list and its index is in the second list.
    """
    moves: list[str | None] = []
    odd: list[int] = []
    for i, ((x0, y0, h0), (x1, y1, h1)) in enumerate(zip(path, path[1:])):
        if h0 == -1:
            if (x0, y0) == (x1, y1):
                moves.append("INIT")
            else:
                moves.append(None)
                odd.append(i)
            continue
        p, q = sail_pose(x0, y0, h0), sail_pose(x1, y1, h1)
        if forward(floor, p) == q:
            moves.append("FORWARD")
        elif turn(p, 90) == q:
            moves.append("LEFT")
        elif turn(p, -90) == q:
            moves.append("RIGHT")
        else:
            moves.append(None)
            odd.append(i)
    return moves, odd


def go(label: str, pose: Pose, floor: Map) -> Pose | None:
    """Execute one SAIL action label: ``TL``/``TR``/``TA`` turn left / right / around (always possible); ``Fk``
    moves k places forward (None if an edge is missing); ``FE`` moves forward to the end of the hall, at least two
    places (None otherwise)."""
    if label == "TL":
        return turn(pose, 90)
    if label == "TR":
        return turn(pose, -90)
    if label == "TA":
        return turn(pose, 180)
    if label == "FE":
        steps = 0
        while (nxt := forward(floor, pose)) is not None:
            pose, steps = nxt, steps + 1
        return pose if steps >= 2 else None
    if label in SAIL_LABELS:
        for _ in range(int(label[1:])):
            pose = forward(floor, pose)
            if pose is None:
                return None
        return pose
    raise UnknownLabelError(f"unknown SAIL action label {label!r} (expected one of {', '.join(SAIL_LABELS)})")


def known_start(path: Sequence[tuple[int, int, int]]) -> Pose:
    """The first pose of a path with a known heading (a paragraph's first pose has heading -1)."""
    for x, y, h in path:
        if h != -1:
            return sail_pose(x, y, h)
    raise ValueError("path has no pose with a known heading")


def reproduces(floor: Map, path: Sequence[tuple[int, int, int]], labels: Sequence[str]) -> bool:
    """Do the labels, executed from the path's first known pose, end exactly at its last pose?"""
    x, y, h = path[-1]
    try:
        start = known_start(path)
    except ValueError:
        return not labels
    end = execute_labels(labels, start, floor)
    return end is not None and end.place == f"{x},{y}" and (h == -1 or end == sail_pose(x, y, h))


def execute_labels(labels: Sequence[str], pose: Pose, floor: Map) -> Pose | None:
    """Run labels one after another; the end pose or None."""
    for label in labels:
        pose = go(label, pose, floor)
        if pose is None:
            return None
    return pose


def derive_labels(floor: Map, path: Sequence[tuple[int, int, int]]) -> list[str]:
    """The gold action labels of a corpus path (see the module docstring for the rule)."""
    moves, _ = replay_primitives(floor, path)
    labels: list[str] = []
    i = 0
    poses = list(path)
    while i < len(moves):
        if moves[i] in ("LEFT", "RIGHT"):
            net = 0
            while i < len(moves) and moves[i] in ("LEFT", "RIGHT"):
                net += 90 if moves[i] == "LEFT" else -90
                i += 1
            net %= 360
            if net:
                labels.append({90: "TL", 270: "TR", 180: "TA"}[net])
        elif moves[i] == "FORWARD":
            k = 0
            while i < len(moves) and moves[i] == "FORWARD":
                k += 1
                i += 1
            x, y, h = poses[i]
            at_end = forward(floor, sail_pose(x, y, h)) is None
            while k > MAX_RUN:
                labels.append(f"F{MAX_RUN}")
                k -= MAX_RUN
            labels.append("FE" if at_end and k >= 2 else f"F{k}")
        else:
            i += 1
    return labels


_NUMBERS = {
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "once",
    "twice",
    "1",
    "2",
    "3",
    "4",
    "5",
    "6",
    "7",
    "8",
    "single",
    "first",
    "second",
    "third",
    "next",
}
_FORWARD = {
    "forward",
    "forwards",
    "go",
    "walk",
    "move",
    "straight",
    "continue",
    "down",
    "along",
    "follow",
    "take",
    "step",
    "steps",
    "segment",
    "segments",
    "block",
    "blocks",
    "intersection",
    "intersections",
    "hall",
    "hallway",
    "alley",
    "travel",
    "proceed",
    "head",
    "until",
    "past",
    "ahead",
    "space",
    "spaces",
}
_TURN = {"turn", "face", "rotate", "orient", "make", "facing", "turning"}
CUES = {
    "TL": _TURN | {"left"},
    "TR": _TURN | {"right"},
    "TA": _TURN | {"around", "back", "behind", "180"},
    "FE": _FORWARD | {"end", "all", "way", "far", "farthest", "last"},
    **{f"F{k}": _FORWARD | _NUMBERS for k in range(1, MAX_RUN + 1)},
}
"""Cue words per label, used only to align sentence-level labels to tokens."""


def align_labels(tokens: Sequence[str], labels: Sequence[str]) -> list[str]:
    """BIO tags for ``tokens`` carrying ``labels`` in order (see the module docstring for the rule)."""
    n, k = len(tokens), len(labels)
    if k == 0:
        return ["O"] * n
    if k > n:
        raise ValueError(f"{k} labels for {n} tokens")
    low = [t.lower() for t in tokens]
    hit = np.array([[w in CUES[lab] for w in low] for lab in labels], dtype=np.int64)  # (k, n)
    cum = np.concatenate([np.zeros((k, 1), dtype=np.int64), np.cumsum(hit, axis=1)], axis=1)
    # best[j, e]: best cue count putting labels[:j] in tokens[:e]
    best = np.full((k + 1, n + 1), -1, dtype=np.int64)
    cut = np.zeros((k + 1, n + 1), dtype=np.int64)
    best[0, 0] = 0
    for j in range(1, k + 1):
        for e in range(j, n - (k - j) + 1):
            starts = np.arange(j - 1, e)
            prev = best[j - 1, starts]
            vals = np.where(prev >= 0, prev + cum[j - 1, e] - cum[j - 1, starts], -1)
            b = int(vals.argmax())
            best[j, e], cut[j, e] = vals[b], starts[b]
    tags = [""] * n
    e = n
    for j in range(k, 0, -1):
        s = int(cut[j, e])
        tags[s] = f"B-{labels[j - 1]}"
        for i in range(s + 1, e):
            tags[i] = f"I-{labels[j - 1]}"
        e = s
    return tags


def label_report(data_dir) -> dict:
    """The label inventory on a SAIL data directory: size, counts, and how many paths the labels reproduce."""
    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    report = {"inventory": list(SAIL_LABELS), "inventory_size": len(SAIL_LABELS)}
    for name, file in (("single", "SingleSentence.xml"), ("paragraph", "Paragraph.xml")):
        examples = read_sail_examples(data_dir / file, maps)
        counts: dict[str, int] = {}
        for e in examples:
            for lab in e.labels:
                counts[lab] = counts.get(lab, 0) + 1
        same = sum(reproduces(maps[e.map], e.path, e.labels) for e in examples)
        odd = [e.id for e in examples if replay_primitives(maps[e.map], e.path)[1]]
        report[name] = {
            "examples": len(examples),
            "label_counts": dict(sorted(counts.items(), key=lambda kv: -kv[1])),
            "reproduced": same,
            "reproduced_share": round(same / len(examples), 4),
            "without_motion": sum(not e.labels for e in examples),
            "not_alignable": sum(bool(e.labels) and not e.tags for e in examples),
            "non_primitive_steps": odd,
        }
    return report


@dataclass(frozen=True)
class SailExample:
    """One SAIL example: a single sentence (id ``P-S``) or a paragraph (id ``P``)."""

    id: str
    map: str
    text: str
    path: tuple[tuple[int, int, int], ...]
    tokens: tuple[str, ...] = ()
    labels: tuple[str, ...] = ()
    tags: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def start(self) -> tuple[int, int, int]:
        return self.path[0]

    @property
    def goal(self) -> tuple[int, int]:
        """Where the follower stopped: the path's last position."""
        return self.path[-1][:2]

    def sequence(self) -> list[str]:
        return list(self.tokens)


_PATH = re.compile(r"^\s*\[.*\]\s*$", re.S)


def read_sail_examples(path, maps: dict[str, Map]) -> list[SailExample]:
    """Read ``SingleSentence.xml`` or ``Paragraph.xml``: text, tokens, path, derived labels and BIO tags.

    Raises
    ------
    DataDirError
        Naming the file and the example: bad XML, an unknown map, a malformed path.
    """
    path = Path(path)
    root = _parse_xml(path, "SAIL file")
    out = []
    for ex in root.iter("example"):
        ident = ex.get("id") or "?"
        where = {"path": path, "element": f"example {ident}"}
        name = (ex.get("map") or "").lower()
        if name not in maps:
            raise DataDirError(f"unknown map {ex.get('map')!r}", **where)
        instr, p = ex.find("instruction"), ex.find("path")
        if instr is None or p is None or not _PATH.match(p.text or ""):
            raise DataDirError("needs <instruction> and a <path> list", **where)
        try:
            poses = tuple(tuple(int(v) for v in pose) for pose in ast.literal_eval(p.text.strip()))
        except (ValueError, SyntaxError, TypeError):
            raise DataDirError("path is not a list of (x, y, heading) integers", **where) from None
        if not poses or any(len(q) != 3 for q in poses):
            raise DataDirError("path is not a list of (x, y, heading) integers", **where)
        bad = next((k for k, q in enumerate(poses) if q[2] not in (-1, 0, 90, 180, 270)), None)
        if bad is not None:
            raise DataDirError(
                f"pose {bad} of the path has heading {poses[bad][2]}, not one of -1, 0, 90, 180, 270", **where
            )
        text = " ".join((instr.text or "").split())
        tokens = tuple(tokenize(text))
        floor = maps[name]
        labels = tuple(derive_labels(floor, poses))
        try:
            tags = tuple(align_labels(tokens, labels))
        except ValueError:
            tags = ()
        out.append(SailExample(ident, name, text, poses, tokens, labels, tags, {"filename": instr.get("filename")}))
    return out
