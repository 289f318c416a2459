"""The tag files of a Stata-style floor directory: ``map/objects.tag`` (the named objects) and ``map/regions.tag``
(the start and goal regions of the routes).

Tag lines are ``tag:NAME polygon:x,y:x,y:...:`` or ``tag:NAME point:x,y:``, in grid cells; an object's polygon of
fewer than 3 distinct vertices or of zero area is read as a point object, with a :class:`TagWarning` (a region's is
an error: a region must have an area).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from routekit.segment.plumbing.errors import MapError, RoutekitWarning

__all__ = ["Tag", "TagWarning", "parse_tags", "read_tags"]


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
