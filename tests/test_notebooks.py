"""The notebook, executed from scratch on the working tree's code, shows the figures `routekit compare --json` prints.

Nothing here is a typed-in figure: the notebook's printed table, its final follow-through cell and its discussion
table are each compared with the JSON of its own run (6 folds, seed 0, every office instruction), and that run's
printed table with the one the notebook was saved with (the README's headline reads it). That the command prints
the same JSON as the notebook's call is checked on a slice of the corpus: the command only reads its arguments and
calls ``compare_front_ends``, so the slice proves the same mapping without a second full cross-validation.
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


def _table4(nb) -> str:
    """The printed Table 4 of an executed (or saved) notebook."""
    return next(
        "".join(o["text"])
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if "Follow-through" in o.get("text", "")
    )


def test_front_ends_notebook_shows_the_commands_figures(tmp_path, monkeypatch):
    saved = nbformat.read(ROOT / "notebooks" / "front_ends.ipynb", as_version=4)
    nb = nbformat.read(ROOT / "notebooks" / "front_ends.ipynb", as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("import routekit; print(routekit.__file__)"))
    nb.cells.append(nbformat.v4.new_code_cell("import json; print(json.dumps(result))"))  # the run's own JSON
    kernel = working_tree_kernel(tmp_path, monkeypatch)
    nbclient.NotebookClient(
        nb, timeout=900, kernel_name=kernel, resources={"metadata": {"path": str(ROOT / "notebooks")}}
    ).execute()
    ran = Path(nb.cells[-2].outputs[0]["text"].strip()).resolve()
    assert ran == (ROOT / "__init__.py").resolve()  # the working tree's routekit ran
    result = json.loads(nb.cells[-1].outputs[0]["text"])
    nb.cells = nb.cells[:-2]
    assert (result["folds"], result["seed"], result["instructions"]) == (6, 0, 450)
    check_figures(nb, result)
    assert _table4(nb) == _table4(saved)  # the saved output is what the working tree computes


def test_compare_command_prints_the_notebooks_call(tmp_path):
    """``routekit compare CORPUS --folds 6 --jobs 2 --json`` prints what the notebook's ``compare_front_ends(...,
    folds=6, seed=0, jobs=2)`` returns, on every 9th office instruction (a corpus folder with the office maps): the
    command adds no option of its own, so its defaults are the library's."""
    from routekit.backend.comparison import compare_front_ends
    from routekit.backend.gold_paths import maps_for
    from routekit.segment.corpus import read_corpus, write_jsonl

    corpus = tmp_path / "office"
    corpus.mkdir()
    write_jsonl(read_corpus(OFFICE)[::9], corpus / "slice.jsonl")
    (corpus / "maps").symlink_to(OFFICE / "maps", target_is_directory=True)
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["compare", str(corpus), "--folds", "6", "--jobs", "2", "--json"]) == 0
    printed = json.loads(buf.getvalue())
    instructions = read_corpus(corpus)
    call = compare_front_ends(
        instructions, maps_for(instructions, corpus / "maps"), folds=6, seed=0, jobs=2, progress=False
    )
    assert printed == json.loads(json.dumps(call))
    assert printed["instructions"] == 50 and len(printed["rows"]) == 4


def check_figures(nb, command_json) -> None:
    """Assert that an executed notebook's printed table, final cell and discussion table are the JSON's figures."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    expected = {r["front_end"]: r for r in command_json["rows"]}

    # the printed Table 4
    table = _table4(nb)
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
