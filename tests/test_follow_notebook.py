"""notebooks/policy.ipynb runs from scratch on the working tree's code: Table I printed from the saved output of
`routekit policy eval --json` beside the paper's, and a freshly trained policy drawing Fig. 6. The follow tables
of docs/following.md (the README's until issue 28) carry the same figures as those saved outputs (checked here,
not typed into the test)."""

import json
import re
import shutil

import pytest
from conftest import ROOT, working_tree_kernel

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

RESULTS = ROOT / "notebooks" / "policy_results"


def _saved(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def test_policy_notebook_prints_the_saved_commands_rows(tmp_path, monkeypatch):
    work = tmp_path / "notebooks"
    work.mkdir()
    shutil.copytree(RESULTS, work / "policy_results")
    nb = nbformat.read(ROOT / "notebooks" / "policy.ipynb", as_version=4)
    nbclient.NotebookClient(
        nb,
        timeout=600,
        kernel_name=working_tree_kernel(tmp_path, monkeypatch),
        resources={"metadata": {"path": str(work)}},
    ).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    for name, task in (("office", None), ("sail", "single"), ("sail", "paragraph")):
        doc = _saved(name)
        assert doc["command"] in text
        for r in (doc["result"][task] if task else doc["result"])["rows"]:
            assert re.search(
                rf"^{re.escape(r['config'])}\s+{r['success']:.2f}\s+{r['mean_error_m']:.2f}\s+{r['n']}\b", text, re.M
            ), (name, r)
    assert "reached the goal:" in text
    assert (work / "fig6.png").stat().st_size > 10_000
    assert any("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs)


def _docs_table(title_start: str) -> dict:
    """Rows ``| config | success | error | n | ...`` of the docs/following.md table whose lead-in starts so."""
    text = (ROOT / "docs" / "following.md").read_text()
    start = text.index(title_start)
    block = text[start : text.index("\n\n", text.index("|---", start))]
    rows = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 4 and re.fullmatch(r"[\d.]+", cells[1] or "x"):
            rows[cells[0]] = (float(cells[1]), float(cells[2]), int(cells[3]))
    return rows


@pytest.mark.parametrize(
    "name, task, lead",
    [
        ("office", None, "**Office floors, held out by map**"),
        ("sail", "single", "**SAIL, leave one map out, single sentences"),
        ("sail", "paragraph", "**SAIL paragraphs"),
    ],
)
def test_docs_follow_tables_are_the_saved_command_output(name, task, lead):
    rows = _docs_table(lead)
    result = _saved(name)["result"]
    saved = {r["config"]: (r["success"], r["mean_error_m"], r["n"]) for r in (result[task] if task else result)["rows"]}
    readme = {k.split(" (")[0]: v for k, v in rows.items()}
    assert readme and readme == {k: v for k, v in saved.items()}
