"""The executed notebooks run from scratch without error and reach their stated conclusions."""

import shutil

import pytest

from conftest import ROOT

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")


def test_front_ends_notebook_reproduces_table_4(tmp_path):
    src = ROOT / "notebooks" / "front_ends.ipynb"
    work = tmp_path / "notebooks"
    work.mkdir()
    shutil.copytree(ROOT / "annotations", tmp_path / "annotations")
    nb = nbformat.read(src, as_version=4)
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                            resources={"metadata": {"path": str(work)}}).execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "crf+constrained" in outputs and "6-fold cross-validation on 450 instructions" in outputs
    # the cell asserting that crf+constrained has the highest follow-through ran without error
    final = nb.cells[4].outputs[0]["data"]["text/plain"]
    assert "'crf+constrained': 76.44" in final
