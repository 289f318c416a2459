"""Table I's folds (follow.evaluation): no test direction reaches the policy's or the front end's training data.

The trainings themselves are replaced by recording stand-ins, so the tests see exactly what each fold would train
on and test on, in seconds."""

from __future__ import annotations

import pytest

import routekit.follow.evaluation as evaluation
import routekit.segment.crf as crf_module

from conftest import shared_data


class RecordingChunker:
    """Stands in for the CRF front end: records what it is fitted on, tags every token O."""

    fitted: list = []

    def __init__(self, **_):
        pass

    def fit(self, X, y):
        RecordingChunker.fitted.append([" ".join(x) for x in X])
        return self

    def predict(self, X):
        return [["O"] * len(x) for x in X]


def _capture_folds(monkeypatch) -> list:
    folds = []

    def fake_evaluate_folds(envs, given, **_):
        folds.extend(given)
        return [], {}

    monkeypatch.setattr(evaluation, "evaluate_folds", fake_evaluate_folds)
    return folds


def test_office_folds_hold_out_whole_floors(monkeypatch):
    from routekit.backend.cli import default_corpus
    from routekit.segment.corpus import read_corpus

    instructions = read_corpus(default_corpus())
    RecordingChunker.fitted = []
    monkeypatch.setattr(crf_module, "CrfChunker", RecordingChunker)
    folds = _capture_folds(monkeypatch)
    evaluation.evaluate_office(rounds=1, progress=False)
    assert [name for name, _, _ in folds] == ["floor-a", "floor-b", "floor-c"]
    for (name, train, tests), fitted in zip(folds, RecordingChunker.fitted):
        assert train and all(e.env != name for e in train)  # the policy trains on the other floors only
        for test in tests.values():
            assert test and all(e.env == name for e in test)
            assert not {e.id for e in test} & {e.id for e in train}
        # the front end that chunks the test directions is fitted on exactly the other floors' instructions
        assert sorted(fitted) == sorted(" ".join(i.tokens) for i in instructions if i.map != name)


def test_sail_folds_leave_one_map_out(monkeypatch):
    data = shared_data("sail")
    shared_data("stata8")

    class NoSdcs:
        def predict(self, token_lists):
            return [[] for _ in token_lists]

    monkeypatch.setattr(evaluation, "sail_tagger", lambda stata_dir: NoSdcs())
    folds = _capture_folds(monkeypatch)
    evaluation.evaluate_sail(data, stata_dir=None, task="paragraph", rounds=1, progress=False)
    assert sorted(name for name, _, _ in folds) == ["grid", "jelly", "l"]
    for name, train, tests in folds:
        assert train and all(e.env != name for e in train)
        assert tests["main"] and all(e.env == name for e in tests["main"])
    assert sum(len(t["main"]) for _, _, t in folds) == 706  # every paragraph tested once, none dropped
