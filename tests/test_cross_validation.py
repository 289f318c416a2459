"""Folds: a deterministic partition over whole instructions, optionally grouped; pooled scores."""

import json

import numpy as np
import pytest
from conftest import OFFICE

from routekit.segment.corpus import read_corpus
from routekit.segment.cross_validation import cross_val_predict, cross_validate, fold_indices, make_front_end
from routekit.segment.plumbing.cli import main


def test_folds_partition_and_are_deterministic():
    a = fold_indices(100, 6, seed=3)
    assert len(a) == 6 and sorted(np.concatenate(a).tolist()) == list(range(100))
    assert {len(f) for f in a} <= {16, 17}
    b = fold_indices(100, 6, seed=3)
    assert all((x == y).all() for x, y in zip(a, b))
    c = fold_indices(100, 6, seed=4)
    assert any((x != y).any() for x, y in zip(a, c))


def test_grouped_folds_keep_groups_together():
    groups = ["a"] * 10 + ["b"] * 7 + ["c"] * 5 + ["d"] * 3
    folds = fold_indices(len(groups), 2, seed=0, groups=groups)
    for g in set(groups):
        # every member of a group lands in exactly one fold, and that fold holds all of them
        holding = [f for f in folds if any(groups[i] == g for i in f)]
        assert len(holding) == 1 and sum(groups[i] == g for i in holding[0]) == groups.count(g)
    seen = [{groups[i] for i in f} for f in folds]
    assert not (seen[0] & seen[1])
    # fewer groups than folds: one fold per group (leave-one-map-out)
    assert len(fold_indices(len(groups), 6, seed=0, groups=groups)) == 4


def test_fold_errors():
    with pytest.raises(ValueError, match="at least 2"):
        fold_indices(1, 6)
    with pytest.raises(ValueError, match="folds must be"):
        fold_indices(10, 1)


@pytest.fixture(scope="module")
def small_office():
    # every 9th instruction of the office corpus: 50 instructions on all three floors
    return read_corpus(OFFICE)[::9]


def test_cross_val_predict_tags_every_instruction_once(small_office):
    res = cross_val_predict(small_office, lambda: make_front_end("baseline"), folds=5, seed=0, progress=False)
    tested = np.concatenate([r.test for r in res])
    assert sorted(tested.tolist()) == list(range(len(small_office)))
    for r in res:
        assert [len(p) for p in r.predicted] == [len(small_office[i].tokens) for i in r.test]


def test_cv_result_shape_and_baseline_exact_is_null(small_office):
    base = cross_validate(small_office, "baseline", folds=3, progress=False)
    assert base["exact"] is None and set(base["overlap"]) == {"precision", "recall", "f1"}
    crf = cross_validate(small_office, "crf", folds=3, progress=False, max_iterations=30)
    assert list(crf) == ["front_end", "folds", "exact", "overlap"] and crf["folds"] == 3
    # the figures, derived apart from routekit's metric code: seqeval's conlleval-mode scores and its chunk reader
    # over the same folds' pooled predictions (cross_val_predict, the same seed)
    from seqeval.metrics import f1_score, precision_score, recall_score
    from seqeval.metrics.sequence_labeling import get_entities

    folds = cross_val_predict(
        small_office, lambda: make_front_end("crf", max_iterations=30), folds=3, seed=0, progress=False
    )
    gold = [list(small_office[i].labels) for r in folds for i in r.test]
    pred = [list(p) for r in folds for p in r.predicted]
    for key, score in (("precision", precision_score), ("recall", recall_score), ("f1", f1_score)):
        assert crf["exact"][key] == pytest.approx(100 * score(gold, pred), abs=0.01), key

    def found(these, those):  # chunks of `these` that share a token with a same-label chunk of `those`
        hits = total = 0
        for a, b in zip(these, those):
            ours, theirs = get_entities(a), get_entities(b)
            total += len(ours)
            hits += sum(any(t == u and s <= f2 and s2 <= f for u, s2, f2 in theirs) for t, s, f in ours)
        return hits, total

    (hp, tp), (hr, tr) = found(pred, gold), found(gold, pred)
    precision, recall = 100 * hp / tp, 100 * hr / tr
    assert crf["overlap"]["precision"] == pytest.approx(precision, abs=0.01)
    assert crf["overlap"]["recall"] == pytest.approx(recall, abs=0.01)
    assert crf["overlap"]["f1"] == pytest.approx(2 * precision * recall / (precision + recall), abs=0.01)


def test_group_by_map(small_office):
    res = cross_validate(small_office, "baseline", folds=6, group_by="map", progress=False)
    assert res["folds"] == 3


def test_cli_cv_is_deterministic_and_parallel(small_office, tmp_path, capsys):
    from routekit.segment.corpus import write_jsonl

    path = tmp_path / "small.jsonl"
    write_jsonl(small_office, path)
    args = ["segment", "cv", str(path), "--front-end", "crf", "--folds", "3", "--max-iterations", "20", "--json"]
    assert main(args + ["--jobs", "2"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(args + ["--jobs", "1"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out) == first
    assert "fold 3/3 done" in err  # progress on stderr
