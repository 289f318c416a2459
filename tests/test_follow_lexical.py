"""WordNet similarity features (routekit.follow.lexical) over Debian's wordnet-base, read without downloading."""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pytest

from routekit.follow import lexical
from routekit.follow.lexical import (
    DEFAULT_WORDNET,
    SIMILARITY_FEATURES,
    LexicalSimilarity,
    landmark_similarity,
    wordnet_reader,
)
from routekit.segment.plumbing.errors import DataDirError


@pytest.fixture(scope="module")
def wn():
    return wordnet_reader()


@pytest.fixture(scope="module")
def sim(wn):
    return LexicalSimilarity(reader=wn)


def best(wn, a, b, measure):
    """The best similarity over all noun synset pairs, computed here independently of the module."""
    return max(
        (getattr(s, measure)(t) or 0.0 for s in wn.synsets(a, pos="n") for t in wn.synsets(b, pos="n")), default=0.0
    )


def test_reader_is_wordnet_30_and_sofa_chair_wup_is_09(wn):
    assert wn.get_version() == "3.0"
    assert wn.synset("sofa.n.01").wup_similarity(wn.synset("chair.n.01")) == pytest.approx(0.9)


def test_feature_order_shape_and_range(sim, wn):
    v = sim.score(["the", "sofa"], "chair")
    assert SIMILARITY_FEATURES == ("sim_exact", "sim_lemma", "sim_path", "sim_wup")
    assert v.shape == (4,) and v.dtype == np.float64
    assert v[0] == 0 and v[1] == 0
    assert v[2] == pytest.approx(best(wn, "sofa", "chair", "path_similarity"))
    assert v[3] == pytest.approx(best(wn, "sofa", "chair", "wup_similarity")) and v[3] >= 0.9
    assert ((v >= 0) & (v <= 1)).all()
    np.testing.assert_array_equal(landmark_similarity(["the", "sofa"], "chair"), v)


def test_exact_and_lemma_match(sim):
    plural = sim.score(["the", "chairs"], "chair")
    assert plural[0] == 0 and plural[1] == 1  # lemma by morphy, not by spelling
    same = sim.score(["The", "Chair"], "chair")
    assert same[0] == 1 and same[1] == 1  # lower-cased
    assert sim.score(["the", "elevators"], "elevator")[1] == 1
    assert sim.score(["walked"], "walk")[1] == 1  # verb lemma when there is no noun lemma
    assert sim.score(["the", "sofa"], "door")[:2].tolist() == [0, 0]


def test_word_wordnet_lacks_scores_zero_without_error(sim, wn):
    assert wn.synsets("zorblaxian", pos="n") == []
    assert sim.score(["the", "zorblaxian"], "door").tolist() == [0, 0, 0, 0]
    # a name WordNet lacks still matches exactly, with no synset similarity
    assert sim.score(["the", "zorblaxian"], "zorblaxian").tolist() == [1, 1, 0, 0]
    assert sim.score(["the", ","], "door").tolist() == [0, 0, 0, 0]  # only function words and punctuation
    assert sim.score([], "door").tolist() == [0, 0, 0, 0]


def test_multi_word_names_take_the_max_over_words(sim):
    both = sim.score(["the", "couch"], "blue sofa")
    np.testing.assert_array_equal(
        both, np.maximum(sim.score(["the", "couch"], "blue"), sim.score(["the", "couch"], "sofa"))
    )
    assert both[3] == 1  # couch and sofa share sofa.n.01
    office = sim.score(["office", "7", "-", "203"], "office 7-203")  # tokens as the tokenizer splits them
    assert office[0] == 1 and office[1] == 1
    m = sim.matrix(["the", "couch"], ["door", "blue sofa"])
    assert m.shape == (2, 4)
    np.testing.assert_array_equal(m[1], both)
    assert sim.matrix(["the", "couch"], []).shape == (0, 4)


def test_missing_folder_names_it_and_the_package(tmp_path):
    with pytest.raises(DataDirError, match="apt-get install wordnet-base") as info:
        wordnet_reader(path=tmp_path)
    assert info.value.path == str(tmp_path.resolve())
    assert str(tmp_path.resolve()) in str(info.value)


class CountingReader:
    """The real reader, counting synset look-ups."""

    def __init__(self, reader):
        self.reader, self.calls = reader, 0

    def synsets(self, *args, **kwargs):
        self.calls += 1
        return self.reader.synsets(*args, **kwargs)

    def morphy(self, *args, **kwargs):
        return self.reader.morphy(*args, **kwargs)


def test_scores_are_memoised(wn):
    counting = CountingReader(wn)
    sim = LexicalSimilarity(reader=counting)
    first = sim.score(["the", "couch"], "sofa")
    calls = counting.calls
    assert calls > 0
    first[:] = -1  # callers get copies: mutating one does not poison the cache
    np.testing.assert_array_equal(sim.score(["the", "couch"], "sofa"), [0, 0, 1, 1])
    sim.score(["a", "couch"], "sofa")  # new key, same words: synsets come from the word cache
    assert counting.calls == calls


def test_corpus_folder_built_once_and_rebuilt_when_the_database_changes(tmp_path, monkeypatch):
    source = tmp_path / "dict"
    shutil.copytree(DEFAULT_WORDNET, source, ignore=shutil.ignore_patterns("bin", "pixmaps", "wnres"))
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    builds = []
    real_build = lexical._build_corpus_folder
    monkeypatch.setattr(lexical, "_build_corpus_folder", lambda *a: (builds.append(a), real_build(*a)))

    first = lexical.prepared_corpus(source)
    assert (first / "corpora" / "wordnet" / "lexnames").read_text() == lexical.lexnames_text()
    assert lexical.prepared_corpus(source) == first and len(builds) == 1  # second call reuses the folder
    reader = wordnet_reader(path=source)
    assert wordnet_reader(path=source) is reader and len(builds) == 1  # one reader per folder and process
    assert reader.synset("chair.n.01").wup_similarity(reader.synset("sofa.n.01")) == pytest.approx(0.9)

    stat = (source / "data.noun").stat()
    os.utime(source / "data.noun", ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    assert lexical.prepared_corpus(source) == first and len(builds) == 2  # a changed database is copied again


def test_synset_similarities_equal_nltks(wn):
    """The cached-ancestor path and Wu-Palmer similarities give exactly NLTK's values on every synset pair."""
    sim = LexicalSimilarity(reader=wn)
    words = [
        "sofa",
        "chair",
        "door",
        "elevator",
        "hall",
        "room",
        "window",
        "fountain",
        "stairs",
        "office",
        "blue",
        "entity",
        "dog",
    ]
    synsets = [s for w in words for s in wn.synsets(w, pos="n")]
    for s in synsets:
        for t in synsets:
            path, wup = sim._synset_similarity(s, t)
            assert path == pytest.approx(s.path_similarity(t), abs=1e-12), (s, t)
            assert wup == pytest.approx(s.wup_similarity(t), abs=1e-12), (s, t)


def test_the_reader_reads_the_database_version_once(monkeypatch):
    """NLTK's get_version re-reads a data file on each call and similarity calls it per synset pair: the
    reader keeps the first answer (training was about 5x slower without)."""
    from nltk.corpus.reader.wordnet import WordNetCorpusReader

    from routekit.follow.lexical import wordnet_reader

    reader = wordnet_reader()
    calls = []
    original = WordNetCorpusReader.get_version
    monkeypatch.setattr(WordNetCorpusReader, "get_version", lambda self: calls.append(1) or original(self))
    type(reader).get_version.cache_clear()
    versions = {reader.get_version() for _ in range(5)}
    assert versions == {"3.0"} and len(calls) == 1


def test_saved_scores_serve_a_later_scorer_without_wordnet(tmp_path):
    """A pair scored and saved is read back bit for bit by a new scorer that never opens WordNet; a memo made with
    another WordNet or scoring code is ignored."""
    from routekit.follow.lexical import LexicalSimilarity

    memo = tmp_path / "scores.json"
    first = LexicalSimilarity(memo_file=memo)
    pairs = [(["the", "couch"], "sofa"), (["elevators"], "elevator"), (["the", "kitchen"], "sink")]
    want = [first.score(w, n) for w, n in pairs]
    first.save()

    class NoWordNet:
        def __getattr__(self, name):
            raise AssertionError("WordNet opened for a stored pair")

    later = LexicalSimilarity(reader=NoWordNet(), memo_file=memo)
    for (w, n), x in zip(pairs, want):
        assert later.score(w, n).tolist() == x.tolist()
    doc = json.loads(memo.read_text())
    doc["wordnet"] = "another"
    memo.write_text(json.dumps(doc))
    stale = LexicalSimilarity(reader=NoWordNet(), memo_file=memo)
    with pytest.raises(AssertionError, match="WordNet opened"):
        stale.score(["the", "couch"], "sofa")
