"""A user's own fitted sklearn_crfsuite.CRF and dict-feature function, through crf_arrays, the decoders,
cross-validation and compare."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

sklearn_crfsuite = pytest.importorskip("sklearn_crfsuite")

from conftest import ROOT

from routekit.backend.actions import bind
from routekit.backend.comparison import compare_front_ends
from routekit.backend.crf_scores import crf_arrays, sequence_scores, viterbi
from routekit.backend.decoding import constrained_viterbi, end_distribution, execute_tags, paper_viterbi
from routekit.backend.gold_paths import start_pose
from routekit.segment.crf import CrfChunker, DictFeatureChunker
from routekit.segment.cross_validation import complement, cross_validate, fold_indices
from routekit.segment.metrics import exact_match, overlap_match
from routekit.segment.plumbing.errors import ModelError


def word2features(tokens, i):
    """sklearn-crfsuite's tutorial style, with numeric values (weights other than 1) and a nested dict."""
    w = tokens[i]
    f = {
        "bias": 1.0,
        "word.lower()": w.lower(),
        "word.isdigit()": w.isdigit(),
        "position": i / len(tokens),
        "suffix": {"2": w[-2:].lower(), "3": w[-3:].lower()},
    }
    if i > 0:
        f["-1:word.lower()"] = tokens[i - 1].lower()
    else:
        f["BOS"] = True
    if i < len(tokens) - 1:
        f["+1:word.lower()"] = tokens[i + 1].lower()
    else:
        f["EOS"] = 2.5
    return f


def sent2features(tokens):
    return [word2features(tokens, i) for i in range(len(tokens))]


@pytest.fixture(scope="module")
def users_crf(office):
    """A CRF the user trained themselves on every other office instruction, the rest held out."""
    instructions, _ = office
    train, held_out = instructions[::2], instructions[1::2]
    crf = sklearn_crfsuite.CRF(algorithm="lbfgs", c1=0.1, c2=0.1, max_iterations=60)
    crf.fit([sent2features(list(i.tokens)) for i in train], [list(i.labels) for i in train])
    return crf, held_out


def test_arrays_of_a_fitted_sklearn_crfsuite_crf_give_its_own_labels(users_crf):
    crf, held_out = users_crf
    arrays = crf_arrays(crf)
    assert set(arrays.labels) == set(crf.classes_)
    for inst in held_out:
        feats = sent2features(list(inst.tokens))
        path, _ = viterbi(arrays.state_scores(feats), arrays.transitions)
        assert [arrays.labels[k] for k in path] == list(crf.predict_single(feats)), inst.id


def test_state_scores_weigh_dict_values(users_crf):
    crf, held_out = users_crf
    arrays = crf_arrays(crf)
    tokens = list(held_out[0].tokens)
    feats = sent2features(tokens)
    # by hand from sklearn-crfsuite's own coefficient table: sum of value * weight, nested keys joined by ":"
    coef = crf.state_features_
    expected = np.zeros((len(tokens), len(arrays.labels)))
    for j, f in enumerate(feats):
        flat = {}
        for k, v in f.items():
            if isinstance(v, dict):
                flat.update({f"{k}:{kk}:{vv}": 1.0 for kk, vv in v.items()})
            elif isinstance(v, str):
                flat[f"{k}:{v}"] = 1.0
            else:
                flat[k] = float(v)
        for y, label in enumerate(arrays.labels):
            expected[j, y] = sum(v * coef.get((a, label), 0.0) for a, v in flat.items())
    assert np.allclose(arrays.state_scores(feats), expected, atol=1e-5)  # the coefficient table has 6 decimals


def test_map_constrained_decoding_keeps_the_crfs_labels_where_the_map_allows(users_crf, office):
    crf, held_out = users_crf
    _, maps = office
    agree = repaired = 0
    for inst in held_out:
        go, start = bind(maps[inst.map]), start_pose(inst)
        own = list(crf.predict_single(sent2features(list(inst.tokens))))
        scores = sequence_scores(crf, list(inst.tokens), features=sent2features)
        (best,) = constrained_viterbi(*scores, start, go)
        assert execute_tags(best.tags, start, go) == best.end is not None
        if execute_tags(own, start, go) is not None:
            assert list(best.tags) == own, inst.id
            paper = paper_viterbi(*scores, start, go)
            assert list(paper.tags) == own, inst.id
            agree += 1
        else:
            repaired += 1
    assert agree > 150 and repaired > 0  # both kinds of instruction occur
    places, p_legal = end_distribution(*scores, start, go)  # the last instruction's end places
    assert 0 < p_legal <= 1 and sum(places.values()) == pytest.approx(1.0) and best.end.place in places


def test_a_wrapped_crf_is_a_front_end(office):
    instructions, _ = office
    items = instructions[::5]
    crf = sklearn_crfsuite.CRF(c1=0.1, c2=0.1, max_iterations=30)
    result = cross_validate(items, DictFeatureChunker(features=sent2features, crf=crf), folds=3, progress=False)
    assert result["front_end"] == "DictFeatureChunker"
    assert crf.tagger_ is None  # the user's CRF is cloned, never trained in place
    # the same folds by hand, with sklearn-crfsuite alone
    gold, pred = [], []
    for test in fold_indices(len(items), 3, seed=0):
        train = [items[i] for i in complement(len(items), test)]
        mine = sklearn_crfsuite.CRF(c1=0.1, c2=0.1, max_iterations=30)
        mine.fit([sent2features(list(i.tokens)) for i in train], [list(i.labels) for i in train])
        gold += [list(items[i].labels) for i in test]
        pred += [list(p) for p in mine.predict([sent2features(list(items[i].tokens)) for i in test])]
    assert result["exact"] == exact_match(gold, pred).to_json()
    assert result["overlap"] == overlap_match(gold, pred).to_json()


def test_compare_decodes_a_wrapped_crf_on_the_map(office):
    instructions, maps = office
    items = instructions[::5]
    front_end = DictFeatureChunker(features=sent2features, crf=sklearn_crfsuite.CRF(max_iterations=30))
    result = compare_front_ends(items, maps, folds=3, front_end=front_end, progress=False)
    rows = {r["front_end"]: r for r in result["rows"]}
    assert list(rows) == ["baseline", "crf", "crf+paper-viterbi", "crf+constrained"]
    assert rows["crf+constrained"]["follow_through"] >= rows["crf"]["follow_through"]
    plain = cross_validate(
        items,
        DictFeatureChunker(features=sent2features, crf=sklearn_crfsuite.CRF(max_iterations=30)),
        folds=3,
        progress=False,
    )
    assert rows["crf"]["exact"] == plain["exact"]  # compare's plain row is the front end's own predict


def test_routekits_crf_through_the_same_entry_points(office):
    instructions, maps = office
    model = CrfChunker(max_iterations=30).fit(
        [i.sequence() for i in instructions[::4]], [list(i.labels) for i in instructions[::4]]
    )
    inst = instructions[1]
    state, transitions, labels = sequence_scores(model, inst.sequence())
    path, _ = viterbi(state, transitions)
    assert [labels[k] for k in path] == model.predict_one(inst.sequence())


def test_unfitted_and_foreign_models():
    with pytest.raises(ModelError, match="not fitted"):
        crf_arrays(sklearn_crfsuite.CRF())
    with pytest.raises(ModelError, match="not fitted"):
        crf_arrays(DictFeatureChunker(features=sent2features))
    with pytest.raises(TypeError, match="not a CRFsuite model"):
        crf_arrays(object())
    crf = sklearn_crfsuite.CRF(max_iterations=5).fit([sent2features(["go", "left"])], [["B-GHL1", "I-GHL1"]])
    with pytest.raises(TypeError, match="features="):
        sequence_scores(crf, ["go", "left"])


def test_docs_example_runs():
    """The example of docs/decoding.md's "Bring your own CRF" (it was the README's)."""
    text = (ROOT / "docs" / "decoding.md").read_text(encoding="utf-8")
    section = text[text.index("## Bring your own CRF") :]
    block = section[section.index("```python\n") + len("```python\n") : section.index("\n```\n")]
    test = doctest.DocTestParser().get_doctest(block, {}, "docs: bring your own CRF", "docs/decoding.md", 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0 and runner.tries > 10
