"""Table I's folds (follow.evaluation): no test direction reaches the policy's or the front end's training data.

The trainings themselves are replaced by recording stand-ins, so the tests see exactly what each fold would train
on and test on, in seconds."""

from __future__ import annotations

from conftest import shared_data

import routekit.follow.evaluation as evaluation
import routekit.segment.crf as crf_module
from routekit.follow.chunking_selection import SELECTION_ROW


class RecordingChunker:
    """Stands in for the CRF front end: records what it is fitted on, tags every token O."""

    fitted: list = []

    def __init__(self, **_):
        pass

    def fit(self, X, y):
        self.seen = [" ".join(x) for x in X]
        RecordingChunker.fitted.append(self.seen)
        return self

    def predict(self, X):
        return [["O"] * len(x) for x in X]


def _capture_folds(monkeypatch, params: dict | None = None) -> list:
    folds = []

    def fake_evaluate_folds(envs, given, **kwargs):
        folds.extend(given)
        if params is not None:
            params.update(kwargs.get("fold_params") or {})
        return [], {}

    monkeypatch.setattr(evaluation, "evaluate_folds", fake_evaluate_folds)
    return folds


# made-up inner successes (train map, validation map) -> {passes: success}: on the pairs that avoid floor-a the
# best is 5 passes, on those that avoid floor-b it is 20, on those that avoid floor-c it is 2; including the test
# floor's pairs would change every choice (their 10 passes dominate)
_FAKE_INNER = {
    ("floor-b", "floor-c"): {2: 0.1, 5: 0.9, 10: 0.5, 20: 0.2},
    ("floor-c", "floor-b"): {2: 0.1, 5: 0.9, 10: 0.5, 20: 0.2},
    ("floor-a", "floor-c"): {2: 0.2, 5: 0.1, 10: 0.5, 20: 0.9},
    ("floor-c", "floor-a"): {2: 0.2, 5: 0.1, 10: 0.5, 20: 0.9},
    ("floor-a", "floor-b"): {2: 0.9, 5: 0.2, 10: 0.5, 20: 0.1},
    ("floor-b", "floor-a"): {2: 0.9, 5: 0.2, 10: 0.5, 20: 0.1},
}


def _fake_inner_pair(calls: list):
    def inner(envs, train, validate, g, epochs, rounds, seed):
        assert {e.env for e in train} == {g}  # trains on one floor's directions only
        assert g not in validate and all({e.env for e in eps} == {h} for h, eps in validate.items())
        calls.append((g, tuple(sorted(validate)), epochs))
        return g, epochs, {h: _FAKE_INNER[(g, h)][epochs] + 0.6 * (epochs == 10) for h in validate}

    return inner


def test_inner_epoch_selection_never_reads_the_folds_test_floor(monkeypatch):
    from routekit.backend.cli import default_corpus
    from routekit.follow.environments import office_environments, office_episodes
    from routekit.segment.corpus import read_corpus

    instructions = read_corpus(default_corpus())
    envs = office_environments(instructions=instructions)
    by_floor = {f: office_episodes([i for i in instructions if i.map == f], envs) for f in sorted(envs)}
    calls: list = []
    monkeypatch.setattr(evaluation, "_inner_pair", _fake_inner_pair(calls))
    sel = evaluation.inner_epoch_selection(envs, by_floor, progress=False)
    assert len(calls) == 3 * len(evaluation.EPOCH_CANDIDATES)
    assert {f: sel[f]["chosen"] for f in by_floor} == {"floor-a": 10, "floor-b": 10, "floor-c": 10}
    # without the +0.6 bonus on 10 passes, each fold's own pairs decide
    monkeypatch.setattr(
        evaluation,
        "_inner_pair",
        lambda envs, train, validate, g, e, r, s: (g, e, {h: _FAKE_INNER[(g, h)][e] for h in validate}),
    )
    sel = evaluation.inner_epoch_selection(envs, by_floor, progress=False)
    assert {f: sel[f]["chosen"] for f in by_floor} == {"floor-a": 5, "floor-b": 20, "floor-c": 2}
    assert sel["floor-a"]["inner_success"]["5"] == 90.0


def test_office_eval_uses_each_folds_inner_choice(monkeypatch):
    monkeypatch.setattr(
        evaluation,
        "_inner_pair",
        lambda envs, train, validate, g, e, r, s: (g, e, {h: _FAKE_INNER[(g, h)][e] for h in validate}),
    )
    monkeypatch.setattr(crf_module, "CrfChunker", RecordingChunker)
    params: dict = {}
    _capture_folds(monkeypatch, params)
    out = evaluation.evaluate_office(rounds=1, progress=False)
    assert params == {"floor-a": {"epochs": 5}, "floor-b": {"epochs": 20}, "floor-c": {"epochs": 2}}
    assert out["epoch_selection"]["floor-b"]["chosen"] == 20 and "floor-a 5" in out["protocol"]


def test_office_folds_hold_out_whole_floors(monkeypatch):
    from routekit.backend.cli import default_corpus
    from routekit.segment.corpus import read_corpus

    instructions = read_corpus(default_corpus())
    RecordingChunker.fitted = []
    monkeypatch.setattr(crf_module, "CrfChunker", RecordingChunker)
    folds = _capture_folds(monkeypatch)
    evaluation.evaluate_office(rounds=1, progress=False, epochs=2)
    assert [name for name, _, _ in folds] == ["floor-a", "floor-b", "floor-c"]
    for (name, train, tests), fitted in zip(folds, RecordingChunker.fitted):
        assert train and all(e.env != name for e in train)  # the policy trains on the other floors only
        selection = tests.pop(f"row:{SELECTION_ROW}")
        for test in tests.values():
            assert test and all(e.env == name for e in test)
            assert not {e.id for e in test} & {e.id for e in train}
        # the chunking-selection row follows the test floor and trains its selector on the training floors
        assert {i.map for i in selection.test} == {name}
        assert sorted(f for f, _ in selection.training) == sorted({e.env for e in train})
        assert {i.id for _, insts in selection.training for i in insts} == {e.id for e in train}
        assert selection.crf.seen is fitted  # the fold's front end, the one that chunks "main"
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
