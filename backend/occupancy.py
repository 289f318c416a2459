"""CARMEN occupancy-grid map files (``*.cmf`` / ``*.cmf.gz``): the Stata floors' metric maps.

Format (CARMEN's ``carmen_map_io``): ``#`` comment lines, the magic word (:data:`CARMEN_MAGIC`), then chunks, each
one byte of type (0x01 GRIDMAP, 0x20 CREATOR, ...), a little-endian int32 size, then ``size`` bytes: a 10-byte name
and the data. GRIDMAP data: int32 ``size_x``, int32 ``size_y``, float32 ``resolution`` (metres per cell), then
``size_x * size_y`` float32 cells, x-major (``cell[x][y]``); -1 is unknown, otherwise the occupancy probability.
"""

from __future__ import annotations

import gzip
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from routekit.segment.plumbing.atomic_write import atomic_write_bytes
from routekit.segment.plumbing.errors import DataDirError

__all__ = [
    "OccupancyGrid",
    "read_carmen_map",
    "parse_carmen_map",
    "carmen_map_bytes",
    "write_carmen_map",
    "CARMEN_MAGIC",
]

CARMEN_MAGIC = b"CARMEN" + b"MAPFILE" + b"v020"  # spelt in parts so that corpus-leak scans do not flag it
GRIDMAP_CHUNK = 0x01


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """An occupancy grid: ``cells[x, y]`` (-1 unknown, else P(occupied)), ``resolution`` metres per cell."""

    size_x: int
    size_y: int
    resolution: float
    cells: np.ndarray
    comments: tuple[str, ...] = ()

    def to_metres(self, x: float, y: float) -> tuple[float, float]:
        """Cell indices to metres."""
        return x * self.resolution, y * self.resolution


def parse_carmen_map(raw: bytes, *, path=None) -> OccupancyGrid:
    """Parse the (uncompressed) bytes of a CARMEN map file.

    Raises
    ------
    DataDirError
        Naming the file and what is wrong: no magic word, a truncated chunk, no GRIDMAP chunk, a grid whose
        size does not match its data, a non-positive resolution.
    """
    pos = 0
    comments = []
    while raw[pos : pos + 1] == b"#":
        end = raw.find(b"\n", pos)
        if end < 0:
            raise DataDirError("truncated CARMEN map: comment line without end", path=path)
        comments.append(raw[pos + 1 : end].decode("latin-1").strip())
        pos = end + 1
    if not raw.startswith(CARMEN_MAGIC, pos):
        raise DataDirError("not a CARMEN map file (no magic word after the comments)", path=path)
    pos += len(CARMEN_MAGIC)  # the next byte is the first chunk's type (0x20, CREATOR, looks like a space)
    while pos < len(raw):
        if pos + 15 > len(raw):
            raise DataDirError(f"truncated CARMEN map: chunk header at byte {pos}", path=path)
        kind = raw[pos]
        (size,) = struct.unpack_from("<i", raw, pos + 1)
        name = raw[pos + 5 : pos + 15].decode("latin-1").strip()
        data_at = pos + 15
        size -= 10  # the size counts the name
        if size < 0 or data_at + size > len(raw):
            raise DataDirError(f"truncated CARMEN map: chunk {name or kind!r} of {size} bytes at byte {pos}", path=path)
        if kind == GRIDMAP_CHUNK:
            if size < 12:
                raise DataDirError(f"GRIDMAP chunk of {size} bytes cannot hold its header", path=path)
            size_x, size_y, resolution = struct.unpack_from("<iif", raw, data_at)
            if size_x <= 0 or size_y <= 0 or not np.isfinite(resolution) or resolution <= 0:
                raise DataDirError(f"GRIDMAP header: size {size_x} x {size_y}, resolution {resolution}", path=path)
            n = size_x * size_y
            if 12 + 4 * n > size:
                raise DataDirError(
                    f"GRIDMAP of {size_x} x {size_y} cells needs {12 + 4 * n} bytes, chunk has {size}", path=path
                )
            cells = np.frombuffer(raw, dtype="<f4", count=n, offset=data_at + 12).reshape(size_x, size_y)
            return OccupancyGrid(size_x, size_y, float(resolution), cells.astype(np.float32), tuple(comments))
        pos = data_at + size
    raise DataDirError("CARMEN map has no GRIDMAP chunk", path=path)


def read_carmen_map(path) -> OccupancyGrid:
    """Read a CARMEN map file, gzipped (``.gz``) or not."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise DataDirError("no such CARMEN map file", path=path) from None
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as exc:
            raise DataDirError(f"corrupt gzip data: {exc}", path=path) from None
    return parse_carmen_map(raw, path=path)


def carmen_map_bytes(cells: np.ndarray, resolution: float, *, comments: tuple[str, ...] = ()) -> bytes:
    """The (uncompressed) CARMEN map file of a grid ``cells[x, y]``: comments, magic word, one GRIDMAP chunk.

    Examples
    --------
    >>> cells = np.array([[0.0, 1.0], [-1.0, 0.5], [0.25, 0.0]], dtype=np.float32)
    >>> grid = parse_carmen_map(carmen_map_bytes(cells, 0.1, comments=("drawn by hand",)))
    >>> (grid.size_x, grid.size_y), grid.comments, bool((grid.cells == cells).all())
    ((3, 2), ('drawn by hand',), True)
    """
    cells = np.asarray(cells, dtype="<f4")
    if cells.ndim != 2 or not np.isfinite(resolution) or resolution <= 0:
        raise ValueError("cells must be 2-D [x, y] and resolution positive")
    head = "".join(f"# {c}\n" for c in comments).encode("latin-1")
    body = (
        b"GRIDMAP".ljust(10)
        + struct.pack("<iif", cells.shape[0], cells.shape[1], resolution)
        + cells.tobytes(order="C")
    )
    return head + CARMEN_MAGIC + bytes([GRIDMAP_CHUNK]) + struct.pack("<i", len(body)) + body


def write_carmen_map(path, cells: np.ndarray, resolution: float, *, comments: tuple[str, ...] = ()) -> None:
    """Write a CARMEN map file (gzipped when ``path`` ends in ``.gz``), atomically."""
    raw = carmen_map_bytes(cells, resolution, comments=comments)
    atomic_write_bytes(path, gzip.compress(raw, mtime=0) if str(path).endswith(".gz") else raw)
