"""SAIL's published protocol: full-pose success, the data's own paragraph segmentation, start headings, clean folds.

Hand-made SAIL-format data written at test time: three identical 3 x 3 grids (named grid, jelly and l) and, on each,
one paragraph of three sentences, a one-sentence paragraph that starts with an unknown heading, a paragraph with a
gap in its sentence numbers and one with no sentences. Every sentence's text names its map, so no sentence of one
map occurs in another. Front ends are injected: a scripted one (fixed tags per text, no learning), a memorising
one and a recording one.
"""

from __future__ import annotations

from collections import Counter

import pytest
from conftest import shared_data
from rescore import rescore_sail_eval

from routekit.backend.sail import execute_labels, load_sail_maps, read_sail_examples, sail_pose, sail_triple
from routekit.backend.sail_eval import evaluate_sail
from routekit.backend.sail_folds import run_map
from routekit.backend.sail_protocol import data_segmentation, single_items, start_order, start_poses, succeeds
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ParameterError

MAPS = ("grid", "jelly", "l")


def map_xml(name: str) -> str:
    nodes = "".join(
        f'<node x="{x}" y="{y}" item="{"sofa" if (x, y) == (1, 1) else ""}"></node>' for x in range(3) for y in range(3)
    )
    edges = "".join(
        f'<edge node1="{x},{y}" node2="{x + 1},{y}" wall="fish" floor="blue"></edge>'
        for x in range(2)
        for y in range(3)
    )
    edges += "".join(
        f'<edge node1="{x},{y}" node2="{x},{y + 1}" wall="tower" floor="wood"></edge>'
        for x in range(3)
        for y in range(2)
    )
    return f'<?xml version="1.0"?>\n<map name="{name.capitalize()}"><nodes>{nodes}</nodes><edges>{edges}</edges></map>'


def sentences_of(m: str) -> list[tuple[str, str, list]]:
    """(id, text, path) of one map's single sentences; paragraph ids are unique across maps."""
    base = {"grid": 10, "jelly": 20, "l": 30}[m]
    p, q, r = base, base + 1, base + 2
    return [
        (f"{p}-1", f"on {m} go forward two", [(0, 0, -1), (0, 0, 90), (1, 0, 90), (2, 0, 90)]),  # FE
        (f"{p}-2", f"on {m} turn right", [(2, 0, 90), (2, 0, 180)]),  # TR
        (f"{p}-3", f"on {m} walk forward one", [(2, 0, 180), (2, 1, 180)]),  # F1
        (f"{q}-1", f"on {m} face the sofa", [(1, 1, -1), (1, 1, 270)]),  # no action
        (f"{r}-1", f"on {m} move forward one", [(0, 2, 90), (1, 2, 90)]),  # F1; r-2 missing
        (f"{r}-3", f"on {m} turn left", [(1, 2, 90), (1, 2, 0)]),  # TL
    ]


def paragraphs_of(m: str) -> list[tuple[str, str, list]]:
    base = {"grid": 10, "jelly": 20, "l": 30}[m]
    return [
        # no sentence punctuation: spaCy keeps this one sentence, the data has three
        (
            str(base),
            f"on {m} go forward two and turn right and walk forward one",
            [(0, 0, -1), (0, 0, 90), (1, 0, 90), (2, 0, 90), (2, 0, 180), (2, 1, 180)],
        ),
        (str(base + 1), f"on {m} face the sofa", [(1, 1, -1), (1, 1, 270)]),
        (
            str(base + 2),
            f"on {m} move forward one and go on and turn left",
            [(0, 2, -1), (0, 2, 90), (1, 2, 90), (1, 2, 0)],
        ),
        (str(base + 3), f"on {m} you are there", [(2, 2, -1), (2, 2, 0)]),  # no single sentences at all
    ]


def examples_xml(rows, paragraph: bool) -> str:
    out = ['<?xml version="1.0"?>\n<examples>']
    for m, (ident, text, path) in rows:
        extra = f' start="({path[0][0]}, {path[0][1]})" end="({path[-1][0]}, {path[-1][1]})"' if paragraph else ""
        out.append(
            f'<example id="{ident}" map="{m.capitalize()}"{extra}><instruction filename="x.txt">{text}'
            f"</instruction><path>{path}</path></example>"
        )
    return "\n".join(out + ["</examples>"])


@pytest.fixture
def data(tmp_path):
    (tmp_path / "maps").mkdir()
    for m in MAPS:
        (tmp_path / "maps" / f"map-{m}.xml").write_text(map_xml(m))
    (tmp_path / "SingleSentence.xml").write_text(
        examples_xml([(m, s) for m in MAPS for s in sentences_of(m)], paragraph=False)
    )
    (tmp_path / "Paragraph.xml").write_text(
        examples_xml([(m, p) for m in MAPS for p in paragraphs_of(m)], paragraph=True)
    )
    return tmp_path


class Scripted:
    """No learning: fixed tags per sentence text, all O for any other text."""

    name = "scripted"

    def __init__(self, script: dict[str, list[str]]):
        self.script = script

    def fit(self, X, y):
        return self

    def predict(self, X):
        return [self.script.get(" ".join(x), ["O"] * len(x)) for x in X]


class Memoriser:
    """Returns the gold tags of every sequence it was trained on, and all O for anything else."""

    name = "memoriser"

    def fit(self, X, y):
        self.seen_ = {tuple(x): list(t) for x, t in zip(X, y)}
        return self

    def predict(self, X):
        return [self.seen_.get(tuple(x), ["O"] * len(x)) for x in X]


class Recorder(Memoriser):
    """A memoriser that logs what it is trained on and what it is asked to tag."""

    name = "recorder"

    def __init__(self, log: list):
        self.log = log

    def fit(self, X, y):
        self.log.append(("fit", [tuple(x) for x in X]))
        return super().fit(X, y)

    def predict(self, X):
        self.log.append(("predict", [tuple(x) for x in X]))
        return super().predict(X)


def rows_of(result: dict) -> dict:
    return {r["front_end"]: r for r in result["rows"]}


def tags(text: str, *chunks: tuple[str, int]) -> tuple[str, list[str]]:
    """A script entry: ``text`` tagged with chunks (label, number of tokens), preceded by O for "on MAP"."""
    out = ["O", "O"]
    for label, n in chunks:
        out += [f"B-{label}"] + [f"I-{label}"] * (n - 1)
    assert len(out) == len(text.split()), text
    return text, out


def test_success_needs_the_goal_place_and_under_pose_the_heading():
    path = [(0, 0, -1), (0, 0, 90), (1, 0, 90)]
    assert succeeds(sail_pose(1, 0, 90), path, "pose") and succeeds(sail_pose(1, 0, 90), path, "place")
    # a legal end anywhere else is a failure under both criteria
    assert not succeeds(sail_pose(0, 0, 90), path, "pose") and not succeeds(sail_pose(0, 0, 90), path, "place")
    assert not succeeds(None, path, "place")
    # right place, wrong heading: only the place criterion accepts it
    assert not succeeds(sail_pose(1, 0, 180), path, "pose") and succeeds(sail_pose(1, 0, 180), path, "place")
    # the gold heading is not recorded (-1): the place decides
    assert succeeds(sail_pose(1, 9, 270), [(1, 9, -1)], "pose") and not succeeds(sail_pose(1, 8, 270), [(1, 9, -1)])
    with pytest.raises(ParameterError):
        succeeds(sail_pose(1, 0, 90), path, "position")


def test_start_heading_conventions():
    # unknown: the recorded first heading where there is one, else the four headings in SAIL's order
    assert start_poses([(2, 0, 90), (2, 0, 180)]) == [sail_pose(2, 0, 90)]
    assert start_poses([(2, 0, 90), (2, 0, 180)], "given") == [sail_pose(2, 0, 90)]
    assert start_poses([(1, 1, -1), (1, 1, 270)]) == [sail_pose(1, 1, h) for h in (0, 90, 180, 270)]
    # given: the first heading the path records, even after several -1 poses
    assert start_poses([(1, 1, -1), (1, 1, -1), (1, 1, 270)], "given") == [sail_pose(1, 1, 270)]
    # nothing recorded: given falls back to the four headings
    assert start_poses([(1, 9, -1)], "given") == start_poses([(1, 9, -1)])


def script_for(m: str, *, wrong_heading: bool = False, wrong_place: bool = False) -> dict:
    """Gold-equivalent tags for every sentence of map m; optionally TL for "turn right", F2 for "walk forward one"."""
    return dict(
        [
            tags(f"on {m} go forward two", ("FE", 3)),
            tags(f"on {m} turn right", ("TL" if wrong_heading else "TR", 2)),
            tags(f"on {m} walk forward one", ("F2" if wrong_place else "F1", 3)),
            tags(f"on {m} move forward one", ("F1", 3)),
            tags(f"on {m} turn left", ("TL", 2)),
        ]
    )


def scripted(**kw):
    script = {k: v for m in MAPS for k, v in script_for(m, **kw).items()}
    return lambda: Scripted(script)


def assert_first_working_start(data, result, row):
    """Each item of ``row`` started from the first heading of :func:`start_order` from which its labels execute
    (standing still: the first), and its success is its end against the path's last pose."""
    maps = load_sail_maps(data)
    paths = {e.id: e for f in ("SingleSentence.xml", "Paragraph.xml") for e in read_sail_examples(data / f, maps)}
    records = [r for r in result["predictions"] if r["front_end"] == row]
    assert len(records) == sum(result["examples"].values())
    unknown_starts = set()
    for r in records:
        e = paths[r["id"]]
        order = start_order(start_poses(e.path), e.id)
        works = [s for s in order if execute_labels(r["labels"], s, maps[r["map"]]) is not None]
        assert r["start_heading"] == sail_triple((works or order)[0])[2]
        end = None if r["end"] is None else sail_pose(*r["end"])
        assert r["ok"] == {"pose": succeeds(end, e.path), "place": succeeds(end, e.path, "place")}
        if len(order) > 1:
            unknown_starts.add(sail_triple(order[0])[2])
    assert len(unknown_starts) > 1  # the drawn order does not always start at SAIL 0


def test_gold_script_scores_everything_it_can(data):
    given = evaluate_sail(data, "single", start_heading="given", front_end=scripted(), progress=False)
    assert rows_of(given)["scripted"]["per_map"] == {m: 100.0 for m in MAPS}
    # unknown start heading: the follower starts from the first heading of the item's drawn order that works
    unknown = evaluate_sail(data, "single", front_end=scripted(), progress=False)
    assert_first_working_start(data, unknown, "scripted")
    assert {r["id"] for r in unknown["failures"]["scripted"]} <= {"10-1", "11-1", "20-1", "21-1", "30-1", "31-1"}
    place = evaluate_sail(data, "single", criterion="place", front_end=scripted(), progress=False)
    assert_first_working_start(data, place, "scripted")
    # "face the sofa" (no action) is at the right place from every heading: only a wrong heading could fail it
    assert not {"11-1", "21-1", "31-1"} & {r["id"] for r in place["failures"]["scripted"]}
    assert {r["id"] for r in place["failures"]["scripted"]} <= {r["id"] for r in unknown["failures"]["scripted"]}


def test_a_legal_end_elsewhere_fails_and_a_wrong_heading_fails_under_pose(data):
    # 6 sentences a map: "turn right" ends facing the wrong way, "walk forward one" walks a legal step too far
    wrong = scripted(wrong_heading=True, wrong_place=True)
    pose = evaluate_sail(data, "single", start_heading="given", front_end=wrong, progress=False)
    place = evaluate_sail(data, "single", criterion="place", start_heading="given", front_end=wrong, progress=False)
    assert pose["criterion"] == "pose" and place["criterion"] == "place"
    assert rows_of(pose)["scripted"]["accuracy"] == round(100 * 4 / 6, 2)
    assert rows_of(place)["scripted"]["accuracy"] == round(100 * 5 / 6, 2)
    assert {r["id"] for r in pose["failures"]["scripted"]} == {f"{b}-{k}" for b in (10, 20, 30) for k in (2, 3)}
    assert {r["id"] for r in place["failures"]["scripted"]} == {f"{b}-3" for b in (10, 20, 30)}
    end = next(r for r in pose["failures"]["scripted"] if r["id"] == "10-2")
    assert end["end"] == [2, 0, 0] and end["goal"] == [2, 0, 180]
    end = next(r for r in place["failures"]["scripted"] if r["id"] == "10-3")
    assert end["end"] == [2, 2, 180] and end["goal"] == [2, 1, 180]


def test_stand_still_is_scored_like_the_other_rows(data):
    result = evaluate_sail(data, "single", front_end=scripted(), progress=False)
    # unknown start heading: "face the sofa" stands still facing SAIL 0 (first of the four), the gold faces 270;
    # every other sentence moves or turns, so standing still is never right under the pose
    assert rows_of(result)["stand-still"]["accuracy"] == 0.0
    place = rows_of(evaluate_sail(data, "single", criterion="place", front_end=scripted(), progress=False))
    assert place["stand-still"]["accuracy"] == round(100 * 3 / 6, 2)  # the two turns and "face the sofa"
    given = evaluate_sail(data, "single", start_heading="given", front_end=scripted(), progress=False)
    assert given["start_heading"] == "given"
    assert rows_of(given)["stand-still"]["accuracy"] == round(100 / 6, 2)  # told it faces 270: "face the sofa"


def test_default_paragraph_run_executes_the_datas_sentences(data):
    log: list = []
    result = evaluate_sail(data, "paragraph", front_end=lambda: Recorder(log), progress=False)
    assert result["segmentation"] == "data" and result["criterion"] == "place"
    asked = [tuple(seqs) for kind, seqs in log if kind == "predict"]
    data_split = tuple(tuple(f"on grid {s}".split()) for s in ("go forward two", "turn right", "walk forward one"))
    spacy_split = (tuple("on grid go forward two and turn right and walk forward one".split()),)
    assert data_split in asked and spacy_split not in asked
    log.clear()
    spacy = evaluate_sail(data, "paragraph", segmentation="spacy", front_end=lambda: Recorder(log), progress=False)
    asked = [tuple(seqs) for kind, seqs in log if kind == "predict"]
    assert spacy_split in asked and data_split not in asked
    assert spacy["segmentation"] == "spacy" and "data_segmentation" not in spacy


def test_paragraphs_with_gaps_or_no_sentences_stay_in_the_denominator(data):
    maps = load_sail_maps(data)
    paragraphs = read_sail_examples(data / "Paragraph.xml", maps)
    items, report = data_segmentation(paragraphs, read_sail_examples(data / "SingleSentence.xml", maps))
    assert len(items) == len(paragraphs) == 12
    assert report["with_gaps_ids"] == ["12", "22", "32"] and report["without_sentences_ids"] == ["13", "23", "33"]
    assert next(i for i in items if i.id == "13").sentences == ()
    assert len(next(i for i in items if i.id == "12").sentences) == 2
    result = evaluate_sail(data, "paragraph", start_heading="given", front_end=scripted(), progress=False)
    assert result["examples"] == {m: 4 for m in MAPS}
    assert result["data_segmentation"]["with_gaps"] == 3 and result["data_segmentation"]["without_sentences"] == 3
    # 12's missing sentence made no move, so the gap loses nothing; 13 runs nothing and its path only turns in
    # place, so the place is right
    assert rows_of(result)["scripted"]["per_map"] == {m: 100.0 for m in MAPS}
    elsewhere = evaluate_sail(
        data, "paragraph", start_heading="given", front_end=scripted(wrong_place=True), progress=False
    )
    assert rows_of(elsewhere)["scripted"]["accuracy"] == 75.0
    assert {r["id"] for r in elsewhere["failures"]["scripted"]} == {"10", "20", "30"}
    # unknown start heading: the first heading of the drawn order from which every sentence executes
    unknown = evaluate_sail(data, "paragraph", front_end=scripted(), progress=False)
    assert_first_working_start(data, unknown, "scripted")


def test_no_test_map_sentence_reaches_its_folds_training_data(data):
    log: list = []
    evaluate_sail(data, "single", front_end=lambda: Recorder(log), progress=False)
    fits = [seqs for kind, seqs in log if kind == "fit"]
    assert len(fits) == 3
    for m, trained in zip(MAPS, fits):  # jobs=1: the folds run in SAIL_MAPS order
        words = {w for seq in trained for w in seq}
        assert m not in words and set(MAPS) - {m} <= words
    # a memoriser scores on each test map exactly what standing still scores: it has seen none of that map's text
    for task in ("single", "paragraph"):
        rows = rows_of(evaluate_sail(data, task, front_end=Memoriser, progress=False))
        assert rows["memoriser"]["per_map"] == rows["stand-still"]["per_map"]


def test_the_memoriser_would_show_a_leak(data):
    # the control: trained on the test map's own sentences, the same memoriser scores far above standing still
    maps = load_sail_maps(data)
    sentences = read_sail_examples(data / "SingleSentence.xml", maps)
    items = [i for i in single_items(sentences) if i.map == "grid"]
    for heading in ("unknown", "given"):
        leaky = run_map("grid", [e for e in sentences if e.tags], items, maps["grid"], Memoriser, heading)
        ok = {row: sum(r["ok"]["pose"] for r in rs) for row, rs in leaky["results"].items()}
        assert ok["memoriser"] >= ok["stand-still"] + 4
        fair = evaluate_sail(data, "single", start_heading=heading, front_end=Memoriser, progress=False)
        assert rows_of(fair)["memoriser"]["per_map"] == rows_of(fair)["stand-still"]["per_map"]


def test_cli_json_states_the_protocol(data, capsys):
    import json

    assert main(["sail", "eval", "--data", str(data), "--task", "paragraph", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["criterion"], out["segmentation"], out["start_heading"]) == ("place", "data", "unknown")
    assert out["actions"] == "grounded"
    assert [r["front_end"] for r in out["rows"]] == [
        "stand-still",
        "crf",
        "crf+paper-viterbi",
        "crf+constrained",
        "crf+grounded",
    ]
    assert all(set(r) == {"front_end", "accuracy", "per_map"} for r in out["rows"])
    assert (
        main(["sail", "eval", "--data", str(data), "--criterion", "place", "--start-heading", "given", "--json"]) == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert (out["task"], out["criterion"], out["start_heading"]) == ("single", "place", "given")
    assert main(["sail", "eval", "--data", str(data), "--markdown"]) == 0
    table = capsys.readouterr().out
    assert "single: final pose" in table and "place only" in table and "NeuralWalker" in table
    assert main(["sail", "eval", "--data", str(data)]) == 0
    assert "start heading unknown" in capsys.readouterr().out


def test_front_end_and_crf_options_do_not_mix(data):
    with pytest.raises(ParameterError):
        evaluate_sail(data, front_end=Memoriser, c1=0.5, progress=False)
    with pytest.raises(ParameterError):
        evaluate_sail(data, segmentation="commas", progress=False)


def test_a_map_without_examples_is_an_error_not_a_zero(data):
    from routekit.segment.plumbing.errors import DataDirError

    (data / "SingleSentence.xml").write_text(
        examples_xml([(m, s) for m in ("grid", "jelly") for s in sentences_of(m)], paragraph=False)
    )
    with pytest.raises(DataDirError, match="no single examples on map 'l'"):
        evaluate_sail(data, front_end=Memoriser, progress=False)


# --- the corpus --------------------------------------------------------------------------------------------------


class AllO:
    name = "all-o"

    def fit(self, X, y):
        return self

    def predict(self, X):
        return [["O"] * len(x) for x in X]


def test_corpus_folds_train_on_exactly_the_other_maps():
    folder = shared_data("sail")
    maps = load_sail_maps(folder)
    sentences = read_sail_examples(folder / "SingleSentence.xml", maps)
    log: list = []
    evaluate_sail(folder, "single", front_end=lambda: Recorder(log), progress=False)
    fits = [seqs for kind, seqs in log if kind == "fit"]
    for m, trained in zip(("grid", "jelly", "l"), fits):
        assert Counter(trained) == Counter(e.tokens for e in sentences if e.map != m and e.tags)


def test_corpus_stand_still_matches_a_direct_count():
    """Stand-still under the full pose, counted here from the paths: -1 start headings face the first heading of
    the item's drawn order, and those draws spread over the four headings."""
    folder = shared_data("sail")
    maps = load_sail_maps(folder)
    sentences = read_sail_examples(folder / "SingleSentence.xml", maps)
    result = evaluate_sail(folder, "single", front_end=AllO, progress=False)
    rows = rows_of(result)
    for m in ("grid", "jelly", "l"):
        mine = [e for e in sentences if e.map == m]
        ok = 0
        for e in mine:
            (x, y, h), (gx, gy, gh) = e.path[0], e.path[-1]
            first = sail_triple(start_order(start_poses(e.path), e.id)[0])[2]
            ok += (x, y) == (gx, gy) and gh in (-1, h if h != -1 else first)
        assert rows["stand-still"]["per_map"][m] == round(100 * ok / len(mine), 2)
        assert rows["all-o"]["per_map"][m] == rows["stand-still"]["per_map"][m]
    assert result["gold_heading_unknown"] == 3
    assert 12 < rows["stand-still"]["accuracy"] < 14
    draws = Counter(
        r["start_heading"]
        for r in result["predictions"]
        if r["front_end"] == "stand-still" and not r["start_heading_known"]
    )
    assert sum(draws.values()) == 701 and set(draws) == {0, 90, 180, 270} and max(draws.values()) < 701 / 4 + 40


def test_corpus_paragraph_segmentation_report():
    folder = shared_data("sail")
    result = evaluate_sail(folder, "paragraph", front_end=AllO, progress=False)
    report = result["data_segmentation"]
    assert (report["paragraphs"], report["with_gaps"], report["without_sentences"]) == (706, 15, 4)
    assert sum(result["examples"].values()) == 706


@pytest.mark.parametrize("heading", ["unknown", "given"])
def test_predictions_file_rescored_independently_gives_the_json_figures(data, tmp_path, capsys, heading):
    import ast
    import json
    import xml.etree.ElementTree as ET

    out = tmp_path / "predictions.jsonl"
    assert (
        main(
            [
                "sail",
                "eval",
                "--data",
                str(data),
                "--task",
                "both",
                "--start-heading",
                heading,
                "--predictions",
                str(out),
                "--json",
                "--quiet",
            ]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    fields = {"front_end", "task", "map", "id", "start_heading", "start_heading_known", "end", "labels", "goal", "ok"}
    assert all(fields <= set(line) for line in lines)
    rows = {(t, r["front_end"]): r["accuracy"] for t in ("single", "paragraph") for r in result[t]["rows"]}
    assert "crf+grounded" in {f for _, f in rows}
    # one line per task, front end and item
    assert len(lines) == sum(
        len(result[t]["rows"]) * sum(result[t]["examples"].values()) for t in ("single", "paragraph")
    )
    assert len({(x["task"], x["front_end"], x["map"], x["id"]) for x in lines}) == len(lines)
    assert rescore_sail_eval(data, lines) == rows
    starts = {
        ex.get("id"): ast.literal_eval(ex.find("path").text.strip())
        for name in ("SingleSentence.xml", "Paragraph.xml")
        for ex in ET.parse(data / name).getroot().iter("example")
    }
    for line in lines:
        path = starts[line["id"]]
        assert line["start_heading_known"] == (path[0][2] != -1)
        if path[0][2] != -1:  # a known start heading is the one used
            assert line["start_heading"] == path[0][2]
        elif heading == "given":  # told: the first heading the path records
            assert line["start_heading"] == next(h for _, _, h in path if h != -1)
    split = result["single"]["start_heading_split"]["crf+grounded"]
    assert split["known"]["items"] + split["unknown"]["items"] == sum(result["single"]["examples"].values())


def test_a_failed_run_leaves_the_predictions_file_alone(data, tmp_path):
    out = tmp_path / "predictions.jsonl"
    out.write_text("earlier\n")
    (data / "SingleSentence.xml").write_text("<examples><example")  # broken XML
    assert main(["sail", "eval", "--data", str(data), "--predictions", str(out), "--quiet"]) != 0
    assert out.read_text() == "earlier\n"  # one-line error, and the earlier file is untouched
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".predictions.jsonl.")]  # no temporary left
