"""A Stata-style floor directory (Kollar, Tellex, Roy & Roy 2010): directions and annotators' SDCs.

Layout (any floor laid out the same way): ``directions.csv`` with header ``Timestamp, Which Subject?, Which Floor?``
then route columns ``R<start> to R<goal>`` and one row per subject; ``annotations/<annotator>/subject_row_KK.xml`` with
the SDCs of data row KK (0-based), one ``<instruction>`` per route column, each ``<annotation>`` holding ``<verb>``,
``<spatialRelation>``, ``<landmark>``, ``<figure>`` as character spans (``start == end``, usually both 0: empty); and
``map/occupancy.cmf.gz``, ``map/objects.tag``, ``map/regions.tag`` (required to be present; the SDC work does not read
them). A *map-only* floor has ``map/`` and no ``directions.csv``: what needs only the map
(:func:`routekit.backend.stata.floor_map.load_stata_map`) reads it, and :func:`load_stata_floor` refuses it in one line
naming the missing ``directions.csv`` (:func:`check_floor_dir`).

This module is the floor's *text* side and stays in ``routekit.segment``: ``routekit sdc train|eval``
(:mod:`routekit.segment.cli`) read the directions and SDC annotations, and segment imports neither backend nor follow
(the layering ``segment <- backend <- follow``). The *map* side -- occupancy grid, roadmap, objects, regions, places --
is :mod:`routekit.backend.stata`, which reads this module (the directions' routes); here the map files are only
required to be present (:data:`MAP_FILES`, :func:`check_floor_dir`). :func:`gold_annotator` is the one rule for
whose SDCs are gold, read by segment's commands and the follower's evaluations alike.

Character spans become token spans of routekit's tokenizer: a span covers every token it overlaps, after its
own leading and trailing white space is dropped; a span that starts or ends inside a token is *snapped* outward
to whole tokens, and counted in :attr:`StataFloor.snapped`.
"""

from __future__ import annotations

import csv
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .plumbing.errors import DataDirError
from .sdc import FIELDS, Sdc, Span
from .tokenize import tokenize_with_offsets

__all__ = [
    "Direction",
    "StataFloor",
    "load_stata_floor",
    "check_floor_dir",
    "gold_annotator",
    "REQUIRED_FILES",
    "MAP_FILES",
    "GOLD_ANNOTATOR",
    "MACHINE_ANNOTATOR",
]

MAP_FILES = ("map/occupancy.cmf.gz", "map/objects.tag", "map/regions.tag")
"""What a floor directory needs for its map alone (a map-only floor has these and no ``directions.csv``)."""
REQUIRED_FILES = ("directions.csv", *MAP_FILES)
GOLD_ANNOTATOR = "stefie10"
"""The human annotator whose SDCs are gold when a floor has them (:func:`gold_annotator`)."""
MACHINE_ANNOTATOR = "crf_chunker"
"""The annotations a chunker wrote, never gold."""
_ROUTE = re.compile(r"^\s*R(\d+)\s+to\s+R(\d+)\s*$")
_XML_FIELDS = {"verb": "verb", "spatialRelation": "spatial_relation", "landmark": "landmark", "figure": "figure"}


@dataclass(frozen=True)
class Direction:
    """One human-written direction: who wrote it, the route (start and goal regions), its text and tokens."""

    index: int
    subject: str
    row: int
    route: int
    start_region: str
    goal_region: str
    text: str
    tokens: tuple[str, ...]
    offsets: tuple[int, ...] = field(repr=False)

    def sequence(self) -> list[str]:
        return list(self.tokens)


@dataclass
class StataFloor:
    """A floor directory's directions and every annotator's SDCs (``annotations[name][direction index]``)."""

    path: Path
    floor: str
    directions: list[Direction]
    annotations: dict[str, dict[int, list[Sdc]]]
    snapped: dict[str, int]
    spans: dict[str, int]

    def annotated_by(self, name: str) -> list[int]:
        """Indices of the directions an annotator covered."""
        return sorted(self.annotations.get(name, {}))


def _token_span(direction: Direction, start: int, end: int) -> tuple[Span | None, bool]:
    text = direction.text
    while start < end and text[start].isspace():
        start += 1
    while end > start and text[end - 1].isspace():
        end -= 1
    if start >= end:
        return None, False
    starts = np.asarray(direction.offsets)
    ends = starts + np.array([len(t) for t in direction.tokens])
    inside = np.flatnonzero((ends > start) & (starts < end))
    if inside.size == 0:
        return None, True
    a, b = int(inside[0]), int(inside[-1]) + 1
    snapped = starts[a] != start or ends[b - 1] != end
    return Span(a, b, " ".join(direction.tokens[a:b])), bool(snapped)


def check_floor_dir(path, *, directions: bool) -> Path:
    """``path`` as a :class:`~pathlib.Path` once it is a floor directory with the files a caller needs: the map's
    (:data:`MAP_FILES`) and, with ``directions``, ``directions.csv`` too.

    Raises
    ------
    DataDirError
        In one line: no such directory; a required file missing (the first of :data:`REQUIRED_FILES`, or of
        :data:`MAP_FILES` without ``directions``); with ``directions``, on a map-only floor, naming
        ``DIR/directions.csv`` and saying that the directory has a map only.
    """
    path = Path(path)
    if not path.is_dir():
        raise DataDirError("no such floor directory", path=path)
    needed = REQUIRED_FILES if directions else MAP_FILES
    missing = [rel for rel in needed if not (path / rel).is_file()]
    if missing == ["directions.csv"]:
        has = "a map only" if not (path / "annotations").is_dir() else "a map and annotations but no directions"
        raise DataDirError(
            f"no such file (this command needs the floor's directions; {path} has {has})", path=path / "directions.csv"
        )
    if missing:
        raise DataDirError(f"not a Stata-style floor directory: {missing[0]} is missing", path=path)
    return path


def load_stata_floor(path, *, annotations: bool = True) -> StataFloor:
    """Load a Stata-style floor directory (without ``annotations``, its directions only: ``annotations/`` is not
    read, and the floor has no annotators).

    Raises
    ------
    DataDirError
        When a required file is missing (on a map-only floor: naming ``directions.csv``, :func:`check_floor_dir`),
        the CSV header has no route columns, or an annotation file is
        malformed or has spans outside its direction; the error names the file and element.
    """
    path = check_floor_dir(path, directions=True)
    floor, directions = _read_directions(path)
    by_cell = {(d.row, d.route): d for d in directions}
    sdcs_of: dict[str, dict[int, list[Sdc]]] = {}
    snapped: dict[str, int] = {}
    counted: dict[str, int] = {}
    folder = path / "annotations"
    for ann_dir in sorted(p for p in folder.iterdir() if p.is_dir()) if annotations and folder.is_dir() else []:
        name = ann_dir.name
        sdcs_of[name], snapped[name], counted[name] = {}, 0, 0
        for file in sorted(ann_dir.glob("subject_row_*.xml")):
            row = int(re.search(r"subject_row_(\d+)\.xml$", file.name).group(1))
            for d, sdcs, n, moved in _read_session(file, row, by_cell):
                sdcs_of[name][d.index] = sdcs
                counted[name] += n
                snapped[name] += moved
    return StataFloor(path, floor, directions, sdcs_of, snapped, counted)


def _read_directions(path: Path) -> tuple[str, list[Direction]]:
    """``(floor name, directions)`` of ``directions.csv``: one direction per subject row and route column."""
    csv_path = path / "directions.csv"
    try:
        with open(csv_path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise DataDirError(f"not UTF-8 text (byte {exc.start})", path=csv_path) from None
    if not rows:
        raise DataDirError("empty file", path=csv_path)
    header = rows[0]
    routes = [(k, _ROUTE.match(h)) for k, h in enumerate(header)]
    routes = [(k, m.group(1), m.group(2)) for k, m in routes if m]
    if not routes:
        raise DataDirError("no route columns named 'R<start> to R<goal>' in the header", path=csv_path, line=1)
    floor = rows[1][2] if len(rows) > 1 and len(rows[1]) > 2 else path.name
    directions = []
    for r, row in enumerate(rows[1:]):
        if not any(cell.strip() for cell in row):
            continue
        subject = row[1] if len(row) > 1 else f"row {r}"
        for j, (k, a, b) in enumerate(routes):
            text = row[k] if k < len(row) else ""
            toks = tokenize_with_offsets(text)
            directions.append(
                Direction(
                    len(directions),
                    subject,
                    r,
                    j,
                    f"R{a}",
                    f"R{b}",
                    text,
                    tuple(t for t, _ in toks),
                    tuple(o for _, o in toks),
                )
            )
    return floor, directions


def _read_session(file: Path, row: int, by_cell: dict) -> list[tuple[Direction, list[Sdc], int, int]]:
    """One annotation file's directions: ``(direction, SDCs, spans counted, spans snapped)`` per ``<instruction>``."""
    try:
        session = ET.parse(file).getroot()
    except ET.ParseError as exc:
        raise DataDirError(f"bad XML: {exc}", path=file, line=exc.position[0]) from None
    out = []
    for j, instr in enumerate(session.findall("instruction")):
        d = by_cell.get((row, j))
        if d is None:
            raise DataDirError(
                f"no direction for data row {row}, route column {j + 1}", path=file, element=f"instruction[{j}]"
            )
        sdcs, counted, snapped = [], 0, 0
        for i, ann in enumerate(instr.findall("annotation")):
            spans, n, moved = _read_annotation(ann, d, file, f"instruction[{j}]/annotation[{i}]")
            sdcs.append(Sdc(**{f: spans[f] for f in FIELDS}))
            counted += n
            snapped += moved
        out.append((d, sdcs, counted, snapped))
    return out


def _read_annotation(ann, d: Direction, file: Path, element: str) -> tuple[dict, int, int]:
    """One ``<annotation>``'s fields as token spans: ``(spans by field, spans counted, spans snapped)``."""
    spans, counted, snapped = {}, 0, 0
    for tag, fname in _XML_FIELDS.items():
        el = ann.find(tag)
        if el is None:
            spans[fname] = None
            continue
        try:
            s, e = int(el.get("start")), int(el.get("end"))
        except (TypeError, ValueError):
            raise DataDirError(f"{tag} start/end must be integers", path=file, element=element) from None
        if s == e:  # (0, 0) and any other zero-length span: the field is empty
            spans[fname] = None
            continue
        if not 0 <= s < e <= len(d.text):
            raise DataDirError(
                f"{tag} span {s}-{e} lies outside the direction's {len(d.text)} characters", path=file, element=element
            )
        span, moved = _token_span(d, s, e)
        spans[fname] = span
        counted += 1
        snapped += moved
    return spans, counted, snapped


def gold_annotator(floor: StataFloor, name: str | None = None) -> str:
    """The annotator whose SDCs are gold on ``floor``: ``name`` when given, else :data:`GOLD_ANNOTATOR` if present,
    else the first human annotator by name (:data:`MACHINE_ANNOTATOR` never is). The one rule that ``routekit sdc
    train|eval`` (``--annotator``) and the Stata follower's evaluations read.

    Raises
    ------
    DataDirError
        In one line: ``name`` annotated nothing on the floor (naming the annotators found), or without ``name``,
        the floor has no human annotations.
    """
    if name is not None:
        if name not in floor.annotations:
            raise DataDirError(
                f"no annotations by {name!r} (found: {', '.join(sorted(floor.annotations)) or 'none'})",
                path=floor.path / "annotations",
            )
        return name
    humans = [a for a in sorted(floor.annotations) if a != MACHINE_ANNOTATOR]
    if not humans:
        raise DataDirError("no human annotations (annotations/<annotator>/subject_row_KK.xml)", path=floor.path)
    return GOLD_ANNOTATOR if GOLD_ANNOTATOR in humans else humans[0]
