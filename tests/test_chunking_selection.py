"""The office chunking-selection row (follow.chunking_selection): k-best chunkings, no test floor in the selector's
or the front ends' training data, the reported figure is the chosen candidate's, and candidate 0 is Table I's
``complete`` rollout."""

from __future__ import annotations

import numpy as np
import pytest

import routekit.follow.chunking_selection as selection
import routekit.follow.evaluation as evaluation
import routekit.segment.crf as crf_module
from routekit.backend.cli import default_corpus
from routekit.segment.corpus import read_corpus
from routekit.segment.plumbing.cli import main


@pytest.fixture(scope="module")
def office():
    from routekit.follow.environments import office_environments

    instructions = read_corpus(default_corpus())
    return instructions, office_environments(instructions=instructions)


def _crf(instructions):
    return crf_module.CrfChunker().fit([i.sequence() for i in instructions], [list(i.labels) for i in instructions])


def test_kbest_chunkings_are_distinct_best_first_and_start_with_the_crfs_labelling(office):
    instructions, _ = office
    crf = _crf([i for i in instructions if i.map != "floor-a"][::3])
    test = [i for i in instructions if i.map == "floor-a"][:25]
    predicted = crf.predict([i.sequence() for i in test])
    for inst, best in zip(test, predicted):
        got = selection.kbest_chunkings(crf, inst.tokens, k=5)
        assert 1 < len(got) <= 5
        tags = [t for t, _ in got]
        assert len(set(tags)) == len(tags) and all(len(t) == len(inst.tokens) for t in tags)
        scores = [s for _, s in got]
        assert scores == sorted(scores, reverse=True)
        assert list(tags[0]) == list(best)
    with pytest.raises(ValueError):
        selection.kbest_chunkings(crf, test[0].tokens, k=0)


def test_candidate_zero_is_the_complete_rows_rollout(office):
    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.environments import office_episodes

    instructions, envs = office
    train = [i for i in instructions if i.map != "floor-b"][::10]
    test = [i for i in instructions if i.map == "floor-b"][:20]
    trainer = DaggerTrainer(rounds=1, epochs=1).fit(envs, office_episodes(train, envs))
    crf = _crf(train)
    params = trainer._rollout_params()
    got = selection.follow_candidates(
        envs, test, crf, trainer.features_, trainer.policy_, k=3, seed=trainer.seed, **params
    )
    episodes = office_episodes(test, envs, tagger=crf)
    ok, err = evaluation.score_rollouts(
        envs,
        episodes,
        evaluation.follow_all(envs, episodes, trainer.features_, trainer.policy_, seed=trainer.seed, **params),
    )
    assert [bool(g.success[0]) for g in got] == ok
    assert [float(g.error[0]) for g in got] == pytest.approx(err)
    for g in got:
        assert g.features.shape == (len(g.success), len(selection.SELECTOR_FEATURES))
        assert g.features[0, 0] == 0 and (g.features[:, 0] <= 1e-9).all()  # CRF score gap to the best chunking
        assert g.features[:, 9].tolist() == [1.0] + [0.0] * (len(g.success) - 1)  # first_chunking


class _RecordingChunker:
    """Records the token strings each CRF is fitted on; decodes nothing (follow_candidates is replaced too)."""

    def __init__(self, **_):
        self.seen = None

    def fit(self, X, y):
        self.seen = {" ".join(x) for x in X}
        return self


def test_selection_never_reads_the_test_floor_and_reports_the_chosen_candidate(office, monkeypatch):
    instructions, envs = office
    floors = {f: tuple(i for i in instructions if i.map == f)[:12] for f in ("floor-a", "floor-b", "floor-c")}
    text = {" ".join(i.tokens): i.map for i in instructions}
    calls = []

    def fake_follow(envs, insts, crf, features, policy, *, k, seed, **params):
        crf_floors = {text[t] for t in crf.seen}
        calls.append(({i.map for i in insts}, crf_floors))
        out = []
        for n, inst in enumerate(insts):  # column 1 marks the candidate that succeeds: 0, 1 or 2 in turn
            x = np.zeros((k, len(selection.SELECTOR_FEATURES)))
            good = n % 3
            x[good, 1] = 1.0
            x[:, 0] = -np.arange(k)
            out.append(
                selection.CandidateRollouts(
                    inst.id, x, np.arange(k) == good, np.where(np.arange(k) == good, 0.0, 10.0 + np.arange(k))
                )
            )
        return out

    fitted = []
    real_fit = selection.ChunkingSelector.fit

    def recording_fit(self, groups):
        fitted.append({g.direction for g in groups})
        return real_fit(self, groups)

    monkeypatch.setattr(crf_module, "CrfChunker", _RecordingChunker)
    monkeypatch.setattr(selection, "follow_candidates", fake_follow)
    monkeypatch.setattr(selection.ChunkingSelector, "fit", recording_fit)

    class Trainer:
        features_ = policy_ = None
        seed = 0

        def _rollout_params(self):
            return {}

    front_end = _RecordingChunker().fit([i.tokens for f in ("floor-a", "floor-b") for i in floors[f]], None)
    spec = selection.ChunkingSelectionTest(
        floors["floor-c"], (("floor-a", floors["floor-a"]), ("floor-b", floors["floor-b"])), front_end, k=4
    )
    ok, err, details = spec.follow(envs, Trainer())
    # selector rows: each training floor chunked by a CRF fitted on the other training floor only; test
    # directions chunked by the fold's front end; no CRF ever sees the test floor
    assert calls == [({"floor-a"}, {"floor-b"}), ({"floor-b"}, {"floor-a"}), ({"floor-c"}, {"floor-a", "floor-b"})]
    test_ids = {i.id for i in floors["floor-c"]}
    assert fitted and all(not (ids & test_ids) for ids in fitted)
    assert fitted[0] == {i.id for f in ("floor-a", "floor-b") for i in floors[f]}
    # the figure is the chosen candidate's: the selector learns column 1, so every test direction succeeds
    assert ok == [True] * 12 and err == [0.0] * 12
    assert details["first_chunking"] == pytest.approx(100 * 4 / 12, abs=0.01)  # candidate 0 is good every third
    assert details["oracle"] == 100.0 and details["k"] == 4
    assert set(details["training_floors"]) == {"floor-a", "floor-b"}


def test_selector_needs_both_outcomes():
    group = selection.CandidateRollouts("d", np.zeros((3, 2)), np.zeros(3, dtype=bool), np.zeros(3))
    with pytest.raises(ValueError, match="reach the goal and candidates that do not"):
        selection.ChunkingSelector().fit([group])


def test_a_row_test_set_becomes_its_own_row_after_the_oracle(monkeypatch):
    def fake_fold_config(fold, config, envs, train, tests, params, keep_ends=False):
        out = {"main": ([True, False], [0.0, 2.0])}
        if config == "complete":
            out["oracle"] = ([True, True], [0.0, 0.0])
            out["row:complete+x"] = ([True], [1.0], {"note": fold})
        return fold, config, out, [], False

    monkeypatch.setattr(evaluation, "fold_config", fake_fold_config)
    rows, history = evaluation.evaluate_folds(
        {}, [("f1", [], {}), ("f2", [], {})], configs=("complete", "supervised"), progress=False
    )
    assert [r["config"] for r in rows] == ["complete", "supervised", "complete+gold-chunks", "complete+x"]
    assert rows[-1]["success"] == 100.0 and rows[-1]["n"] == 2 and rows[-1]["mean_error_m"] == 1.0
    assert history["complete+x"] == {"f1": {"note": "f1"}, "f2": {"note": "f2"}}


def test_kbest_option_is_for_office_eval_only(capsys, tmp_path):
    # an existing --data directory: paths are checked before the options' combination
    assert main(["policy", "eval", "--env", "sail", "--data", str(tmp_path), "--kbest", "3"]) == 2
    assert "--kbest is for `policy eval --env office`" in capsys.readouterr().err
    assert main(["policy", "eval", "--env", "office", "--kbest", "-1"]) == 2


def test_one_outcome_rows_fall_back_to_the_first_chunking():
    spec = selection.ChunkingSelectionTest((), (), None)
    misses = [selection.CandidateRollouts("d", np.eye(3), np.zeros(3, dtype=bool), np.ones(3))]
    assert spec._chooser(misses)(misses[0]) == 0
    mixed = [selection.CandidateRollouts("d", np.eye(3), np.array([False, False, True]), np.ones(3))] * 4
    assert spec._chooser(mixed)(mixed[0]) == 2
