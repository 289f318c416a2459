"""Corpus readers and writers: validation messages, round trips, bracketed markup, statistics."""

import json

import pytest

from routekit.segment.corpus import (
    Instruction,
    corpus_stats,
    parse_bracketed,
    read_conll,
    read_corpus,
    read_jsonl,
    to_bracketed,
    write_conll,
    write_jsonl,
)
from routekit.segment.labels import Chunk, bio_problem, chunk_labels, chunks
from routekit.segment.plumbing.errors import CorpusError
from routekit.segment.tokenize import tokenize

GOOD = {
    "id": "x-1",
    "map": "corridor",
    "start": {"place": "S", "heading": 90},
    "goal": "102",
    "text": "Go up and take the first door on the right.",
}


def good_line(**changes) -> dict:
    obj = dict(GOOD)
    obj["tokens"] = tokenize(obj["text"])
    obj["labels"] = ["O", "O", "O"] + ["B-EDR1"] + ["I-EDR1"] * 7
    obj.update(changes)
    return obj


def write_lines(path, *objs):
    path.write_text("".join((o if isinstance(o, str) else json.dumps(o)) + "\n" for o in objs))
    return path


def test_reads_a_good_line(tmp_path):
    (inst,) = read_jsonl(write_lines(tmp_path / "c.jsonl", good_line(subject="s01")))
    assert inst.start == ("S", 90.0) and inst.goal == "102" and inst.extra == {"subject": "s01"}
    assert chunk_labels(inst.labels) == ["EDR1"]


@pytest.mark.parametrize(
    "line, message",
    [
        ('{"id": "x-1", "map": ', r"c\.jsonl:2: bad JSON"),
        (
            json.dumps(good_line(labels=["O"] * 3 + ["B-EDR9"] + ["I-EDR1"] * 7)),
            r"c\.jsonl:2: token 3 \('take'\): unknown label 'EDR9'",
        ),
        (json.dumps(good_line(labels=["O"] * 3 + ["I-EDR1"] * 8)), r"c\.jsonl:2: token 3 \('take'\): I-EDR1 after O"),
        (json.dumps(good_line(labels=["I-EDR1"] * 11)), r"I-EDR1 at the start"),
        (
            json.dumps(good_line(labels=["B-GHR1"] * 1 + ["O"] * 2 + ["B-EDR1", "I-GHR1"] + ["I-EDR1"] * 6)),
            r"token 4 \('the'\): I-GHR1 after a chunk of EDR1",
        ),
        (json.dumps(good_line(labels=["O"] * 3)), r"c\.jsonl:2: 11 tokens but 3 labels"),
        (json.dumps(good_line(text="", tokens=[], labels=[])), r"c\.jsonl:2: field 'text' must be a non-empty string"),
        (json.dumps(good_line(text="  ", tokens=[], labels=[])), r"field 'text' must be a non-empty string"),
        (json.dumps({k: v for k, v in good_line().items() if k != "goal"}), r"c\.jsonl:2: missing field\(s\) goal"),
        (json.dumps(good_line(start={"place": "S"})), r'field "start" must be'),
        (json.dumps(good_line(labels=["O"] * 10 + ["X-EDR1"])), r"malformed BIO tag 'X-EDR1'"),
        (json.dumps(good_line()), r"c\.jsonl:2: duplicate id 'x-1' \(first on line 1\)"),
        ("[1, 2]", r"c\.jsonl:2: expected a JSON object"),
    ],
)
def test_malformed_lines_name_file_line_and_problem(tmp_path, line, message):
    path = write_lines(tmp_path / "c.jsonl", good_line(), line)
    with pytest.raises(CorpusError, match=message):
        read_jsonl(path)


def test_non_utf8_line(tmp_path):
    path = tmp_path / "c.jsonl"
    path.write_bytes(json.dumps(good_line()).encode() + b"\n" + b'{"id": "caf\xe9"}\n')
    with pytest.raises(CorpusError, match=r"c\.jsonl:2: not UTF-8"):
        read_jsonl(path)


def test_markup_lines_expand(tmp_path):
    obj = {k: v for k, v in GOOD.items() if k != "text"}
    obj["markup"] = "Go up and [EDR1 take the first door on the right.]"
    (inst,) = read_jsonl(write_lines(tmp_path / "c.jsonl", obj))
    assert inst == read_jsonl(write_lines(tmp_path / "d.jsonl", good_line()))[0]
    obj["markup"] = "Go up and [EDX1 take the first door on the right.]"
    with pytest.raises(CorpusError, match=r"c\.jsonl:1: markup: unknown action label 'EDX1'"):
        read_jsonl(write_lines(tmp_path / "c.jsonl", obj))


def test_jsonl_round_trip_keeps_extra_fields(tmp_path):
    original = read_jsonl(write_lines(tmp_path / "a.jsonl", good_line(subject="s02", note="x")))
    write_jsonl(original, tmp_path / "b.jsonl")
    again = read_jsonl(tmp_path / "b.jsonl")
    assert again == original and again[0].extra == {"subject": "s02", "note": "x"}


def test_conll_round_trip(tmp_path):
    insts = [
        Instruction(
            "a",
            tuple("make left , first door on the right".split()),
            ("B-GHL1", "I-GHL1", "I-GHL1", "B-EDR1", "I-EDR1", "I-EDR1", "I-EDR1", "I-EDR1"),
        ),
        Instruction(
            "b", ("hi", "!", "enter", "the", "door", "ahead"), ("O", "O", "B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ")
        ),
    ]
    write_conll(insts, tmp_path / "c.conll")
    text = (tmp_path / "c.conll").read_text()
    assert text.startswith("make\tB-GHL1\nleft\tI-GHL1\n") and "\n\nhi\tO\n" in text
    back = read_conll(tmp_path / "c.conll")
    assert [(i.tokens, i.labels) for i in back] == [(i.tokens, i.labels) for i in insts]
    assert [i.id for i in back] == ["c-1", "c-2"]
    # and JSONL -> CoNLL -> the same tokens and labels
    jl = read_jsonl(write_lines(tmp_path / "x.jsonl", good_line()))
    write_conll(jl, tmp_path / "x.conll")
    assert [(i.tokens, i.labels) for i in read_conll(tmp_path / "x.conll")] == [(i.tokens, i.labels) for i in jl]


def test_conll_errors_name_the_line(tmp_path):
    path = tmp_path / "c.conll"
    path.write_text("go\tB-GHL1\nleft\tI-GHL1\n\nenter\tO\nit\tI-EDSZ\n")
    with pytest.raises(CorpusError, match=r"c\.conll:5: I-EDSZ after O"):
        read_conll(path)
    path.write_text("go\tB-GHL1\nleft\n")
    with pytest.raises(CorpusError, match=r"c\.conll:2: expected 'token<TAB>label'"):
        read_conll(path)
    path.write_text("go\tB-GHQ1\n")
    with pytest.raises(CorpusError, match=r"c\.conll:1: unknown label 'GHQ1'"):
        read_conll(path)


def test_conll_with_any_inventory_reads_three_columns(tmp_path):
    path = tmp_path / "chunks.txt"
    path.write_text("Confidence NN B-NP\nin IN B-PP\nthe DT B-NP\npound NN I-NP\n\n")
    (inst,) = read_conll(path, inventory=None)
    assert inst.labels == ("B-NP", "B-PP", "B-NP", "I-NP")


def test_corpus_directory_reads_every_jsonl_and_rejects_cross_file_duplicates(tmp_path):
    write_lines(tmp_path / "a.jsonl", good_line())
    write_lines(tmp_path / "b.jsonl", good_line(id="x-2"))
    assert [i.id for i in read_corpus(tmp_path)] == ["x-1", "x-2"]
    write_lines(tmp_path / "c.jsonl", good_line(id="x-2"))
    with pytest.raises(CorpusError, match=r"c\.jsonl:1: duplicate id 'x-2' \(first in .*b\.jsonl:1\)"):
        read_corpus(tmp_path)
    with pytest.raises(CorpusError, match="no such file"):
        read_corpus(tmp_path / "none.jsonl")


def test_parse_bracketed_spans_sentences_and_leaves_o_outside():
    text, tokens, tags = parse_bracketed(
        "Hi!  [GHR1 Go down the hall.\n Turn right.] Then [EDL2 the 2nd door on your left.] You're there."
    )
    assert text == "Hi! Go down the hall. Turn right. Then the 2nd door on your left. You're there."
    assert tokens == tokenize(text)
    assert chunks(tags) == [Chunk(2, 10, "GHR1"), Chunk(11, 18, "EDL2")]
    assert tags[:2] == ["O", "O"] and tags[10] == "O" and tags[-1] == "O"
    assert to_bracketed(tokens, tags).startswith("Hi ! [GHR1 Go down the hall . Turn right .] Then [EDL2")


@pytest.mark.parametrize(
    "markup, message",
    [
        ("[GHR1 go [EDL1 in]]", "nested"),
        ("go] right", "without"),
        ("[GHR1 go right", "never closed"),
        ("[GHQ1 go]", "unknown action label"),
        ("[GHR1 ]", "holds no token"),
        ("th[GHR1 ere] you go", "cuts token 'there'"),
    ],
)
def test_parse_bracketed_errors(markup, message):
    with pytest.raises(CorpusError, match=message):
        parse_bracketed(markup)


def test_chunks_follow_conlleval():
    # I- after O or after another type starts a chunk, as conlleval reads it
    tags = ["I-GHL1", "I-GHL1", "B-GHL1", "I-EDR1", "O", "B-EDSZ"]
    assert chunks(tags) == [Chunk(0, 2, "GHL1"), Chunk(2, 3, "GHL1"), Chunk(3, 4, "EDR1"), Chunk(5, 6, "EDSZ")]
    assert bio_problem(["B-GHL1", "I-GHL1", "O"]) is None
    assert bio_problem(["B-GHL1", "I-EDR1"])[0] == 1


def test_stats_counts_steps_cross_sentence_steps_and_trigrams():
    a = Instruction(
        "a",
        ("go", "down", ".", "turn", "left", ".", "enter", "it"),
        ("B-GHL1", "I-GHL1", "I-GHL1", "I-GHL1", "I-GHL1", "I-GHL1", "B-EDSZ", "I-EDSZ"),
        map="m",
    )
    b = Instruction("b", ("go", "down", ".", "enter"), ("O", "O", "O", "B-EDSZ"), map="m")
    s = corpus_stats([a, b])
    assert s["instructions"] == 2 and s["maps"] == 1 and s["steps"] == 3
    assert s["steps_per_instruction"] == 1.5
    assert s["label_counts"] == {"EDSZ": 2, "GHL1": 1}
    assert s["cross_sentence_steps"] == 1  # the GHL1 chunk holds "down ." then "turn"
    # trigrams: a has 6 (all distinct), b has 2, of which "go down ." repeats a's first
    assert s["distinct_trigram_ratio"] == pytest.approx(7 / 8)
