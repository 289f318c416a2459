"""The CRF as arrays: plain Viterbi over them returns exactly CRFsuite's own labels."""

import numpy as np
import pycrfsuite
import pytest
from conftest import OFFICE, shared_data

from routekit.backend.crf_scores import crf_arrays, viterbi
from routekit.segment.corpus import read_conll, read_corpus
from routekit.segment.crf import CrfChunker
from routekit.segment.plumbing.errors import ModelError


def assert_viterbi_matches_crfsuite(model, sequences):
    arrays = crf_arrays(model)
    for seq in sequences:
        feats = model.features(seq)
        path, score = viterbi(arrays.state_scores(feats), arrays.transitions)
        theirs = model.tagger_.tag(pycrfsuite.ItemSequence(feats))
        assert [arrays.labels[i] for i in path] == theirs
        assert score == pytest.approx(arrays.score(arrays.state_scores(feats), path))


def test_office_corpus_every_sequence():
    corpus = read_corpus(OFFICE)
    model = CrfChunker(max_iterations=100).fit(
        [i.sequence() for i in corpus[::2]], [list(i.labels) for i in corpus[::2]]
    )
    assert_viterbi_matches_crfsuite(model, [i.sequence() for i in corpus])


def test_scores_are_the_models_probabilities():
    corpus = read_corpus(OFFICE / "b1.jsonl")
    model = CrfChunker(max_iterations=50).fit([i.sequence() for i in corpus], [list(i.labels) for i in corpus])
    arrays = crf_arrays(model)
    inst = corpus[0]
    feats = model.features(inst.sequence())
    state = arrays.state_scores(feats)
    a = [arrays.labels.index(t) for t in inst.labels]
    b = list(a)
    b[0] = arrays.labels.index("O")
    tagger = model.tagger_
    tagger.set(pycrfsuite.ItemSequence(feats))
    ratio = np.log(tagger.probability(list(inst.labels))) - np.log(tagger.probability([arrays.labels[i] for i in b]))
    assert arrays.score(state, a) - arrays.score(state, b) == pytest.approx(ratio, abs=1e-6)


def test_conll2000_slice():
    folder = shared_data("conll2000")
    train = read_conll(folder / "train.txt", inventory=None)[:800]
    test = read_conll(folder / "test.txt", inventory=None)[:400]
    model = CrfChunker(template="conll", c1=0.0, c2=1.0, max_iterations=80).fit(
        [s.sequence() for s in train], [list(s.labels) for s in train]
    )
    assert_viterbi_matches_crfsuite(model, [s.sequence() for s in test])


def test_not_a_crfsuite_model():
    model = CrfChunker()
    model.model_bytes_ = b"garbage"
    with pytest.raises(ModelError):
        crf_arrays(model)
