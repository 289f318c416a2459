"""notebooks/policy.ipynb runs from scratch: Table I from the saved command output beside the paper's, and a
freshly trained policy drawing Fig. 6."""

import shutil

import pytest

from conftest import ROOT

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")


def test_policy_notebook_runs(tmp_path):
    work = tmp_path / "notebooks"
    work.mkdir()
    shutil.copytree(ROOT / "notebooks" / "policy_results", work / "policy_results")
    nb = nbformat.read(ROOT / "notebooks" / "policy.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(work)}}).execute()
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "complete" in text and "random-destination" in text and "reached the goal:" in text
    assert (work / "fig6.png").stat().st_size > 10_000
    images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert images
