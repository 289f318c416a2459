"""SDCs: grouping rule on hand-made cases, training tags, scores, to_sdcs, the Stata loader and the tagger."""

import json

import pytest
from conftest import shared_data

from routekit.segment.labels import Chunk
from routekit.segment.plumbing.errors import DataDirError
from routekit.segment.sdc import (
    RuleSdcExtractor,
    Sdc,
    Span,
    group_fields,
    score_sdcs,
    sdc_tags,
    spans_from_tags,
    to_sdcs,
)
from routekit.segment.stata import load_stata_floor


def sp(tokens, a, b):
    return Span(a, b, " ".join(tokens[a:b]))


T = "you go out the doors toward the elevators then turn left and walk down the hall past the kitchen".split()


def test_grouping_shares_a_verb_across_spatial_relations():
    fields = [
        ("figure", sp(T, 0, 1)),
        ("verb", sp(T, 1, 2)),
        ("spatial_relation", sp(T, 2, 3)),
        ("landmark", sp(T, 3, 5)),
        ("spatial_relation", sp(T, 5, 6)),
        ("landmark", sp(T, 6, 8)),
    ]
    a, b = group_fields(fields)
    assert (a.figure.text, a.verb.text, a.spatial_relation.text, a.landmark.text) == ("you", "go", "out", "the doors")
    assert (b.figure.text, b.verb.text, b.spatial_relation.text, b.landmark.text) == (
        "you",
        "go",
        "toward",
        "the elevators",
    )
    assert a.verb is b.verb  # one verb, two SDCs


def test_grouping_new_verb_new_sdc_and_lone_verbs():
    fields = [
        ("verb", sp(T, 9, 11)),
        ("verb", sp(T, 12, 13)),
        ("spatial_relation", sp(T, 13, 14)),
        ("landmark", sp(T, 14, 16)),
        ("spatial_relation", sp(T, 16, 17)),
        ("landmark", sp(T, 17, 19)),
    ]
    sdcs = group_fields(fields)
    assert [str(s) for s in sdcs] == [
        "SDC(verb='turn left')",
        "SDC(verb='walk', spatial_relation='down', landmark='the hall')",
        "SDC(verb='walk', spatial_relation='past', landmark='the kitchen')",
    ]


def test_grouping_figure_joins_verb_and_landmarks_split():
    t = "you come to the lobby the stairs".split()
    (a, b) = group_fields(
        [
            ("figure", sp(t, 0, 1)),
            ("verb", sp(t, 1, 2)),
            ("spatial_relation", sp(t, 2, 3)),
            ("landmark", sp(t, 3, 5)),
            ("landmark", sp(t, 5, 7)),
        ]
    )
    assert a.figure.text == "you" and a.verb.text == "come" and a.landmark.text == "the lobby"
    assert b == Sdc(landmark=sp(t, 5, 7))
    with pytest.raises(ValueError):
        group_fields([("subject", sp(t, 0, 1))])


def test_training_tags_take_the_innermost_field():
    t = "going until you come to an intersection".split()
    outer = Sdc(verb=sp(t, 0, 1), spatial_relation=sp(t, 1, 2), landmark=sp(t, 2, 7))
    inner = Sdc(figure=sp(t, 2, 3), verb=sp(t, 3, 4), spatial_relation=sp(t, 4, 5), landmark=sp(t, 5, 7))
    tags = sdc_tags(len(t), [outer, inner])
    assert tags == ["B-V", "B-SR", "B-F", "B-V", "B-SR", "B-L", "I-L"]
    assert [f for f, _ in spans_from_tags(t, tags)] == [
        "verb",
        "spatial_relation",
        "figure",
        "verb",
        "spatial_relation",
        "landmark",
    ]


def test_scores_strict_lenient_and_per_field():
    t = "walk through the door".split()
    gold = [[Sdc(verb=sp(t, 0, 1), spatial_relation=sp(t, 1, 2), landmark=sp(t, 2, 4))]]
    exact = score_sdcs(gold, gold)
    assert exact["sdc"]["f1"] == 100.0 and exact["lenient"]["f1"] == 100.0
    shorter = [[Sdc(verb=sp(t, 0, 1), spatial_relation=sp(t, 1, 2), landmark=sp(t, 3, 4))]]
    s = score_sdcs(gold, shorter)
    assert s["sdc"]["f1"] == 0.0 and s["lenient"]["f1"] == 100.0  # landmark overlaps but differs
    assert s["fields"] == {"figure": 0.0, "verb": 100.0, "spatial_relation": 100.0, "landmark": 0.0}
    missing = [[Sdc(verb=sp(t, 0, 1), landmark=sp(t, 2, 4))]]
    assert score_sdcs(gold, missing)["lenient"]["f1"] == 0.0  # an empty field never matches a filled one
    two = [[gold[0][0], Sdc(verb=sp(t, 0, 1))]]
    assert score_sdcs(gold, two)["sdc"] == {"precision": 50.0, "recall": 100.0, "f1": 66.67}


def test_to_sdcs_fills_fields_from_the_action_label():
    t = "second door on the right".split()
    (s,) = to_sdcs(t, [Chunk(0, 5, "EDR2")])
    assert s.verb.text == "enter" and s.verb.start is None
    assert s.landmark.text == "second door" and (s.landmark.start, s.landmark.end) == (0, 2)
    t = "take the first right".split()
    (s,) = to_sdcs(t, [Chunk(0, 4, "GHR1")])
    assert s.verb.text == "take" and s.landmark.text == "first hallway" and s.landmark.start is None
    t = "enter it".split()
    (s,) = to_sdcs(t, [Chunk(0, 2, "EDSZ")])
    assert s.verb.text == "enter" and s.spatial_relation.text == "straight ahead" and s.landmark.text == "last door"
    # several SDCs in one chunk: only the last completes the action
    t = "walk past the kitchen and enter the second door on the left".split()
    sdcs = to_sdcs(t, [Chunk(0, len(t), "EDL2")])
    assert sdcs[0].landmark.text == "the kitchen" and sdcs[-1].landmark.text == "the second door"


def test_to_sdcs_keeps_the_labels_side_and_ordinal():
    # "on the right": the rule extractor reads "the right" as the landmark, which the door words replace; the side
    # must survive in the relation, or a policy reading the SDC cannot tell EDR2 from EDL2
    t = "second door on the right".split()
    (s,) = to_sdcs(t, [Chunk(0, 5, "EDR2")])
    assert s.spatial_relation.text.split() == ["on", "right"] and s.spatial_relation.start is None
    (s,) = to_sdcs(t, [Chunk(0, 5, "EDL2")])
    assert "left" in s.spatial_relation.text.split()
    # a written side is not doubled; the label's ordinal fills a landmark without one, Z reads "last"
    (s,) = to_sdcs("turn right into the hall".split(), [Chunk(0, 5, "GHR1")])
    assert s.verb.text == "turn right" and s.spatial_relation.text == "into"
    assert s.landmark.text == "the first hall"
    (s,) = to_sdcs("go into that one".split(), [Chunk(0, 4, "EDL3")])
    assert s.landmark.text == "third that one"
    # the landmark the door words replace ("the end") does not count: the label's ordinal is added
    (s,) = to_sdcs("the door at the end".split(), [Chunk(0, 5, "EDSZ")])
    assert s.landmark.text == "the last door"


def test_rule_extractor():
    t = "walk straight through the door near the elevators".split()
    (s,) = group_fields(spans_from_tags(t, RuleSdcExtractor().predict_one(t)))[:1]
    assert s.verb.text == "walk straight" and s.spatial_relation.text == "through"


def make_floor(root, directions, annotations):
    """A Stata-style floor directory written by hand: 2 subjects x 2 routes."""
    (root / "map").mkdir(parents=True)
    for f in ("occupancy.cmf.gz", "objects.tag", "regions.tag"):
        (root / "map" / f).write_bytes(b"")
    import csv

    with open(root / "directions.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["Timestamp", "Which Subject?", "Which Floor?", "R1 to R2", "R3 to R4"])
        for subject, texts in directions:
            w.writerow(["t", subject, "Test Floor", *texts])
    ann = root / "annotations" / "ann"
    ann.mkdir(parents=True)
    for row, xml in annotations.items():
        (ann / f"subject_row_{row:02d}.xml").write_text(xml)
    return root


def sdc_xml(*instructions):
    def a(v=(0, 0), sr=(0, 0), l=(0, 0), f=(0, 0)):
        return (
            f'<annotation><verb start="{v[0]}" end="{v[1]}"/><spatialRelation start="{sr[0]}" end="{sr[1]}"/>'
            f'<landmark start="{l[0]}" end="{l[1]}"/><figure start="{f[0]}" end="{f[1]}"/></annotation>'
        )

    return (
        "<session>"
        + "".join("<instruction>" + "".join(a(**x) for x in ins) + "</instruction>" for ins in instructions)
        + "</session>"
    )


def test_loader_on_a_hand_made_floor(tmp_path):
    text = "Walk through the doors."
    floor = make_floor(
        tmp_path / "f",
        [("Subject 01", [text, "Turn left."]), ("Subject 02", ["Go.", "Stop."])],
        {
            0: sdc_xml([{"v": (0, 4), "sr": (5, 12), "l": (13, 22)}], [{"v": (0, 9)}]),
            1: sdc_xml([{"v": (0, 2)}], [{"v": (1, 4)}]),
        },
    )
    fl = load_stata_floor(floor)
    assert len(fl.directions) == 4 and fl.floor == "Test Floor"
    d = fl.directions[0]
    assert (d.subject, d.start_region, d.goal_region) == ("Subject 01", "R1", "R2")
    (s,) = fl.annotations["ann"][0]
    assert (s.verb.text, s.spatial_relation.text, s.landmark.text) == ("Walk", "through", "the doors")
    assert fl.snapped["ann"] == 1  # "top" of "Stop." starts inside a token: snapped to "Stop"
    assert fl.annotations["ann"][3][0].verb.text == "Stop"


def test_loader_errors(tmp_path):
    with pytest.raises(DataDirError, match="map/regions.tag is missing"):
        root = make_floor(tmp_path / "a", [("S", ["x", "y"])], {})
        (root / "map" / "regions.tag").unlink()
        load_stata_floor(root)
    root = make_floor(tmp_path / "b", [("S", ["short", "y"])], {0: sdc_xml([{"v": (0, 40)}], [])})
    with pytest.raises(DataDirError, match=r"subject_row_00\.xml: instruction\[0\]/annotation\[0\]: verb span 0-40"):
        load_stata_floor(root)
    root = make_floor(tmp_path / "c", [("S", ["x", "y"])], {0: "<session><instruction>"})
    with pytest.raises(DataDirError, match="bad XML"):
        load_stata_floor(root)
    with pytest.raises(DataDirError, match="no such floor directory"):
        load_stata_floor(tmp_path / "nowhere")


@pytest.fixture(scope="module")
def stata():
    return load_stata_floor(shared_data("stata8"))


def test_stata8_loads(stata):
    assert len(stata.directions) == 150 and {"stefie10", "dlaude", "crf_chunker"} <= set(stata.annotations)
    assert {len(stata.annotated_by(a)) for a in ("stefie10", "dlaude", "crf_chunker")} == {150}
    assert stata.directions[0].start_region == "R17" and stata.directions[0].goal_region == "R5"
    assert sum(len(v) for v in stata.annotations["stefie10"].values()) == 1533
    assert stata.snapped["stefie10"] <= 5 and stata.spans["stefie10"] > 3000


def test_sdc_eval_beats_the_peer_and_nears_agreement(capsys):
    from routekit.segment.plumbing.cli import main

    folder = shared_data("stata8")
    assert main(["sdc", "eval", "--data", str(folder), "--jobs", "2", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r) >= {"sdc", "lenient", "fields", "peer", "inter_annotator"}
    assert r["sdc"]["f1"] > r["peer"]["sdc"]["f1"]
    for f in ("verb", "spatial_relation", "landmark", "figure"):
        assert r["fields"][f] >= r["inter_annotator"]["fields"][f] - 5, f
    assert r["rule_baseline"]["sdc"]["f1"] < r["sdc"]["f1"]


def test_model_trained_on_one_floor_scores_another(tmp_path, capsys):
    from conftest import stata_floor_of_rows

    from routekit.segment.plumbing.cli import main

    folder = shared_data("stata8")
    # train on twelve subjects, score the other three: no direction, and no writer, on both sides
    train = stata_floor_of_rows(folder, tmp_path / "train", range(3, 15))
    other = stata_floor_of_rows(folder, tmp_path / "other", range(3))
    train_subjects = {d.subject for d in load_stata_floor(train).directions}
    other_floor = load_stata_floor(other)
    assert len(train_subjects) == 12 and not train_subjects & {d.subject for d in other_floor.directions}
    model = tmp_path / "sdc.crf"
    assert main(["sdc", "train", "--data", str(train), "-o", str(model)]) == 0
    assert main(["sdc", "eval", "--data", str(other), "--model", str(model), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["directions"] == 30 and r["protocol"] == "saved model"
    assert "peer" not in r and "inter_annotator" not in r
    # the held-out subjects score well above the rule extractor on the same directions
    assert r["sdc"]["f1"] > r["rule_baseline"]["sdc"]["f1"] + 10
    assert main(["sdc", "extract", "--model", str(model), "--json", "walk through the doors"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sdcs"][0]["verb"]["text"] == "walk"
