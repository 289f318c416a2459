"""The compiled, batched feature extraction against a direct reading of CRF++'s template definition.

The reference below applies each template line token by token, exactly as CRF++'s documentation defines it:
``%x[row,col]`` is column ``col`` of the token ``row`` positions away, ``_B-k`` / ``_B+k`` past either end, the
rest of the line copied literally, ``NAME=`` before it. Every preset, on the office corpus and a CoNLL-2000 slice,
must give the same attributes, byte for byte, as text and as the UTF-8 bytes CRFsuite is handed.
"""

from __future__ import annotations

import itertools
import re

import pytest
from conftest import OFFICE, shared_data

from routekit.segment.corpus import read_conll, read_corpus
from routekit.segment.crf import CrfChunker, as_columns
from routekit.segment.features import DERIVED_COLUMNS, PRESETS, compile_template, ordinal_value, word_shape

MACRO = re.compile(r"%x\[(-?\d+),(\w+)\]")
DERIVED = {
    "lower": str.lower,
    "shape": word_shape,
    "ordinal": ordinal_value,
    **{f"prefix{n}": (lambda w, n=n: w[:n].lower()) for n in (1, 2, 3, 4)},  # "the first n characters,
    **{f"suffix{n}": (lambda w, n=n: w[-n:].lower()) for n in (1, 2, 3, 4)},
}  # lower-cased": features.py
NAMED = {"word": 0, "pos": 1}


def reference(lines, rows):
    """Attributes of each token of ``rows`` (per-token tuples of column values), one template line at a time."""
    out = []
    for i in range(len(rows)):
        attrs = []
        for line in lines:
            if line.startswith("B"):
                continue
            name, body = line.split(":", 1)

            def value(match, i=i):
                j, col = i + int(match.group(1)), match.group(2)
                if j < 0:
                    return f"_B{j}"
                if j >= len(rows):
                    return f"_B+{j - len(rows) + 1}"
                if col in DERIVED:
                    return DERIVED[col](rows[j][0])
                return rows[j][NAMED[col] if col in NAMED else int(col)]

            attrs.append(f"{name}={MACRO.sub(value, body)}")
        out.append(attrs)
    return out


def rows_of(sequence):
    return [(t,) if isinstance(t, str) else tuple(t) for t in sequence]


EVERY_DERIVED = tuple(
    f"U{k}:%x[{off},{col}]" for k, (off, col) in enumerate(itertools.product((-1, 0, 2), DERIVED_COLUMNS))
) + ("U99:%x[0,shape]/%x[1,suffix2]", "B")
"""Every derived column at three offsets, and one pair."""


def test_reference_defines_every_derived_column():
    assert set(DERIVED) == set(DERIVED_COLUMNS)


def check(preset, sequences):
    lines = EVERY_DERIVED if preset == "every-derived" else PRESETS[preset]
    template = compile_template(lines)
    expected = [reference(lines, rows_of(s)) for s in sequences]
    assert [template.extract(*as_columns(s)) for s in sequences] == expected
    for batch in (1, 7, 32):  # batches must never let one sequence's offsets read its neighbour
        got = list(template.extract_many((as_columns(s) for s in sequences), encoded=True, batch=batch))
        assert got == [[tuple(a.encode("utf-8") for a in attrs) for attrs in seq] for seq in expected]
    texts = list(template.extract_many(as_columns(s) for s in sequences))
    assert texts == [[tuple(attrs) for attrs in seq] for seq in expected]


@pytest.mark.parametrize("preset", ["paper", "rich", "every-derived"])
def test_office_corpus_matches_reference(preset):
    check(preset, [inst.sequence() for inst in read_corpus(OFFICE)])


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_conll_slice_matches_reference(preset):
    sentences = read_conll(shared_data("conll2000") / "test.txt", inventory=None)
    check(preset, [s.sequence() for s in itertools.islice(sentences, 300)])


@pytest.mark.parametrize("preset", sorted(PRESETS) + ["every-derived"])
def test_edge_cases_match_reference(preset):
    """Empty and one-token sequences between others, non-ASCII, and values with the join's separator (NUL)."""
    sequences = [[("Café", "NN")], [], [("a\0b", "DT"), ("2nd", "J\0J"), ("Door", "NN")], [("x", "NN")] * 6, []]
    check(preset, sequences)


def test_predict_feeds_crfsuite_the_same_attributes():
    """Tags from the encoded batch path equal CRFsuite's tags on ItemSequences of the text attributes."""
    import pycrfsuite

    instructions = read_corpus(OFFICE)
    X = [i.sequence() for i in instructions[:80]]
    model = CrfChunker(max_iterations=30).fit(X, [list(i.labels) for i in instructions[:80]])
    held = [i.sequence() for i in instructions[80:160]] + [[]]
    want = [model.tagger_.tag(pycrfsuite.ItemSequence(model.features(x))) if x else [] for x in held]
    assert model.predict(held) == want
    assert [model.predict_one(x) for x in held] == want
