"""SAIL: map loading, primitive replay of every corpus path, label derivation and alignment, go, evaluation."""

import pytest
from conftest import shared_data

from routekit.backend.maps import Pose
from routekit.backend.sail import (
    SAIL_LABELS,
    align_labels,
    derive_labels,
    execute_labels,
    forward,
    go,
    load_sail_map,
    load_sail_maps,
    read_sail_examples,
    replay_primitives,
    reproduces,
    sail_pose,
    turn,
)
from routekit.segment.plumbing.errors import DataDirError, UnknownLabelError

# a 3 x 2 grid: (0,0)-(1,0)-(2,0) along x, and (1,0)-(1,1) down; SAIL's y grows downward
GRID = """<?xml version="1.0"?>
<map name="Tiny"><nodes>
  <node x="0" y="0" item="sofa"></node><node x="1" y="0" item=""></node>
  <node x="2" y="0" item="lamp"></node><node x="1" y="1" item="easel"></node>
</nodes><edges>
  <edge node1="0,0" node2="1,0" wall="fish" floor="blue"></edge>
  <edge node1="1,0" node2="2,0" wall="fish" floor="brick"></edge>
  <edge node1="1,0" node2="1,1" wall="tower" floor="wood"></edge>
</edges></map>"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "map-tiny.xml"
    path.write_text(GRID)
    return load_sail_map(path)


def test_map_loads_objects_floors_and_walls(tiny):
    g = tiny.graph
    assert tiny.name == "tiny" and g.number_of_nodes() == 4 and g.number_of_edges() == 3
    assert g.nodes["0,0"]["objects"] == ("sofa",) and g.nodes["1,0"]["objects"] == ()
    assert g.edges["1,0", "2,0"]["floor"] == "brick" and g.edges["1,0", "1,1"]["wall"] == "tower"
    assert g.nodes["1,1"]["y"] == -1.0  # +y up in routekit's frame


def test_heading_convention():
    # SAIL: 90 = x+, 0 = y-; "turn left" takes 90 to 0
    assert sail_pose(0, 0, 90) == Pose("0,0", 0) and sail_pose(0, 0, 0) == Pose("0,0", 90)
    assert turn(sail_pose(3, 3, 90), 90) == sail_pose(3, 3, 0)
    assert turn(sail_pose(3, 3, 90), -90) == sail_pose(3, 3, 180)
    with pytest.raises(ValueError):
        sail_pose(0, 0, -1)


def test_forward_follows_edges_only(tiny):
    assert forward(tiny, sail_pose(0, 0, 90)) == sail_pose(1, 0, 90)
    assert forward(tiny, sail_pose(1, 0, 180)) == sail_pose(1, 1, 180)  # 180 = y+, "down" the grid
    assert forward(tiny, sail_pose(1, 0, 0)) is None
    assert forward(tiny, sail_pose(2, 0, 90)) is None


def test_go_every_label(tiny):
    start = sail_pose(0, 0, 90)
    assert go("TL", start, tiny) == sail_pose(0, 0, 0)
    assert go("TR", start, tiny) == sail_pose(0, 0, 180)
    assert go("TA", start, tiny) == sail_pose(0, 0, 270)
    assert go("F1", start, tiny) == sail_pose(1, 0, 90)
    assert go("F2", start, tiny) == sail_pose(2, 0, 90)
    assert go("FE", start, tiny) == sail_pose(2, 0, 90)
    for label in ("F3", "F4", "F5", "F6", "F7", "F8"):
        assert go(label, start, tiny) is None
    assert go("FE", sail_pose(1, 0, 180), tiny) is None  # only one place to the end: that is F1
    assert execute_labels(["F1", "TR", "F1"], start, tiny) == sail_pose(1, 1, 180)
    with pytest.raises(UnknownLabelError):
        go("JUMP", start, tiny)
    assert len(SAIL_LABELS) == 12


def test_derive_labels_merges_turn_runs_and_forward_runs(tiny):
    path = [(0, 0, -1), (0, 0, 90), (1, 0, 90), (1, 0, 180), (1, 1, 180), (1, 1, 90), (1, 1, 0), (1, 1, 270)]
    moves, odd = replay_primitives(tiny, path)
    assert moves == ["INIT", "FORWARD", "RIGHT", "FORWARD", "LEFT", "LEFT", "LEFT"] and odd == []
    assert derive_labels(tiny, path) == ["F1", "TR", "F1", "TR"]  # three lefts are one right
    assert derive_labels(tiny, [(0, 0, 90), (1, 0, 90), (2, 0, 90)]) == ["FE"]
    assert derive_labels(tiny, [(0, 0, 90), (0, 0, 0), (0, 0, 270)]) == ["TA"]
    assert reproduces(tiny, path, ["F1", "TR", "F1", "TR"])


def test_align_labels_puts_cue_words_in_their_chunk():
    tokens = "turn left and walk forward two segments".split()
    assert align_labels(tokens, ["TL", "F2"]) == ["B-TL", "I-TL", "B-F2", "I-F2", "I-F2", "I-F2", "I-F2"]
    assert align_labels(["face", "the", "lamp"], []) == ["O", "O", "O"]
    with pytest.raises(ValueError):
        align_labels(["go"], ["F1", "TL"])


def test_bad_map_files(tmp_path):
    bad = tmp_path / "map-bad.xml"
    bad.write_text(GRID.replace('node2="2,0"', 'node2="9,9"'))
    with pytest.raises(DataDirError, match=r"map-bad\.xml: edge\[1\]: dangling edge: no node '9,9'"):
        load_sail_map(bad)
    bad.write_text(GRID.replace('x="2"', 'x="two"'))
    with pytest.raises(DataDirError, match="must be integers"):
        load_sail_map(bad)
    bad.write_text("<map name='x'><nodes>")
    with pytest.raises(DataDirError, match="bad XML"):
        load_sail_map(bad)
    with pytest.raises(DataDirError, match="not a SAIL data directory"):
        load_sail_maps(tmp_path)


@pytest.fixture(scope="module")
def sail():
    folder = shared_data("sail")
    maps = load_sail_maps(folder)
    return (
        folder,
        maps,
        read_sail_examples(folder / "SingleSentence.xml", maps),
        read_sail_examples(folder / "Paragraph.xml", maps),
    )


def test_corpus_counts(sail):
    _, maps, single, para = sail
    assert len(single) == 3237 and len(para) == 706
    assert {m: sum(e.map == m for e in single) for m in maps} == {"grid": 874, "jelly": 1293, "l": 1070}
    assert [maps[m].graph.number_of_nodes() for m in ("grid", "jelly", "l")] == [28, 38, 34]


def test_every_path_replays_with_primitives(sail):
    _, maps, single, para = sail
    odd = {e.id: replay_primitives(maps[e.map], e.path)[1] for e in single + para}
    odd = {k: v for k, v in odd.items() if v}
    # two steps in the whole corpus are no single primitive: a one-step turn around, and a jump in paragraph 807
    assert odd == {"1286-6": [0], "807": [3]}


def test_labels_reproduce_the_paths(sail):
    _, maps, single, para = sail
    assert sum(not reproduces(maps[e.map], e.path, e.labels) for e in single) == 1
    assert sum(not reproduces(maps[e.map], e.path, e.labels) for e in para) == 1
    used = {lab for e in single for lab in e.labels}
    assert used <= set(SAIL_LABELS) and {"TL", "TR", "TA", "FE", "F1"} <= used


def test_tags_agree_with_labels(sail):
    from routekit.segment.labels import chunk_labels

    _, _, single, _ = sail
    aligned = [e for e in single if e.tags]
    assert len(aligned) >= 3200
    assert all(chunk_labels(e.tags) == list(e.labels) and len(e.tags) == len(e.tokens) for e in aligned)


@pytest.fixture(scope="module")
def sail_subset(sail, tmp_path_factory):
    """Every 8th paragraph of Paragraph.xml (document order, so all three maps) and exactly the single sentences it
    was split into (``N-k`` belongs to paragraph ``N``), written at test time beside a link to the corpus's maps.

    The subset keeps what the protocol's bookkeeping depends on: every map has test items and training sentences,
    the paragraphs' data segmentation joins each to its own sentences, and unknown start headings occur."""
    import xml.etree.ElementTree as ET

    folder = sail[0]
    dest = tmp_path_factory.mktemp("sail-subset")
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


def _rescored(data, task: str, predictions: list[dict]) -> dict:
    """Per row, each map's accuracy (%) and their mean, scored here from the raw XML's paths (ElementTree, ast)
    against each prediction's end pose: paragraphs on the place, single sentences on the full pose (the place alone
    where the last heading is -1)."""
    import ast
    import xml.etree.ElementTree as ET

    name = "SingleSentence.xml" if task == "single" else "Paragraph.xml"
    paths = {
        (e.get("map").lower(), e.get("id")): ast.literal_eval(e.find("path").text.strip())
        for e in ET.parse(data / name).getroot().iter("example")
    }
    hits: dict = {}
    for p in predictions:
        last, end = paths[p["map"], p["id"]][-1], p["end"]
        ok = end is not None and (end[0], end[1]) == (last[0], last[1])
        if task == "single":
            ok = ok and (last[2] == -1 or end[2] == last[2])
        hits.setdefault(p["front_end"], {}).setdefault(p["map"], []).append(ok)
    out = {}
    for row, per_map in hits.items():
        maps = {m: round(100 * sum(v) / len(v), 2) for m, v in per_map.items()}
        out[row] = (round(sum(maps.values()) / len(maps), 2), maps)
    return out


@pytest.mark.parametrize("task", ["single", "paragraph"])
def test_leave_one_map_out_on_a_subset_scores_each_map_as_published(sail_subset, task):
    """The default ``evaluate_sail`` run (the published protocol: leave one map out, single sentences on the full
    pose, paragraphs on the place executing the data's own sentences, start heading unknown) on every 8th
    paragraph and its sentences: its rows, each map's figure and their mean are what its own predictions rescore
    to, and the exact decoder beats standing still.

    Nothing here depends on the corpus's size: the folds, the criteria, the segmentation and the averaging are
    the same code on the subset (the folds' training sets are checked on the whole corpus by
    test_sail_protocol.py). How the full corpus's figures compare with Chen and Mooney's is a result, not a
    behaviour: test_saved_result_beats_chen_and_mooney checks the saved full run, and
    ``python tests/benchmarks/sail_chen_mooney.py`` reruns it."""
    from routekit.backend.sail_eval import evaluate_sail

    result = evaluate_sail(sail_subset, task, jobs=2, progress=False)
    rows = {r["front_end"]: r for r in result["rows"]}
    assert result["protocol"] == "leave-one-map-out"
    assert (result["criterion"], result["segmentation"], result["start_heading"]) == (
        "pose" if task == "single" else "place",
        "data",
        "unknown",
    )
    assert set(rows) == {"stand-still", "crf", "crf+paper-viterbi", "crf+constrained", "crf+grounded"}
    assert all(n > 0 for n in result["examples"].values()) and set(result["examples"]) == {"grid", "jelly", "l"}
    if task == "paragraph":
        assert result["data_segmentation"]["paragraphs"] == sum(result["examples"].values())
    assert rows["crf+constrained"]["accuracy"] > rows["stand-still"]["accuracy"]
    best = rows["crf+constrained"]
    assert set(best["per_map"]) == {"grid", "jelly", "l"}
    assert best["accuracy"] == pytest.approx(sum(best["per_map"].values()) / 3, abs=0.01)
    rescored = _rescored(sail_subset, task, result["predictions"])
    assert set(rescored) == set(rows)
    for name, row in rows.items():
        accuracy, per_map = rescored[name]
        assert row["per_map"] == pytest.approx(per_map, abs=0.01), name
        assert row["accuracy"] == pytest.approx(accuracy, abs=0.01), name


def test_saved_result_beats_chen_and_mooney():
    """The saved full run of the published protocol (notebooks/policy_results/sail_eval_unknown.json, whose figures
    docs/sail.md and the README show: test_sail_docs.py and test_readme.py check them there) against Chen and
    Mooney's figures: the exact decoder beats them on both tasks, and grounding the actions beats the exact decoder.
    ``python tests/benchmarks/sail_chen_mooney.py`` reruns the protocol and checks the same, and that its rows are
    the saved ones."""
    import json

    from conftest import ROOT

    doc = json.loads((ROOT / "notebooks" / "policy_results" / "sail_eval_unknown.json").read_text())
    assert doc["command"].startswith("routekit sail eval --data ../shared/data/sail --task both")
    for task, published in (("single", 54.40), ("paragraph", 16.18)):  # Chen and Mooney (2011)
        result = doc["result"][task]
        rows = {r["front_end"]: r for r in result["rows"]}
        assert result["protocol"] == "leave-one-map-out"
        assert (result["criterion"], result["segmentation"], result["start_heading"]) == (
            "pose" if task == "single" else "place",
            "data",
            "unknown",
        )
        assert (result["design"], result["seed"]) == ("inner", 0)  # evaluate_sail's defaults
        assert set(rows) == {"stand-still", "crf", "crf+paper-viterbi", "crf+constrained", "crf+grounded"}
        assert rows["crf+constrained"]["accuracy"] > rows["stand-still"]["accuracy"]
        best = rows["crf+constrained"]
        assert set(best["per_map"]) == {"grid", "jelly", "l"}
        assert best["accuracy"] == pytest.approx(sum(best["per_map"].values()) / 3, abs=0.01)
        assert best["accuracy"] > published
        assert best["accuracy"] >= rows["crf"]["accuracy"]
        # grounding the actions in what the follower sees beats the count labels' exact decoder
        assert rows["crf+grounded"]["accuracy"] > best["accuracy"]
