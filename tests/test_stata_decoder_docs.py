"""docs/stata-decoder.md's issue-33 tables are the saved JSON, and the saved rows are what their own predictions
rescore to under a scorer written apart from the library's metric code (tests/benchmarks/stata_decoder_tables.py)."""

from __future__ import annotations

import importlib.util
import json

import pytest
from conftest import ROOT, shared_data


def _tables():
    spec = importlib.util.spec_from_file_location(
        "stata_decoder_tables", ROOT / "tests" / "benchmarks" / "stata_decoder_tables.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_results_block_of_the_page_is_its_saved_json():
    mod = _tables()
    text = mod.DOCS.read_text()
    blocks = list(mod._blocks(text))
    assert {m.group(1) for m in blocks} >= {
        "stata_decoder_loro",
        "stata_decoder_unseen",
        "stata_decoder_factors_before",
        "stata_decoder_design_33",
    }
    for m in blocks:
        assert m.group(2) == mod.render_block(m.group(1)) + "\n", m.group(1)


def test_the_polygon_distance_of_the_rescorer():
    mod = _tables()
    square = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]
    assert mod.polygon_distance((2.0, 2.0), square) == 0.0
    assert mod.polygon_distance((7.0, 4.0), square) == pytest.approx(3.0)
    assert mod.polygon_distance((7.0, 8.0), square) == pytest.approx(5.0)


@pytest.mark.parametrize("name", ["stata_decoder_loro", "stata_decoder_unseen"])
def test_saved_rows_are_what_their_predictions_rescore_to(name):
    """The rows of a saved run equal the independent rescoring of its predictions file, and the stored rescoring
    (what the docs' learned-minus-prior line reads) is the one this test recomputes."""
    mod = _tables()
    floor = shared_data("stata8")
    doc = json.loads((mod.RESULTS / f"{name}.json").read_text())
    preds = [json.loads(x) for x in (mod.RESULTS / f"{name}.predictions.jsonl").read_text().splitlines()]
    rescored = mod.rescore(preds, floor)
    rows = {r["config"]: r for r in doc["result"]["rows"]}
    for row in ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior"):
        for key, value in rescored[row].items():
            assert rows[row][key] == value, (row, key)
    assert doc["rescored"] == rescored
    # every swapped pair shares the start and differs in the goal (route names are START-GOAL)
    pairs = [p for p in preds if p["partner"] is not None]
    assert pairs
    route_of = {p["id"]: p["route"] for p in preds}
    for p in pairs:
        start, goal = p["route"].split("-")
        assert p["partner_goal"] != goal and route_of[p["partner"]].split("-") == [start, p["partner_goal"]]
