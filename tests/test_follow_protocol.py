"""Table I's folds (follow.evaluation): no test direction reaches the policy's or the front end's training data.

The trainings themselves are replaced by recording stand-ins, so the tests see exactly what each fold would train
on and test on, in seconds."""

from __future__ import annotations

import pytest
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


# -- configurations validated up front (issue 35, item 2): an unknown name fails before any corpus is read or any
# policy trained, with one line naming the bad value and the valid ones


def _no_work(monkeypatch):
    """Make every first expensive step of the office and SAIL evaluations fail the test if it is reached."""
    import routekit.backend.sail as sail
    import routekit.segment.corpus as corpus

    def reached(*args, **kwargs):
        raise AssertionError("the evaluation started work before validating its configuration")

    monkeypatch.setattr(corpus, "read_corpus", reached)  # the office corpus
    monkeypatch.setattr(sail, "read_sail_examples", reached)  # the SAIL corpus
    monkeypatch.setattr(evaluation, "sail_tagger", reached)  # the SAIL SDC tagger's training
    monkeypatch.setattr(evaluation, "fold_config", reached)  # any fold's training
    monkeypatch.setattr(evaluation, "inner_epoch_selection", reached)


def _one_line_naming(error, bad: str, valid) -> None:
    message = str(error.value)
    assert "\n" not in message and repr(bad) in message
    assert all(v in message for v in valid), message


_BAD_SETTINGS = [
    ({"configs": ["complete", "no-landmarks"]}, "no-landmarks", "EVALUATED_CONFIGS"),
    ({"configs": ["supervised", ""]}, "", "EVALUATED_CONFIGS"),
    ({"learner": "adam"}, "adam", ("subgradient", "softmax")),
    ({"schedule": "warm"}, "warm", ("dagger", "dagger-cold", "supervised")),
]


@pytest.mark.parametrize(("settings", "bad", "valid"), _BAD_SETTINGS)
def test_office_eval_refuses_an_unknown_setting_before_any_work(monkeypatch, settings, bad, valid):
    from routekit.segment.plumbing.errors import ParameterError

    _no_work(monkeypatch)
    with pytest.raises(ParameterError) as error:
        evaluation.evaluate_office(rounds=1, progress=False, **settings)
    _one_line_naming(error, bad, evaluation.EVALUATED_CONFIGS if valid == "EVALUATED_CONFIGS" else valid)


def test_office_eval_refuses_passes_that_are_not_a_number_before_any_work(monkeypatch):
    from routekit.segment.plumbing.errors import ParameterError

    _no_work(monkeypatch)
    with pytest.raises(ParameterError) as error:
        evaluation.evaluate_office(rounds=1, progress=False, epochs="many")
    _one_line_naming(error, "many", ("inner",))


@pytest.mark.parametrize(
    ("settings", "bad", "valid"),
    [({"task": "sentences"}, "sentences", ("single", "paragraph", "both")), *_BAD_SETTINGS],
)
def test_sail_eval_refuses_an_unknown_setting_before_any_work(monkeypatch, tmp_path, settings, bad, valid):
    from routekit.segment.plumbing.errors import ParameterError

    _no_work(monkeypatch)
    with pytest.raises(ParameterError) as error:
        evaluation.evaluate_sail(tmp_path, stata_dir=tmp_path, rounds=1, progress=False, **settings)
    _one_line_naming(error, bad, evaluation.EVALUATED_CONFIGS if valid == "EVALUATED_CONFIGS" else valid)


def test_sail_episodes_refuse_an_unknown_task_before_reading_or_tagging(monkeypatch, tmp_path):
    from routekit.follow.environments import SAIL_TASKS, sail_episodes
    from routekit.segment.plumbing.errors import ParameterError

    _no_work(monkeypatch)

    class Untouched:
        def predict(self, token_lists):
            raise AssertionError("tagged before the task was validated")

    with pytest.raises(ParameterError) as error:
        sail_episodes(tmp_path, {}, Untouched(), task="both")
    _one_line_naming(error, "both", SAIL_TASKS)


def test_fold_evaluation_refuses_an_unknown_configuration_before_training(monkeypatch):
    from routekit.segment.plumbing.errors import ParameterError

    _no_work(monkeypatch)
    with pytest.raises(ParameterError) as error:
        evaluation.evaluate_folds({}, [("f", [], {"main": []})], configs=("complete", "random"), progress=False)
    _one_line_naming(error, "random", evaluation.EVALUATED_CONFIGS)


def test_every_accepted_configuration_is_one_the_folds_can_run():
    from routekit.follow.features import ABLATIONS

    assert set(evaluation.EVALUATED_CONFIGS) == set(ABLATIONS) | {"random-destination"}
    assert evaluation.EVALUATED_CONFIGS[: len(evaluation.CONFIGS)] == evaluation.CONFIGS


@pytest.mark.parametrize("env", ["office", "sail"])
def test_policy_eval_reports_an_unknown_configuration_in_one_line_before_any_work(monkeypatch, tmp_path, capsys, env):
    from routekit.segment.plumbing.cli import main

    _no_work(monkeypatch)
    # the SAIL data directories' layout is checked first (cheap), then the configurations, before any work
    data = ["--data", str(shared_data("sail")), "--stata", str(shared_data("stata8"))] if env == "sail" else []
    assert main(["policy", "eval", "--env", env, *data, "--configs", "complete,no-landmarks", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "'no-landmarks'" in err
    assert all(c in err for c in evaluation.EVALUATED_CONFIGS)
