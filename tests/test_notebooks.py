"""The notebook, executed from scratch on the working tree's code, shows the figures `routekit compare --json` prints.

Nothing here is a typed-in figure: the notebook's printed table, its final follow-through cell and its discussion
table are each compared with the JSON of the same command (6 folds, seed 0, every office instruction).
"""

import ast
import io
import json
import re
from contextlib import redirect_stdout
from pathlib import Path

import pytest
from conftest import OFFICE, ROOT, working_tree_kernel

from routekit.segment.plumbing.cli import main

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

# the discussion table's row names
DISCUSSION_ROWS = {
    "baseline": "baseline",
    "crf (plain Viterbi)": "crf",
    "crf + Algorithm 4.1": "crf+paper-viterbi",
    "crf + exact constrained decoding": "crf+constrained",
}


def _numbers(text: str) -> list[float | None]:
    return [None if t == "-" else float(t) for t in text.split()]


def _fmt(row: dict) -> list[float | None]:
    """A JSON row as the table prints it: exact R P F-1, overlap R P F-1, follow-through."""
    out = []
    for part in ("exact", "overlap"):
        d = row[part]
        out += [None] * 3 if d is None else [d["recall"], d["precision"], d["f1"]]
    return out + [row["follow_through"]]


@pytest.fixture(scope="module")
def command_json():
    """``routekit compare annotations/office --folds 6 --jobs 2 --json`` (the notebook's configuration)."""
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["compare", str(OFFICE), "--folds", "6", "--jobs", "2", "--json"]) == 0
    return json.loads(buf.getvalue())


def test_front_ends_notebook_shows_the_commands_figures(tmp_path, monkeypatch, command_json):
    nb = nbformat.read(ROOT / "notebooks" / "front_ends.ipynb", as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("import routekit; print(routekit.__file__)"))
    kernel = working_tree_kernel(tmp_path, monkeypatch)
    nbclient.NotebookClient(
        nb, timeout=900, kernel_name=kernel, resources={"metadata": {"path": str(ROOT / "notebooks")}}
    ).execute()
    ran = Path(nb.cells[-1].outputs[0]["text"].strip()).resolve()
    assert ran == (ROOT / "__init__.py").resolve()  # the working tree's routekit ran
    check_figures(nb, command_json)


def check_figures(nb, command_json) -> None:
    """Assert that an executed notebook's printed table, final cell and discussion table are the JSON's figures."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    expected = {r["front_end"]: r for r in command_json["rows"]}

    # the printed Table 4
    table = next(o["text"] for c in code for o in c.outputs if "Follow-through" in o.get("text", ""))
    assert (
        f"{command_json['folds']}-fold cross-validation on {command_json['instructions']} instructions "
        f"(seed {command_json['seed']})"
    ) in table
    printed = {
        m.group(1): _numbers(m.group(2)) for m in re.finditer(r"^(\S+)\s+((?:[-\d.]+\s+){6}[\d.]+)$", table, re.M)
    }
    for name, row in expected.items():
        assert printed[name] == _fmt(row), name

    # the cell ending in the follow-through dict (after asserting the exact decoder leads)
    final = next(
        c
        for c in code
        if c.outputs and "data" in c.outputs[0] and "crf+constrained" in c.outputs[0]["data"].get("text/plain", "")
    )
    assert ast.literal_eval(final.outputs[0]["data"]["text/plain"]) == {
        name: row["follow_through"] for name, row in expected.items()
    }

    # the discussion's table of figures
    discussion = next(c.source for c in nb.cells if c.cell_type == "markdown" and "## Discussion" in c.source)
    rows = {}
    for line in discussion.splitlines():
        cells = [c.strip().strip("*") for c in line.strip().strip("|").split("|")]
        if cells and cells[0] in DISCUSSION_ROWS:
            rows[DISCUSSION_ROWS[cells[0]]] = [None if c == "-" else float(c) for c in cells[1:]]
    assert set(rows) == set(expected)
    for name, figures in rows.items():
        row = expected[name]
        assert figures == [
            None if row["exact"] is None else row["exact"]["f1"],
            row["overlap"]["f1"],
            row["follow_through"],
        ], name
