"""TemplateTagger (column values to attribute ids, numpy state scores, batched Viterbi) against CRFsuite's tagger.

Every label must be CRFsuite's own: CRFsuite tags ``ItemSequence``s of the template's attribute strings, routekit
never builds them. Checked on the office corpus, a CoNLL-2000 slice, templates whose values contain their own
separators, exact ties, and, for the Viterbi alone, against a line-by-line transcription of ``crf1dc_viterbi``.
"""

from __future__ import annotations

import itertools

import numpy as np
import pycrfsuite
from conftest import OFFICE, shared_data

from routekit.segment.corpus import read_conll, read_corpus
from routekit.segment.crf import CrfChunker, as_columns
from routekit.segment.crfsuite_model import read_crfsuite_model
from routekit.segment.tagging import TemplateTagger, batch_viterbi


def crfsuite_tags(model, X):
    tagger = model.tagger_
    return [tagger.tag(pycrfsuite.ItemSequence(model.features(x))) if len(x) else [] for x in X]


def both_paths(model, X):
    """Tags from the dense and the sparse state-score paths, both required to equal CRFsuite's."""
    weights = read_crfsuite_model(model.model_bytes_)
    want = crfsuite_tags(model, X)
    for max_dense in (1 << 25, 0):
        tagging = TemplateTagger(model.compiled_template(), weights, max_dense=max_dense)
        assert (tagging._dense is None) == (max_dense == 0)
        for batch in (4096, 3):
            assert tagging.tag((as_columns(x) for x in X), batch=batch) == want
    return want


def crf1dc_viterbi(state, trans):
    """CRFsuite's crf1dc_viterbi, transcribed loop for loop (strict ``<``: the first maximum wins)."""
    T, L = state.shape
    score = np.zeros((T, L))
    back = np.zeros((T, L), dtype=int)
    score[0] = state[0]
    for t in range(1, T):
        for j in range(L):
            best, arg = -np.inf, -1
            for i in range(L):
                s = score[t - 1, i] + trans[i, j]
                if best < s:
                    best, arg = s, i
            back[t, j] = arg
            score[t, j] = best + state[t, j]
    labels = [0] * T
    best = -np.inf
    for i in range(L):
        if best < score[T - 1, i]:
            best, labels[T - 1] = score[T - 1, i], i
    for t in range(T - 1, 0, -1):
        labels[t - 1] = back[t, labels[t]]
    return labels


def test_batch_viterbi_matches_crfsuite_loops_with_ties():
    rng = np.random.default_rng(0)
    for _ in range(30):
        lengths = list(rng.integers(0, 7, size=rng.integers(1, 6)))
        L = int(rng.integers(1, 5))
        state = rng.integers(-2, 3, size=(sum(lengths), L)).astype(float)  # small integers: many exact ties
        trans = rng.integers(-1, 2, size=(L, L)).astype(float)
        got = batch_viterbi(state, trans, lengths)
        pos = 0
        for n in lengths:
            if n:
                assert got[pos : pos + n].tolist() == crf1dc_viterbi(state[pos : pos + n], trans)
            pos += n


def test_office_corpus_tags_equal_crfsuite():
    corpus = read_corpus(OFFICE)
    train = corpus[0::2]
    for template in ("paper", "rich"):
        model = CrfChunker(template=template, max_iterations=40).fit(
            [i.sequence() for i in train], [list(i.labels) for i in train]
        )
        held = [i.sequence() for i in corpus[1::2]] + [[]]
        want = both_paths(model, held)
        assert model.predict(held) == want  # a call of over COMPILE_AFTER_TOKENS tokens: the compiled path
        assert model._tagging is not None


def test_conll_slice_tags_equal_crfsuite():
    train = read_conll(shared_data("conll2000") / "train.txt", inventory=None)[:400]
    test = read_conll(shared_data("conll2000") / "test.txt", inventory=None)[:300]
    model = CrfChunker(template="conll", c1=0, c2=1, max_iterations=30).fit(
        [s.sequence() for s in train], [list(s.labels) for s in train]
    )
    both_paths(model, [s.sequence() for s in test])


def test_values_holding_the_separators_parse_every_way():
    """Tokens with ``/``, ``//`` and ``!`` in them, lines joining values with those, with nothing, and ending in a
    literal: an attribute string several value tuples make is found from each of them."""
    template = [
        "U00:",
        "U01:%x[0,0]",
        "U02:%x[-1,0]/%x[0,0]",
        "U03:%x[0,0]%x[1,0]",
        "U04:%x[0,0]//%x[1,0]!",
        "U05:%x[0,lower]/%x[0,pos]/%x[1,suffix2]",
        "B",
    ]
    words = ["a", "a/", "/b", "a//", "b!", "//", "c", "a/b"]
    rng = np.random.default_rng(1)
    X = [
        [(str(w), str(p)) for w, p in zip(rng.choice(words, n), rng.choice(["N/N", "V", "/"], n))]
        for n in rng.integers(1, 6, size=60)
    ]
    y = [[("B-" if k == 0 else "I-") + "GHR1" if rng.random() < 0.5 else "B-EDSZ" for k in range(len(x))] for x in X]
    y = [["B-EDSZ" if t == "I-GHR1" and (k == 0 or s[k - 1] == "B-EDSZ") else t for k, t in enumerate(s)] for s in y]
    model = CrfChunker(template=template, max_iterations=30).fit(X, y)
    unseen = [list(itertools.islice(itertools.cycle(X[k] + X[k + 1]), 7)) for k in range(0, 50, 5)]
    both_paths(model, X + unseen)


def test_exact_ties_go_to_crfsuites_label():
    """A token of unknown words only ties every label (its state scores are all 0); both taggers must break the
    tie as CRFsuite does (its lowest label id). Ties inside the recursion: the transcription test above."""
    corpus = read_corpus(OFFICE)
    model = CrfChunker(template=["U1:%x[0,0]", "U2:%x[-1,0]/%x[0,0]", "B"], max_iterations=30).fit(
        [i.sequence() for i in corpus[:30]], [list(i.labels) for i in corpus[:30]]
    )
    X = [i.sequence() for i in corpus[30:130]] + [["qqq"], ["qqq", "zzz"]]
    tagging = model.tagging_
    ids, _ = tagging.attribute_ids([as_columns(x) for x in X])
    state = tagging.state_scores(ids)
    assert not state[-3:].any() and state[:-3].any()  # "qqq", "qqq zzz": every label ties
    assert both_paths(model, X) == model.predict(X)


def test_small_calls_use_crfsuite_until_compiled():
    corpus = read_corpus(OFFICE)
    model = CrfChunker(max_iterations=20).fit(
        [i.sequence() for i in corpus[:60]], [list(i.labels) for i in corpus[:60]]
    )
    one = [corpus[70].sequence()]
    assert model.predict(one) == crfsuite_tags(model, one) and model._tagging is None
    _ = model.tagging_
    assert model.predict(one) == crfsuite_tags(model, one)
