"""SAIL's grounded actions, their gold readings, the in-fold lexicon and the re-ranker, on hand-made maps.

The map is written as SAIL XML at test time (SAIL's y grows downward; heading 90 = x+, 180 = y+, 0 = y-)::

    (0,0) -blue/fish- (1,0) -blue/fish- (2,0 chair) -wood/tower- (3,0)
                        |                                          |
                  grass/butterfly                             brick/fish
                        |                                          |
                    (1,1 easel)                                (3,1 lamp)
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from routekit.backend import sail_eval
from routekit.backend.sail import load_sail_map, sail_pose, sail_triple
from routekit.backend.sail_eval import SailItem, _candidates, _follow_grounded, evaluate_sail
from routekit.backend.sail_grounded import FEATURES, GroundedReranker, grounding_features
from routekit.backend.sail_lexicon import Lexicon, learn_lexicon, name_match
from routekit.backend.sail_perception import derive_grounded, go_grounded, view
from routekit.segment.crf import CrfChunker
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ParameterError, UnknownLabelError

NODES = {(0, 0): "", (1, 0): "", (2, 0): "chair", (3, 0): "", (1, 1): "easel", (3, 1): "lamp"}
EDGES = [
    ((0, 0), (1, 0), "blue", "fish"),
    ((1, 0), (2, 0), "blue", "fish"),
    ((2, 0), (3, 0), "wood", "tower"),
    ((1, 0), (1, 1), "grass", "butterfly"),
    ((3, 0), (3, 1), "brick", "fish"),
]


def map_xml(name: str) -> str:
    nodes = "".join(f'<node x="{x}" y="{y}" item="{item}"></node>' for (x, y), item in NODES.items())
    edges = "".join(
        f'<edge node1="{a[0]},{a[1]}" node2="{b[0]},{b[1]}" wall="{w}" floor="{f}"></edge>' for a, b, f, w in EDGES
    )
    return f'<?xml version="1.0"?>\n<map name="{name}"><nodes>{nodes}</nodes><edges>{edges}</edges></map>'


@pytest.fixture
def floor(tmp_path):
    path = tmp_path / "map-grid.xml"
    path.write_text(map_xml("Grid"))
    return load_sail_map(path)


def at(floor, label, x, y, h):
    end = go_grounded(label, sail_pose(x, y, h), floor)
    return None if end is None else sail_triple(end)


def test_view_is_the_hall_ahead_and_what_is_down_it(floor):
    assert view(floor, sail_pose(0, 0, 90)) == {"blue", "fish", "chair"}  # the chair is two places down the hall
    assert view(floor, sail_pose(1, 0, 180)) == {"grass", "butterfly", "easel"}
    assert view(floor, sail_pose(0, 0, 0)) == frozenset()  # facing a wall on an empty place


def test_move_to_the_first_place_with_an_object(floor):
    assert at(floor, "FO:chair", 0, 0, 90) == (2, 0, 90)
    assert at(floor, "FO:lamp", 0, 0, 90) is None  # the lamp is round the corner, not down this hall
    assert at(floor, "FO:easel", 1, 0, 180) == (1, 1, 180)


def test_move_until_a_floor_meets(floor):
    assert at(floor, "FU:grass", 0, 0, 90) == (1, 0, 90)  # the grass hall branches off at 1,0
    assert at(floor, "FU:brick", 0, 0, 90) == (3, 0, 90)
    assert at(floor, "FU:gravel", 0, 0, 90) is None


def test_move_along_a_floor_while_it_lasts(floor):
    assert at(floor, "FA:blue", 0, 0, 90) == (2, 0, 90)  # the hall after 2,0 is wood
    assert at(floor, "FA:wood", 0, 0, 90) is None  # the hall ahead is not wood: no step
    assert at(floor, "FA:wood", 2, 0, 90) == (3, 0, 90)


def test_move_to_the_next_intersection(floor):
    assert at(floor, "FI", 0, 0, 90) == (1, 0, 90)  # three halls meet at 1,0
    assert at(floor, "FI", 2, 0, 90) is None  # nothing ahead meets three halls


def test_turn_to_face_an_object_or_a_floor(floor):
    assert at(floor, "TO:easel", 1, 0, 90) == (1, 0, 180)  # a right turn faces the easel's hall
    assert at(floor, "TF:grass", 1, 0, 90) == (1, 0, 180)
    assert at(floor, "TF:blue", 1, 0, 90) == (1, 0, 270)  # left is a wall, right is grass: around
    assert at(floor, "TO:lamp", 1, 0, 90) is None
    assert at(floor, "TL", 1, 0, 90) == (1, 0, 0)  # count labels still go through sail.go
    with pytest.raises(UnknownLabelError):
        go_grounded("FX:blue", sail_pose(1, 0, 90), floor)


def test_gold_readings_are_every_grounded_action_making_the_same_move(floor):
    # two steps from 0,0 east end at the chair, at the end of the blue floor, where the wood floor meets
    assert derive_grounded(floor, [(0, 0, 90), (1, 0, 90), (2, 0, 90)]) == [("F2", ("FO:chair", "FU:wood", "FA:blue"))]
    # a right turn at 1,0 faces the easel's grass hall
    assert derive_grounded(floor, [(1, 0, -1), (1, 0, 90), (1, 0, 180)]) == [("TR", ("TO:easel", "TF:grass"))]
    # a left turn at 1,0 faces a wall: no grounded reading
    assert derive_grounded(floor, [(1, 0, 90), (1, 0, 0)]) == [("TL", ())]
    # turn then walk: each count label is read on its own, from the pose the previous one reached
    turn_back_and_walk = [(1, 1, 0), (1, 1, 90), (1, 1, 0), (1, 0, 0)]
    assert derive_grounded(floor, turn_back_and_walk) == [("F1", ("FU:blue", "FA:grass", "FI"))]
    assert derive_grounded(floor, [(1, 0, -1)]) == []


def write_data(tmp_path, singles, paragraphs=()):
    (tmp_path / "maps").mkdir()
    for m in ("grid", "jelly", "l"):
        (tmp_path / "maps" / f"map-{m}.xml").write_text(map_xml(m.capitalize()))

    def xml(rows, paragraph):
        out = ['<?xml version="1.0"?>\n<examples>']
        for m, ident, text, path in rows:
            extra = f' start="({path[0][0]}, {path[0][1]})" end="({path[-1][0]}, {path[-1][1]})"' if paragraph else ""
            out.append(
                f'<example id="{ident}" map="{m}"{extra}><instruction filename="x.txt">{text}</instruction>'
                f"<path>{path}</path></example>"
            )
        return "\n".join(out + ["</examples>"])

    (tmp_path / "SingleSentence.xml").write_text(xml(singles, False))
    (tmp_path / "Paragraph.xml").write_text(xml(paragraphs, True))
    return tmp_path


def test_labels_json_reports_grounded_coverage_and_ambiguity(tmp_path, capsys):
    singles = [
        ("Grid", "1-1", "walk to the chair", [(0, 0, 90), (1, 0, 90), (2, 0, 90)]),  # F2: 3 readings
        ("Grid", "1-2", "go one", [(2, 0, 90), (3, 0, 90)]),  # F1: FU:brick, FA:wood
        ("Grid", "2-1", "turn left", [(1, 0, 90), (1, 0, 0)]),
    ]  # TL: none
    data = write_data(tmp_path, singles, [("Grid", "1", "walk", [(0, 0, 90), (1, 0, 90)])])
    assert main(["sail", "labels", "--data", str(data), "--json"]) == 0
    grounded = json.loads(capsys.readouterr().out)["grounded"]["single"]
    assert grounded["labels"] == 3 and grounded["with_a_grounded_reading"] == 2
    assert grounded["forward_labels"] == 2 and grounded["forward_with_a_grounded_reading"] == 2
    assert grounded["ambiguity_readings_per_explained_label"] == 2.5  # (3 + 2) / 2
    assert grounded["examples_every_label_grounded"] == 2


def test_lexicon_learns_words_from_sentences_and_paths(floor):
    walks = [SimpleNamespace(map="m", tokens=("to", "the", "seat"), path=((0, 0, 90), (1, 0, 90), (2, 0, 90)))] * 3
    others = [SimpleNamespace(map="m", tokens=("turn", "the"), path=((0, 0, 0), (0, 0, 180)))] * 3
    lexicon = learn_lexicon(walks + others, {"m": floor})
    assert lexicon.names["seat"] in {"chair", "blue", "fish", "wood", "tower"}  # what the walk's path sees
    assert "the" not in lexicon.names and "turn" not in lexicon.names  # no lift
    assert lexicon.landmarks(["SEAT", "zzz", "seat"]) == (lexicon.names["seat"],)


def test_lexicon_names_landmarks_by_their_forms_and_learns_content_words_only(floor):
    # "three" (a stop word), "7" and "chairs" come with walks down the brick hall to the lamp, never near the chair
    down_brick = ((3, 0, 180), (3, 1, 180))  # sees brick, fish and the lamp: equal lift, so the first, brick
    walks = [SimpleNamespace(map="m", tokens=("three", "7", "chairs", "pink"), path=down_brick)] * 3
    others = [SimpleNamespace(map="m", tokens=("turn",), path=((0, 0, 0), (0, 0, 180)))] * 3
    old = learn_lexicon(walks + others, {"m": floor}, rule="learned").names
    assert old["three"] == old["7"] == old["chairs"] == "brick"  # the lift rule takes whatever the paths pass
    new = learn_lexicon(walks + others, {"m": floor}).names
    assert "three" not in new and "7" not in new  # a stop word and a numeral name nothing
    assert new["chairs"] == "chair"  # the name layer: "chairs" is a form of the map's "chair", over the lift
    assert new["pink"] == "brick"  # a content word is still learned by lift
    assert learn_lexicon(walks + others, {"m": floor}, rule="names").names == {"chairs": "chair"}
    assert learn_lexicon(walks + others, {"m": floor}, rule="content").names == {"chairs": "brick", "pink": "brick"}
    with pytest.raises(ValueError, match="lexicon rule"):
        learn_lexicon(walks, {"m": floor}, rule="wordnet")


def test_name_forms_need_three_letters_left():
    values = {"wood", "fish", "chair", "brick"}
    assert [name_match(w, values) for w in ("Wooden", "fishy", "chairs", "bricked", "woods")] == [
        "wood",
        "fish",
        "chair",
        "brick",
        "wood",
    ]
    assert name_match("ish", {"i"}) is None and name_match("woody", {"w"}) is None
    assert name_match("zzzz", values) is None


class Arrays:
    """CRF arrays stand-in: ``state_scores`` returns the scores it is given."""

    labels = ("O", "B-F1", "I-F1", "B-F2", "I-F2", "B-TR", "I-TR")
    transitions = np.zeros((7, 7))

    @staticmethod
    def state_scores(feats):
        return np.asarray(feats, dtype=float)


def test_unseen_word_falls_back_to_the_crfs_choice(floor):
    # the CRF prefers F1 for "walk to the zzzz"; F2 would reach the chair
    tokens = ("walk", "to", "the", "zzzz")
    state = np.full((4, 7), -5.0)
    state[0, 1], state[1:, 2] = 2.0, 1.0
    state[0, 3], state[1:, 4] = 1.5, 1.0
    start = sail_pose(0, 0, 90)
    table = sail_eval.PoseTable(lambda a, p: sail_eval.go(a, p, floor), ("F1", "F2", "TR"))
    eager = GroundedReranker()
    eager.coef_ = np.ones(len(FEATURES)) * 50.0  # grounding weighs far more than the CRF
    eager.coef_[0] = 1.0
    item = SailItem("1-1", "grid", " ".join(tokens), ((0, 0, 90), (2, 0, 90)), (tokens,))
    # "zzzz" is not in the lexicon: every grounding feature of every candidate is zero, the CRF decides
    labels, end, _ = _follow_grounded(item, [state], Arrays, floor, table, [start], Lexicon({"chair": "chair"}), eager)
    assert labels == ["F1"] and sail_triple(end) == (1, 0, 90)
    # the same sentence with a word the lexicon knows: the grounded reading wins
    cands = _candidates(tokens, state, Arrays, floor, table, start, Lexicon({"zzzz": "chair"}))
    assert {c[0][0] for c in cands} == {"B-F1", "B-F2"} and all(c[2][0] != 0 for c in cands)
    labels, end, _ = _follow_grounded(item, [state], Arrays, floor, table, [start], Lexicon({"zzzz": "chair"}), eager)
    assert labels == ["F2"] and sail_triple(end) == (2, 0, 90)


def test_start_heading_from_the_text(floor):
    tokens = ("face", "the", "easel")
    lexicon = Lexicon({"easel": "easel"})
    x = {h: grounding_features(tokens, ("O",) * 3, 0.0, sail_pose(1, 0, h), floor, lexicon) for h in (0, 90, 180, 270)}
    start_view = FEATURES.index("start_view")
    assert [x[h][start_view] for h in (0, 90, 180, 270)] == [0, 0, 1, 0]
    # "back to the wall": at 1,0 only the north side (0) is a wall, so only facing south (180) puts it behind
    back = FEATURES.index("back_word_wall_behind")
    b = {
        h: grounding_features(("back", "to", "wall"), ("O",) * 3, 0.0, sail_pose(1, 0, h), floor, lexicon)[back]
        for h in (0, 90, 180, 270)
    }
    assert b == {0: 0, 90: 0, 180: 1, 270: 0}
    # "the wall on your left": at 1,0 facing west (270) the north wall is on the right, facing east (90) on the left
    side = FEATURES.index("side_word_wall_on_that_side")
    left = {
        h: grounding_features(("wall", "on", "left"), ("O",) * 3, 0.0, sail_pose(1, 0, h), floor, lexicon)[side]
        for h in (0, 90, 180, 270)
    }
    assert left == {0: 0, 90: 1, 180: 0, 270: 0}
    reranker = GroundedReranker()
    reranker.coef_ = np.eye(len(FEATURES))[start_view] + np.eye(len(FEATURES))[0]
    item = SailItem("1-1", "grid", "face the easel", ((1, 0, -1), (1, 0, 180)), (tokens,))
    state = np.zeros((3, 7))
    state[:, 0] = 1.0  # the CRF says: no action
    table = sail_eval.PoseTable(lambda a, p: sail_eval.go(a, p, floor), ("F1", "F2", "TR"))
    starts = [sail_pose(1, 0, h) for h in (0, 90, 180, 270)]
    labels, end, _ = _follow_grounded(item, [state], Arrays, floor, table, starts, lexicon, reranker)
    assert labels == [] and end == sail_pose(1, 0, 180)


def leak_data(tmp_path):
    """Three maps, four sentences each, every text naming its map (so a front end can tell what it was fit on);
    two paragraphs per map that run those sentences."""
    singles = [
        (m, f"{b + i}-1", f"on {m} walk to the chair {i}", [(0, 0, 90), (1, 0, 90), (2, 0, 90)])
        for m, b in (("Grid", 10), ("Jelly", 20), ("L", 30))
        for i in range(3)
    ]
    singles += [
        (m, f"{b + 5}-1", f"on {m} turn right", [(1, 0, -1), (1, 0, 90), (1, 0, 180)])
        for m, b in (("Grid", 10), ("Jelly", 20), ("L", 30))
    ]
    paragraphs = [
        (m, f"{b + i}", f"on {m} walk to the chair {i}", [(0, 0, -1), (0, 0, 90), (1, 0, 90), (2, 0, 90)])
        for m, b in (("Grid", 10), ("Jelly", 20), ("L", 30))
        for i in range(2)
    ]
    return write_data(tmp_path, singles, paragraphs)


class RecordingCrf(CrfChunker):
    """The real CRF, logging the maps named by every text it is fit on."""

    log: list = []

    def fit(self, X, y, **kw):
        RecordingCrf.log.append({w.lower() for x in X for w in x} & {"grid", "jelly", "l"})
        return super().fit(X, y, **kw)


def test_no_test_map_sentence_or_path_reaches_the_lexicon_or_the_reranker(tmp_path, monkeypatch):
    data = leak_data(tmp_path)
    fold_of_call, lexicon_maps, rules, seeds = [], [], [], []
    real_learn, real_train = sail_eval.learn_lexicon, sail_eval._grounded_training

    def learn(train, maps, **kw):
        lexicon_maps.append({e.map for e in train})
        rules.append(kw.get("rule"))
        return real_learn(train, maps, **kw)

    def train_reranker(train, maps, front_end, start_heading, lexicon_rule, seed, design, cross=None, halves=None):
        fold = ({"grid", "jelly", "l"} - {e.map for e in train}).pop()
        fold_of_call.append(fold)
        seeds.append(seed)
        for v, decoded in (cross or {}).items():  # what the outer re-ranker trains on
            assert {e.map for e in decoded.sentences} == {v} and fold not in {m for m, _ in decoded.fit_ids}
        return real_train(train, maps, front_end, start_heading, lexicon_rule, seed, design, cross, halves)

    monkeypatch.setattr(sail_eval, "learn_lexicon", learn)
    monkeypatch.setattr(sail_eval, "_grounded_training", train_reranker)
    RecordingCrf.log = []
    result = evaluate_sail(data, "both", design="fixed", front_end=RecordingCrf, progress=False, jobs=1)
    assert "crf+grounded" in {r["front_end"] for r in result["single"]["rows"]}
    assert fold_of_call == ["grid", "jelly", "l"] and lexicon_maps == [{"jelly", "l"}, {"grid", "l"}, {"grid", "jelly"}]
    # every CRF: the three folds' (two maps each) and the three cross-fitting ones (one map each), no other
    assert sorted(map(sorted, RecordingCrf.log)) == sorted(
        [["jelly", "l"], ["grid", "l"], ["grid", "jelly"], ["grid"], ["jelly"], ["l"]]
    )
    assert rules == ["names+content"] * 3 and result["single"]["lexicon"] == "names+content"
    assert seeds == [0] * 3 and result["single"]["seed"] == 0
    rules.clear()
    seeds.clear()
    assert (
        evaluate_sail(data, "single", design="fixed", lexicon="learned", seed=3, progress=False, jobs=1)["lexicon"]
        == "learned"
    )
    assert rules == ["learned"] * 3  # the rule asked for is the one each fold learns with
    assert seeds == [3] * 3  # and the re-ranker's seed
    with pytest.raises(ParameterError, match="lexicon must be one of"):
        evaluate_sail(data, "single", design="fixed", lexicon="wordnet", progress=False)
    with pytest.raises(ParameterError, match="chosen inside each fold"):
        evaluate_sail(data, "single", lexicon="names", progress=False)


def test_inner_selection_never_sees_the_held_out_map(tmp_path, monkeypatch):
    """A recording stand-in around every piece of the inner selection: the fold's test map reaches none of it, and
    inside the fold each inner validation map reaches neither its lexicon nor its re-ranker's training."""
    data = leak_data(tmp_path)
    state = {"fold": None}
    lexicon_of, groups_log, inner_lexicons = {}, [], []
    real = {name: getattr(sail_eval, name) for name in ("_inner_selection", "learn_lexicon", "_groups")}

    def inner(train, floor_of, front_end, start_heading, cross, seed, halves=None):
        fold = ({"grid", "jelly", "l"} - {e.map for e in train}).pop()
        state["fold"] = fold
        decodings = list(cross.values()) + [d for ds in (halves or {}).values() for d in ds]
        assert decodings and set(halves) == {"grid", "jelly", "l"} - {fold}
        for d in decodings:  # neither the sentences decoded nor those the decoding CRF learned from
            assert fold not in {e.map for e in d.sentences} | {m for m, _ in d.fit_ids}
            assert not {(e.map, e.id) for e in d.sentences} & d.fit_ids
        try:
            return real["_inner_selection"](train, floor_of, front_end, start_heading, cross, seed, halves)
        finally:
            state["fold"] = None

    def learn(train, maps, **kw):
        lexicon = real["learn_lexicon"](train, maps, **kw)
        if state["fold"] is not None:
            maps_seen = {e.map for e in train}
            assert state["fold"] not in maps_seen
            lexicon_of[id(lexicon)] = maps_seen
            inner_lexicons.append(maps_seen)
        return lexicon

    def groups(decoded, floor_of, lexicon):
        if state["fold"] is not None:
            groups_log.append(({e.map for e in decoded.sentences}, lexicon_of[id(lexicon)], decoded.fit_ids))
        return real["_groups"](decoded, floor_of, lexicon)

    monkeypatch.setattr(sail_eval, "_inner_selection", inner)
    monkeypatch.setattr(sail_eval, "learn_lexicon", learn)
    monkeypatch.setattr(sail_eval, "_groups", groups)
    RecordingCrf.log = []
    result = evaluate_sail(data, "single", front_end=RecordingCrf, progress=False, jobs=1)
    n = len(sail_eval.INNER_LEXICONS)
    assert len(inner_lexicons) == 3 * 2 * n and all(len(m) == 1 for m in inner_lexicons)  # one training map each
    validations = [(maps, lex) for maps, lex, _ in groups_log if not maps <= lex]
    trainings = [(maps, lex, fit) for maps, lex, fit in groups_log if maps <= lex]
    assert len(validations) == 3 * 2 * n
    assert all(not maps & lex for maps, lex in validations)  # validated on a map its lexicon never saw
    assert all({m for m, _ in fit} == maps for maps, _, fit in trainings)  # cross-fitted within that one map
    # the CRFs: three folds, three maps, and each map's two halves
    assert sorted(map(sorted, RecordingCrf.log)) == sorted(
        [["jelly", "l"], ["grid", "l"], ["grid", "jelly"]] + [[m] for m in ("grid", "jelly", "l")] * 3
    )
    record = result["inner_selection"]
    assert set(record) == {"grid", "jelly", "l"}
    for fold, r in record.items():
        assert [f["validate"] for f in r["inner_folds"]] == sorted({"grid", "jelly", "l"} - {fold})
        assert (
            r["candidates"]
            == len(r["inner_accuracy"])
            == n * len(sail_eval.INNER_DROPPED) * len(sail_eval.INNER_EPOCHS)
        )
        assert r["chosen_inner_accuracy"] == max(r["inner_accuracy"].values())


def test_staged_folds_equal_each_fold_run_on_its_own(tmp_path):
    """The shared stages (each map's CRF and halves trained once for the folds that use them) change nothing."""
    data = leak_data(tmp_path)
    staged = evaluate_sail(data, "both", progress=False, jobs=1)
    maps = sail_eval.load_sail_maps(data)
    sentences = sail_eval.read_sail_examples(data / "SingleSentence.xml", maps)
    paragraphs, _ = sail_eval.data_segmentation(sail_eval.read_sail_examples(data / "Paragraph.xml", maps), sentences)
    items = {"single": sail_eval.single_items(sentences), "paragraph": paragraphs}
    for fold in ("grid", "jelly", "l"):
        own = sail_eval._run_fold(
            fold,
            [e for e in sentences if e.map != fold and e.tags],
            {t: [i for i in its if i.map == fold] for t, its in items.items()},
            maps[fold],
            CrfChunker,
            "unknown",
            "grounded",
            maps,
        )
        assert own["inner_selection"] == staged["single"]["inner_selection"][fold]
        for task in ("single", "paragraph"):
            mine = [r for r in staged[task]["predictions"] if r["map"] == fold]
            theirs = [r for rows in own["results"][task].values() for r in rows]
            assert [dict(r, task=task) for r in theirs] == mine


def test_counts_keeps_the_count_rows_only(tmp_path):
    singles = [
        (m, f"{b}-1", f"on {m} walk to the chair", [(0, 0, 90), (1, 0, 90), (2, 0, 90)])
        for m, b in (("Grid", 10), ("Jelly", 20), ("L", 30))
    ]
    data = write_data(tmp_path, singles)
    counts = evaluate_sail(data, "single", actions="counts", progress=False)
    assert [r["front_end"] for r in counts["rows"]] == ["stand-still", "crf", "crf+paper-viterbi", "crf+constrained"]
    assert "grounding_by_test_map" not in counts


def crf_only():
    reranker = GroundedReranker()
    reranker.coef_ = np.eye(len(FEATURES))[0]
    return reranker


def forced(n, begin, inside):
    """CRF state scores that make one chunk ``begin`` + ``inside`` over ``n`` tokens far better than anything else."""
    state = np.full((n, 7), -5.0)
    state[0, begin], state[1:, inside] = 3.0, 3.0
    return state


def test_beam_recovers_a_start_heading_that_only_a_later_sentence_decides(floor):
    # "look around" (no action) scores the same from every heading at 1,0: alone, the first start (0) wins it;
    # "go forward two" is legal only facing 90 there (2,0 then 3,0), so only the paragraph's total decides
    table = sail_eval.PoseTable(lambda a, p: sail_eval.go(a, p, floor), ("F1", "F2", "TR"))
    starts = [sail_pose(1, 0, h) for h in (0, 90, 180, 270)]
    first, second = ("look", "around"), ("go", "forward", "two")
    s1, s2 = forced(2, 0, 0), forced(3, 3, 4)
    alone = SailItem("1", "grid", "look around", ((1, 0, -1),), (first,))
    _, end, _ = _follow_grounded(alone, [s1], Arrays, floor, table, starts, Lexicon({}), crf_only())
    assert sail_triple(end) == (1, 0, 0)  # greedy on the first sentence: start 0, the wrong heading
    both = SailItem("1", "grid", "look around. go forward two", ((1, 0, -1),), (first, second))
    labels, end, _ = _follow_grounded(both, [s1, s2], Arrays, floor, table, starts, Lexicon({}), crf_only())
    assert labels == ["F2"] and sail_triple(end) == (3, 0, 90)
    # a beam of one pose (greedy) makes the first sentence's heading final: the second needs an invented turn
    monkey_beam = sail_eval.BEAM
    try:
        sail_eval.BEAM = 1
        labels, _, _ = _follow_grounded(both, [s1, s2], Arrays, floor, table, starts, Lexicon({}), crf_only())
    finally:
        sail_eval.BEAM = monkey_beam
    assert labels != ["F2"]


def test_the_paragraph_search_is_exact_over_the_candidates(floor):
    # brute force on random CRF scores and weights: every start, every candidate of sentence 1 from it, every
    # candidate of sentence 2 from its end; the search must find the best total (a narrow beam does not)
    table = sail_eval.PoseTable(lambda a, p: sail_eval.go(a, p, floor), ("F1", "F2", "TR"))
    starts = [sail_pose(1, 0, h) for h in (0, 90, 180, 270)]
    first, second = ("go", "forward", "one"), ("turn", "right", "then", "go")
    lexicon = Lexicon({"one": "chair", "right": "lamp", "go": "blue"})
    rng = np.random.default_rng(3)
    for _ in range(20):
        s1, s2 = rng.normal(size=(3, 7)), rng.normal(size=(4, 7))
        reranker = crf_only()
        reranker.coef_ = rng.normal(size=len(FEATURES))
        best = None
        for start in starts:
            for tags1, end1, x1 in _candidates(first, s1, Arrays, floor, table, start, lexicon):
                for tags2, end2, x2 in _candidates(second, s2, Arrays, floor, table, end1, lexicon):
                    total = float(reranker.score(x1[None])[0] + reranker.score(x2[None])[0])
                    if best is None or total > best[0] + 1e-9:
                        best = (total, sail_eval.chunk_labels(tags1) + sail_eval.chunk_labels(tags2), end2)
        item = SailItem("1", "grid", "go forward one. turn right then go", ((1, 0, -1),), (first, second))
        labels, end, _ = _follow_grounded(item, [s1, s2], Arrays, floor, table, starts, lexicon, reranker)
        assert (labels, end) == (best[1], best[2])
