"""Shared fixtures: small hand-made floors, and the public corpora in ../shared/data.

Tests that need ../shared/data skip with a reason when it is absent, and fail
instead when ROUTEKIT_REQUIRE_SHARED=1 (CI sets it), so CI always runs them.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
OFFICE = ROOT / "annotations" / "office"


def shared_data(name: str) -> Path:
    """Path of ``../shared/data/<name>``; skip (or fail under ROUTEKIT_REQUIRE_SHARED=1) when absent."""
    path = SHARED_DATA / name
    if not path.exists():
        message = f"public corpus {name!r} not found at {path}"
        if os.environ.get("ROUTEKIT_REQUIRE_SHARED") == "1":
            pytest.fail(message + " (ROUTEKIT_REQUIRE_SHARED=1)")
        pytest.skip(message)
    return path


def corridor_doc() -> dict:
    """A fixture floor exercising every label from S facing north (see test_actions.py for the expected table).

    ::

        LZ ---- E ---- RZ        doors at E: 107 left, 108 right, 109 ahead
                |                door 106 right (y=25)
                X2 ---- R2       door 110 right, at X2 itself (same place as hallway R2)
                |                doors 104 left (y=14), 105 right (y=15)
        L1 ---- X1 ---- R1
                |                doors 101 left (y=3), 102 right (y=5), 103 left (y=7)
                S
    """
    return {
        "schema": "routekit-floor/1",
        "name": "corridor",
        "places": [
            {"id": "S", "kind": "hall_end", "x": 0, "y": 0},
            {"id": "X1", "kind": "intersection", "x": 0, "y": 10},
            {"id": "X2", "kind": "intersection", "x": 0, "y": 20},
            {"id": "E", "kind": "intersection", "x": 0, "y": 30},
            {"id": "L1", "kind": "hall_end", "x": -8, "y": 10},
            {"id": "R1", "kind": "hall_end", "x": 8, "y": 10},
            {"id": "R2", "kind": "hall_end", "x": 8, "y": 20},
            {"id": "LZ", "kind": "hall_end", "x": -8, "y": 30},
            {"id": "RZ", "kind": "hall_end", "x": 8, "y": 30},
        ],
        "hallways": [
            ["S", "X1"],
            ["X1", "X2"],
            ["X2", "E"],
            ["X1", "L1"],
            ["X1", "R1"],
            ["X2", "R2"],
            ["E", "LZ"],
            ["E", "RZ"],
        ],
        "doors": [
            {"office": "101", "hallway": ["S", "X1"], "at": 3, "side": "left"},
            {"office": "102", "hallway": ["S", "X1"], "at": 5, "side": "right"},
            {"office": "103", "hallway": ["S", "X1"], "at": 7, "side": "left"},
            {"office": "104", "hallway": ["X1", "X2"], "at": 4, "side": "left"},
            {"office": "105", "hallway": ["X1", "X2"], "at": 5, "side": "right"},
            {"office": "110", "hallway": ["X1", "X2"], "at": 10, "side": "right"},
            {"office": "106", "hallway": ["X2", "E"], "at": 5, "side": "right"},
            {"office": "107", "hallway": ["X2", "E"], "at": 10, "side": "left"},
            {"office": "108", "hallway": ["E", "X2"], "at": 0, "side": "left"},
            {"office": "109", "end": "E", "from": "X2"},
        ],
    }


def stata_floor_of_rows(folder: Path, dest: Path, rows, annotators=("stefie10",)) -> Path:
    """A floor directory of ``folder``'s layout (made at test time, never committed) holding only some subjects'
    rows: the map, the CSV rows and the annotators' files, renumbered."""
    import csv
    import io
    import shutil

    shutil.copytree(folder / "map", dest / "map")
    table = list(csv.reader(io.StringIO((folder / "directions.csv").read_text(encoding="utf-8"))))
    with open(dest / "directions.csv", "w", newline="", encoding="utf-8") as fh:
        csv.writer(fh).writerows([table[0]] + [table[1 + k] for k in rows])
    for name in annotators:
        (dest / "annotations" / name).mkdir(parents=True)
        for new, k in enumerate(rows):
            shutil.copy(
                folder / "annotations" / name / f"subject_row_{k:02d}.xml",
                dest / "annotations" / name / f"subject_row_{new:02d}.xml",
            )
    return dest


def write_json(path: Path, doc) -> Path:
    path.write_text(json.dumps(doc, indent=1))
    return path


@pytest.fixture
def corridor(tmp_path):
    from routekit.backend.maps import load_floor

    return load_floor(write_json(tmp_path / "corridor.json", corridor_doc()))


@pytest.fixture(scope="session")
def office():
    """The office corpus's instructions and its floors (read once; both are read-only)."""
    from routekit.backend.gold_paths import maps_for
    from routekit.segment.corpus import read_corpus

    instructions = read_corpus(OFFICE)
    return instructions, maps_for(instructions, OFFICE / "maps")


def working_tree_kernel(tmp_path, monkeypatch) -> str:
    """A kernelspec running this test's Python with the working tree first on its path, so the notebook imports
    the working tree's routekit even where the suite runs against an installed (non-editable) copy, as in CI.

    The checkout's root *is* the ``routekit`` package (``package-dir`` in pyproject.toml), so a folder holding a
    link ``routekit -> ROOT`` makes ``import routekit`` read the working tree."""
    tree = tmp_path / "tree"
    tree.mkdir()
    (tree / "routekit").symlink_to(ROOT, target_is_directory=True)
    spec = tmp_path / "jupyter" / "kernels" / "routekit-tree"
    spec.mkdir(parents=True)
    path = os.pathsep.join(p for p in (str(tree), os.environ.get("PYTHONPATH", "")) if p)
    spec.joinpath("kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "env": {"PYTHONPATH": path},
                "display_name": "routekit (working tree)",
                "language": "python",
            }
        )
    )
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    return "routekit-tree"
