"""The corpus readers on the public corpora in ../shared/data (skipped without them, unless required)."""

from conftest import shared_data

from routekit.segment.corpus import read_conll
from routekit.segment.labels import chunks


def test_conll2000_reads_with_its_own_chunk_types():
    folder = shared_data("conll2000")
    train = read_conll(folder / "train.txt", inventory=None)
    test = read_conll(folder / "test.txt", inventory=None)
    # the counts NOTES.md gives
    assert len(train) == 8936 and sum(len(s.tokens) for s in train) == 211727
    assert len(test) == 2012 and sum(len(s.tokens) for s in test) == 47377
    types = {c.label for s in train for c in chunks(s.labels)}
    assert len(types) == 11 and {"NP", "VP", "PP"} <= types
