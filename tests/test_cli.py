"""The corpus / map command line on a small fixture corpus."""

import json

import pytest
from conftest import corridor_doc, write_json

from routekit.segment.plumbing.cli import main
from routekit.segment.tokenize import tokenize


def inst(ident, markup, goal, start=("S", 90), map_="corridor"):
    return {"id": ident, "map": map_, "start": {"place": start[0], "heading": start[1]}, "goal": goal, "markup": markup}


@pytest.fixture
def corpus(tmp_path):
    write_json((tmp_path / "maps").mkdir() or tmp_path / "maps" / "corridor.json", corridor_doc())
    lines = [
        inst("ok-1", "[GHR1 Take the first right.] [EDSZ Hmm, no.]", "101"),  # fails at step 2
        inst("ok-2", "Hello. [EDR2 Walk up. Pass one door on the right and take the next one.] Done.", "105"),
        inst("bad-goal", "[EDL1 First door on the left.]", "999"),
    ]
    (tmp_path / "c.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    return tmp_path


def test_check_lists_each_failure_and_exits_nonzero(corpus, capsys):
    assert main(["corpus", "check", str(corpus)]) == 1
    out, err = capsys.readouterr()
    assert "1 of 3 instructions reach their goal" in out
    assert "ok-1: step 2 label EDSZ cannot execute at pose X1@0" in err
    assert "bad-goal: ends at office 101, goal 999" in err
    assert "ok-2" not in err


def test_check_passes_on_a_good_corpus(corpus, capsys):
    good = corpus / "good"
    good.mkdir()
    (good / "g.jsonl").write_text(json.dumps(inst("g", "[EDR2 second door on the right]", "105")) + "\n")
    assert main(["corpus", "check", str(good / "g.jsonl"), "--maps", str(corpus / "maps"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"instructions": 1, "failures": 0, "ok": 1, "messages": []}


def test_check_rejects_unknown_map_and_retokenized_text(corpus, capsys):
    (corpus / "c.jsonl").write_text(json.dumps(inst("m", "[EDL1 go]", "101", map_="attic")) + "\n")
    assert main(["corpus", "check", str(corpus)]) == 1
    assert "c.jsonl:1: unknown map 'attic'" in capsys.readouterr().err
    text = "Enter the 2nd door."
    line = {
        **inst("t", "", "105"),
        "text": text,
        "tokens": ["Enter", "the", "2", "nd", "door", "."],
        "labels": ["B-EDR2"] + ["I-EDR2"] * 5,
    }
    del line["markup"]
    (corpus / "c.jsonl").write_text(json.dumps(line) + "\n")
    assert main(["corpus", "check", str(corpus)]) == 1
    assert "t: tokens differ from routekit's tokenizer at token 2" in capsys.readouterr().err
    assert tokenize(text)[2] == "2nd"


def test_malformed_corpus_is_a_one_line_error(corpus, capsys):
    (corpus / "c.jsonl").write_text('{"id": 1\n')
    assert main(["corpus", "stats", str(corpus)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("routekit: error: ") and "c.jsonl:1: bad JSON" in err and "Traceback" not in err


def test_stats_json(corpus, capsys):
    assert main(["corpus", "stats", str(corpus / "c.jsonl"), "--json"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert list(stats)[:7] == [
        "instructions",
        "maps",
        "steps",
        "steps_per_instruction",
        "label_counts",
        "cross_sentence_steps",
        "distinct_trigram_ratio",
    ]
    assert stats["instructions"] == 3 and stats["steps"] == 4
    assert stats["label_counts"] == {"GHR1": 1, "EDSZ": 1, "EDR2": 1, "EDL1": 1}
    assert stats["cross_sentence_steps"] == 1


def test_convert_round_trip(corpus, capsys):
    assert main(["corpus", "convert", str(corpus / "c.jsonl"), "-o", str(corpus / "c.conll")]) == 0
    assert main(["corpus", "convert", str(corpus / "c.jsonl"), "-o", str(corpus / "out" / "c2.jsonl")]) == 0
    canonical = [json.loads(l) for l in (corpus / "out" / "c2.jsonl").read_text().splitlines()]
    assert all({"text", "tokens", "labels"} <= c.keys() and "markup" not in c for c in canonical)
    conll = (corpus / "c.conll").read_text().split("\n\n")
    assert conll[1].splitlines()[0] == "Hello\tO"


def test_map_show_writes_a_png_with_a_path(corpus, capsys):
    out = corpus / "pic.png"
    assert (
        main(
            [
                "map",
                "show",
                str(corpus / "maps" / "corridor.json"),
                "--corpus",
                str(corpus),
                "--instruction",
                "ok-2",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (
        main(
            [
                "map",
                "show",
                str(corpus / "maps" / "corridor.json"),
                "--corpus",
                str(corpus),
                "--instruction",
                "nope",
                "-o",
                str(out),
            ]
        )
        == 1
    )


def test_map_moves(corpus, capsys):
    assert main(["map", "moves", str(corpus / "maps" / "corridor.json"), "--pose", "S@90", "--json"]) == 0
    moves = {m["label"]: m for m in json.loads(capsys.readouterr().out)["moves"]}
    assert moves["EDSZ"]["office"] == "109" and moves["GHR2"]["end"] == "X2@0"
    assert main(["map", "moves", str(corpus / "maps" / "corridor.json"), "--pose", "S@270"]) == 0
    title, header, *rows = capsys.readouterr().out.splitlines()
    assert title == "moves from S@270" and header.split() == ["label", "ends", "at", "office"]
    assert len(rows) == 15 and all(row.split()[1:] == ["-", "-"] for row in rows)  # facing the wall: nothing moves
    assert main(["map", "moves", str(corpus / "maps" / "corridor.json"), "--pose", "Q@0"]) == 1


def test_map_moves_table_lines_up(corpus, capsys):
    assert main(["map", "moves", str(corpus / "maps" / "corridor.json"), "--pose", "S@90"]) == 0
    _, header, *rows = capsys.readouterr().out.splitlines()
    at, office = header.index("ends at"), header.index("office")
    edsz = next(r for r in rows if r.startswith("EDSZ"))
    assert edsz[office:].strip() == "109" and edsz[at:office].strip() != "-"


@pytest.mark.parametrize("pose", ["S@45", "S@90.5", "S@-45"])
def test_a_heading_off_the_grid_is_a_usage_error(corpus, capsys, pose):
    """``--pose A14@45`` used to be read as @90 without a word; on a grid floor it is a usage error."""
    assert main(["map", "moves", str(corpus / "maps" / "corridor.json"), "--pose", pose]) == 2
    err = capsys.readouterr().err
    assert err.startswith("routekit: error: heading ") and "multiple of 90" in err and len(err.splitlines()) == 1


def test_a_heading_the_map_does_not_have_is_a_usage_error():
    """Off a grid, a heading must run along an edge leaving the place."""
    import networkx as nx

    from routekit.backend.maps import Map, Pose
    from routekit.segment.plumbing.errors import ParameterError

    g = nx.Graph()
    for name, x, y in (("A", 0, 0), ("B", 3, 4), ("C", -5, 0)):
        g.add_node(name, x=float(x), y=float(y), kind="intersection")
    g.add_edge("A", "B", kind="hallway", length=5.0)
    g.add_edge("A", "C", kind="hallway", length=5.0)
    floor = Map("slanted", g)
    assert not floor.is_grid()
    floor.check_heading(Pose("A", 180))
    floor.check_heading(Pose("A", floor.heading_to("A", "B")))
    with pytest.raises(ParameterError, match=r"heading 90 at A: the map's headings there are 53.1301, 180"):
        floor.check_heading(Pose("A", 90))


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["corpus"])
    assert info.value.code == 2
