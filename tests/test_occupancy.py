"""read_carmen_map on the real Stata 8th-floor map (gzip), checked against what the file itself says.

The expected size and resolution come from the file's own text header lines (parsed here, not by the reader), the
cell values from the format's definition, and the orientation from the region polygons of ``map/regions.tag``,
which lie on the floor's free space (NOTES.md: checked there by drawing).
"""

from __future__ import annotations

import gzip
import re

import numpy as np
import pytest
from conftest import shared_data

from routekit.backend.occupancy import read_carmen_map
from routekit.segment.plumbing.errors import DataDirError


@pytest.fixture(scope="module")
def floor8():
    path = shared_data("stata8") / "map" / "occupancy.cmf.gz"
    return path, read_carmen_map(path)


def _header(path) -> dict[str, str]:
    """``# Key : value`` lines at the top of the decompressed file."""
    fields = {}
    with gzip.open(path, "rb") as fh:
        for raw in fh:
            if not raw.startswith(b"#"):
                break
            key, sep, value = raw[1:].decode("latin-1").partition(":")
            if sep:
                fields[key.strip()] = value.strip()
    return fields


def test_size_and_resolution_are_the_headers(floor8):
    path, grid = floor8
    header = _header(path)
    width, height = (int(v) for v in re.fullmatch(r"(\d+)\s*x\s*(\d+)", header["Map size"]).groups())
    assert (grid.size_x, grid.size_y) == (width, height)
    assert grid.cells.shape == (width, height)  # x-major: cells[x, y]
    assert grid.resolution == pytest.approx(float(header["Resolution"]))
    assert grid.to_metres(width, height) == pytest.approx(
        (width * float(header["Resolution"]), height * float(header["Resolution"]))
    )
    assert any("Map size" in c for c in grid.comments)


def test_cells_are_unknown_or_probabilities(floor8):
    _, grid = floor8
    cells = grid.cells
    assert cells.dtype == np.float32 and np.isfinite(cells).all()
    unknown = cells == -1
    known = cells[~unknown]
    assert ((known >= 0) & (known <= 1)).all()
    assert 0 < unknown.mean() < 1 and (known < 0.09).any() and (known >= 0.5).any()  # free space and walls


def _region_centres(path) -> dict[str, tuple[float, float]]:
    centres = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"tag:(\S+) polygon:(.*)", line)
        if m:
            pts = np.array([[float(v) for v in p.split(",")] for p in m.group(2).split(":") if p])
            centres[m.group(1)] = tuple(pts.mean(axis=0))
    return centres


def test_regions_fall_on_free_space(floor8):
    # a reader that swapped x and y, or read the cells y-major, would put most region centres on walls or unknown
    _, grid = floor8
    centres = _region_centres(shared_data("stata8") / "map" / "regions.tag")
    assert len(centres) >= 20
    values = np.array([grid.cells[int(x), int(y)] for x, y in centres.values()])
    free = (values >= 0) & (values < 0.09)  # the original code's blocking threshold (NOTES.md)
    assert free.mean() >= 0.8
    # the same positions in a random grid cell are free far less often
    assert free.mean() > 2 * ((grid.cells >= 0) & (grid.cells < 0.09)).mean()


def test_gzip_and_plain_files_read_the_same(floor8, tmp_path):
    path, grid = floor8
    plain = tmp_path / "occupancy.cmf"
    plain.write_bytes(gzip.decompress(path.read_bytes()))
    again = read_carmen_map(plain)
    assert (again.size_x, again.size_y, again.resolution) == (grid.size_x, grid.size_y, grid.resolution)
    assert np.array_equal(again.cells, grid.cells)
    broken = tmp_path / "broken.cmf.gz"
    broken.write_bytes(path.read_bytes()[:5000])
    with pytest.raises(DataDirError, match="broken.cmf.gz"):
        read_carmen_map(broken)
