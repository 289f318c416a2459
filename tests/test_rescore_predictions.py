"""Following figures rescored from their own predictions by tests/rescore.py (standard library, apart from the
library's metric code): a small run of ``policy eval`` per environment, and every saved result in
notebooks/policy_results/ with a ``NAME.predictions.jsonl`` beside ``NAME.json``.

Each check compares two computations of the same figures (the command's rows and the rescoring of the ends it
wrote), never a pinned number."""

from __future__ import annotations

import functools
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import OFFICE, ROOT, shared_data
from rescore import read_predictions, regions, rescore_folds, rescore_follow_through, rescore_sail_eval, rescore_stata

from routekit.segment.plumbing.cli import main

RESULTS = ROOT / "notebooks" / "policy_results"
FIGURES = ("success", "mean_error_m", "n", "per_fold")
UNSCORED = ("random-destination", "complete+chunking-selection")
"""Rows with no per-item ends: an expectation over every place, and the chosen candidates of the CRF's k best."""


def _eval(tmp_path, capsys, *args) -> tuple[dict, list[dict]]:
    out = tmp_path / "predictions.jsonl"
    assert main(["policy", "eval", *args, "--json", "--quiet", "--predictions", str(out)]) == 0
    return json.loads(capsys.readouterr().out), read_predictions(out)


def _check_folds(tables: dict, predictions: list[dict], office_maps=None) -> None:
    """Every row of every table (``{table: rows}``) that has ends equals their rescoring, and every rescored
    row is one of them."""
    rescored = rescore_folds(predictions, office_maps)
    seen = set()
    for table, rows in tables.items():
        for row in rows:
            if row["config"] in UNSCORED:
                assert (table, row["config"]) not in rescored
                continue
            seen.add((table, row["config"]))
            assert {k: row[k] for k in FIGURES} == {k: rescored[(table, row["config"])][k] for k in FIGURES}, (
                table,
                row["config"],
            )
    assert seen == set(rescored)


def test_office_rows_are_what_their_predictions_rescore_to(tmp_path, capsys):
    result, predictions = _eval(
        tmp_path,
        capsys,
        *("--env", "office", "--rounds", "1", "--train-limit", "20", "--epochs", "2", "--kbest", "0"),
        *("--configs", "complete,random-destination"),
    )
    assert {p["fold"] for p in predictions} == {"floor-a", "floor-b", "floor-c"}
    assert all(p["end"]["place"] and p["goal"]["office"] for p in predictions)
    _check_folds({"main": result["rows"]}, predictions, OFFICE / "maps")


def test_office_follow_through_is_what_its_predictions_rescore_to(tmp_path, capsys):
    """``routekit compare`` on every 9th office instruction: each front end's follow-through is the share of
    its labellings' ends that its predictions place at a door of the goal office."""
    from routekit.segment.corpus import read_corpus, write_jsonl

    corpus = tmp_path / "office"
    corpus.mkdir()
    write_jsonl(read_corpus(OFFICE)[::9], corpus / "slice.jsonl")
    (corpus / "maps").symlink_to(OFFICE / "maps", target_is_directory=True)
    out = tmp_path / "predictions.jsonl"
    assert main(["compare", str(corpus), "--folds", "3", "--json", "--quiet", "--predictions", str(out)]) == 0
    result = json.loads(capsys.readouterr().out)
    predictions = read_predictions(out)
    assert len(predictions) == len(result["rows"]) * result["instructions"]
    assert {r["front_end"]: r["follow_through"] for r in result["rows"]} == rescore_follow_through(
        predictions, OFFICE / "maps"
    )


def test_stata_rows_are_what_their_predictions_rescore_to(tmp_path, capsys):
    """``policy eval --env stata`` on stata8's map with 4 of its subjects' rows (the shortest-path expert, one
    round): every row with ends is what its own predictions rescore to."""
    from conftest import stata_floor_of_rows

    floor_dir = stata_floor_of_rows(shared_data("stata8"), tmp_path / "floor", range(4))
    result, predictions = _eval(
        tmp_path,
        capsys,
        *("--env", "stata", "--data", str(floor_dir), "--rounds", "1", "--stata-expert", "goal"),
        *("--configs", "complete,random-destination"),
    )
    assert len(predictions) == result["rows"][0]["n"]
    # the policy's swapped-words rollouts are written too (one per direction with a partner), so both halves of
    # its control are rescored below, against the original goal and against the partner's
    swapped = [p for p in predictions if p.get("swapped:complete") is not None]
    assert swapped and all(p["partner"] is not None and p["partner_goal"] for p in swapped)
    complete = next(r for r in result["rows"] if r["config"] == "complete")
    assert complete["swapped_words_success"] is not None and complete["swapped_words_partner_goal"] is not None
    _check_stata(result, predictions, floor_dir)


@pytest.fixture(scope="module")
def sail_slice(tmp_path_factory):
    """Every 8th SAIL paragraph and exactly its sentences (as tests/test_sail.py's ``sail_subset``)."""
    folder = shared_data("sail")
    dest = tmp_path_factory.mktemp("sail-slice")
    (dest / "maps").symlink_to(folder / "maps", target_is_directory=True)
    paragraphs = ET.parse(folder / "Paragraph.xml")
    kept = {e.get("id") for e in paragraphs.getroot().findall("example")[::8]}
    sentences = ET.parse(folder / "SingleSentence.xml")
    for tree, own in ((paragraphs, lambda e: e.get("id")), (sentences, lambda e: e.get("id").rpartition("-")[0])):
        root = tree.getroot()
        for e in root.findall("example"):
            if own(e) not in kept:
                root.remove(e)
    paragraphs.write(dest / "Paragraph.xml", encoding="unicode", xml_declaration=True)
    sentences.write(dest / "SingleSentence.xml", encoding="unicode", xml_declaration=True)
    return dest


def test_sail_rows_of_both_tasks_are_what_their_predictions_rescore_to(sail_slice, tmp_path, capsys):
    result, predictions = _eval(
        tmp_path,
        capsys,
        *("--env", "sail", "--data", str(sail_slice), "--stata", str(shared_data("stata8"))),
        *("--task", "both", "--rounds", "1", "--train-limit", "40", "--configs", "complete,no-stop,random-destination"),
    )
    assert {p["table"] for p in predictions} == {"single", "paragraph"}
    assert {p["fold"] for p in predictions} == {"grid", "jelly", "l"}
    assert any(p["goal"]["heading"] is None for p in predictions) and any(
        p["goal"]["heading"] is not None for p in predictions
    )
    _check_folds({"single": result["single"]["rows"], "paragraph": result["paragraph"]["rows"]}, predictions)


def _saved_with_predictions() -> list[str]:
    return sorted(
        p.name[: -len(".predictions.jsonl")]
        for p in RESULTS.glob("*.predictions.jsonl")
        if (RESULTS / (p.name[: -len(".predictions.jsonl")] + ".json")).exists()
        and not p.name.startswith("stata_decoder_")  # the decoder's: tests/test_stata_decoder_docs.py
    )


STATA_FIGURES = ("success", "within_10m", "within_15m", "inside_region", "mean_error_m", "n")


@pytest.mark.parametrize("name", _saved_with_predictions())
def test_saved_rows_are_what_their_saved_predictions_rescore_to(name):
    doc = json.loads((RESULTS / f"{name}.json").read_text())
    predictions = read_predictions(RESULTS / f"{name}.predictions.jsonl")
    result = doc["result"]
    env = result["env"] if "env" in result else "sail"
    if "follow_through" in result.get("rows", [{}])[0]:
        # `routekit compare` (Table 4 on the office corpus): each front end's follow-through from its ends
        got = rescore_follow_through(predictions, OFFICE / "maps")
        assert got == {r["front_end"]: r["follow_through"] for r in result["rows"]}
    elif "front_end" in next(iter(result.get("single", result.get("paragraph", {"rows": [{}]}))["rows"]), {}):
        # `routekit sail eval` (the front ends on SAIL): every row's accuracy against the raw XML's paths
        rows = {
            (t, r["front_end"]): r["accuracy"]
            for t in ("single", "paragraph")
            if t in result
            for r in result[t]["rows"]
        }
        assert rescore_sail_eval(shared_data("sail"), predictions) == rows
    elif env == "office":
        _check_folds({"main": result["rows"]}, predictions, OFFICE / "maps")
    elif env == "sail":
        _check_folds({t: result[t]["rows"] for t in ("single", "paragraph") if t in result}, predictions)
    else:
        _check_stata(result, predictions)


@functools.lru_cache(maxsize=4)
def _stata_geometry(floor_dir: str) -> tuple[dict, dict]:
    """The roadmap's node positions and the regions' polygons of a floor (read once per floor and process: every
    saved Stata result of the same floor shares them)."""
    from routekit.backend.stata.floor_map import load_stata_map  # the roadmap's node positions only

    floor_map = load_stata_map(Path(floor_dir))
    node_xy = {n: (d["x"], d["y"]) for n, d in floor_map.roadmap.graph.nodes(data=True)}
    return node_xy, regions(Path(floor_dir) / "map" / "regions.tag", floor_map.grid.resolution)


def _check_stata(result: dict, predictions: list[dict], floor_dir=None) -> None:
    """Every Stata row with ends is what they rescore to: success, within 10 / 15 m, inside the region, mean
    error, and both halves of the swapped-words control where the predictions hold the swapped ends (the
    decoder rows'; the policy rows' swapped ends are not written)."""
    if floor_dir is None:
        floor_dir = shared_data(Path(result["data"]).name)  # saved as ../shared/data/NAME from the repo root
    node_xy, polygons = _stata_geometry(str(floor_dir))
    rows = [r for r in result["rows"] if r["config"] not in UNSCORED]
    rescored = rescore_stata(predictions, [r["config"] for r in rows], node_xy, polygons)
    assert set(rescored) == {r["config"] for r in rows}, "a row without ends in the predictions"
    for row in rows:
        got = rescored[row["config"]]
        figures = STATA_FIGURES + tuple(
            k for k in ("swapped_words_success", "swapped_words_partner_goal") if k in got and k in row
        )
        assert {k: row[k] for k in figures} == {k: got[k] for k in figures}, row["config"]
