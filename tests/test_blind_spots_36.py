"""Blind spots of issue 36 (item 4): edits of the science that left the whole suite green, each closed by a test on
a tiny fixture where the mistake changes the answer (expected values derived by hand, never read from what the code
prints). tests/benchmarks/deliberate_breaks.py applies each mistake and requires the test named there to fail.

(a) SAIL success: a single sentence's episode succeeds at the path's final *pose* (place and heading), a
paragraph's at its final place (the published criteria; backend's own criteria are checked in test_sail_protocol.py);
(b) the SAIL re-ranker's training candidates are decoded by a front end cross-fitted on *other* sentences (the
other training map, or the other half), never on the sentences decoded -- shared decodings or a fold's own;
(c) the Stata controls paired with what they claim to measure: the own-training figure on the fold's training
directions, and every swapped decoder row (receding-horizon included) decoding the partner's SDCs of its kind. The
swapped figures' scoring against the original and the partner's goal is checked in test_stata_transfer.py,
test_stata_model.py and test_stata_policy.py."""

from __future__ import annotations

import pytest
from test_follow_sail import _grid
from test_stata_decoder import floor_dir  # noqa: F401  (the hand-made floor with a third route)

from routekit.backend.maps import Pose
from routekit.follow.environments import SailEnvironment
from routekit.follow.evaluation import score_rollouts

NORTH, EAST, WEST, SOUTH = 90.0, 0.0, 180.0, 270.0

# -- (a) SAIL success: the final pose for a single sentence, the final place for a paragraph -----------------------

# On the plus grid (test_follow_sail._grid) the follower walks east from 0,0 to 2,0 and turns to face 2,-1: SAIL's
# heading 90 is east, 0 north (its y grows downward, so 2,-1 lies north of 2,0).
_PATH = "[(0, 0, 90), (1, 0, 90), (2, 0, 90), (2, 0, 0)]"


def _sail_corpus(tmp_path):
    """SingleSentence.xml and Paragraph.xml of one paragraph with one sentence, on the plus grid."""
    for name, ident in (("SingleSentence.xml", "1-1"), ("Paragraph.xml", "1")):
        (tmp_path / name).write_text(
            '<?xml version="1.0"?>\n<examples>\n'
            f'<example id="{ident}" map="plus"><instruction filename="t.txt">walk to the lamp hall and face it'
            f"</instruction><path>{_PATH}</path></example>\n</examples>\n"
        )
    return tmp_path


class _NoSdcs:  # success does not read the SDCs
    def predict(self, token_lists):
        return [[] for _ in token_lists]


def test_sail_single_sentences_succeed_at_the_final_pose_and_paragraphs_at_the_final_place(tmp_path):
    """The episodes ``policy eval --env sail`` scores: the sentence's goal is 2,0 facing north (the path's last
    pose), so ending at 2,0 facing east -- the right place, the wrong heading -- fails the sentence and passes the
    paragraph (the published paragraph criterion is the final place); one step away fails both."""
    from routekit.follow.environments import sail_episodes

    data, envs = _sail_corpus(tmp_path), {"plus": SailEnvironment(_grid())}
    ends = [Pose("2,0", NORTH), Pose("2,0", EAST), Pose("2,0", SOUTH), Pose("2,-1", NORTH), Pose("1,0", EAST)]
    (single,) = sail_episodes(data, envs, _NoSdcs(), task="single")
    (paragraph,) = sail_episodes(data, envs, _NoSdcs(), task="paragraph")
    ok, _ = score_rollouts(envs, [single] * len(ends), ends)
    assert ok == [True, False, False, False, False]
    ok, _ = score_rollouts(envs, [paragraph] * len(ends), ends)
    assert ok == [True, True, True, False, False]


# -- (b) the SAIL re-ranker's training candidates come from a front end cross-fitted on other sentences -----------


class _SeenCrf:
    """The real CRF, logging every sentence it computes features of after it was fit on that same sentence: a
    training candidate decoded in-sample (the CRF learned the sentence's own tags, so its candidates are too good,
    unlike a test sentence's)."""

    in_sample: list = []
    fits: list = []

    def __new__(cls, *a, **kw):
        from routekit.segment.crf import CrfChunker

        class Seen(CrfChunker):
            def fit(self, X, y, **k):
                out = super().fit(X, y, **k)
                self.seen_ = {tuple(x) for x in X}
                _SeenCrf.fits.append(len(self.seen_))
                return out

            def features(self, sequence):
                if tuple(sequence) in getattr(self, "seen_", ()):
                    _SeenCrf.in_sample.append(" ".join(sequence))
                return super().features(sequence)

        return Seen(*a, **kw)


@pytest.mark.parametrize("design", ["inner", "fixed"])
def test_no_front_end_decodes_a_sentence_it_was_fitted_on(tmp_path, design):
    """Every SAIL front end -- the folds' CRFs, the cross-fitting CRFs of each training map and the inner
    selection's halves -- decodes only sentences it was not fitted on: the re-ranker's training candidates come
    from a CRF fitted on the *other* training map (or the other half), as its test candidates come from one that
    never saw the test map. Checked on what the CRF is actually fitted on and asked to decode, not on the
    ``fit_ids`` the decoding records."""
    from test_sail_grounded import leak_data

    from routekit.backend.sail_eval import evaluate_sail

    _SeenCrf.in_sample, _SeenCrf.fits = [], []
    result = evaluate_sail(leak_data(tmp_path), "single", design=design, front_end=_SeenCrf, progress=False, jobs=1)
    assert "crf+grounded" in {r["front_end"] for r in result["rows"]}
    assert _SeenCrf.fits and _SeenCrf.in_sample == []


@pytest.mark.parametrize("design", ["inner", "fixed"])
def test_a_fold_trained_on_its_own_decodes_no_training_sentence_in_sample(tmp_path, design):
    """:func:`~routekit.backend.sail_reranker_training.grounded_training` without the shared decodings (a fold
    run on its own) cross-fits the same way: each training map's sentences decoded by a CRF of the other map,
    the inner selection's halves by a CRF of the other half."""
    from test_sail_grounded import leak_data

    from routekit.backend.sail import load_sail_maps, read_sail_examples
    from routekit.backend.sail_reranker_training import grounded_training

    data = leak_data(tmp_path)
    maps = load_sail_maps(data)
    train = [e for e in read_sail_examples(data / "SingleSentence.xml", maps) if e.map != "l" and e.tags]
    _SeenCrf.in_sample, _SeenCrf.fits = [], []
    grounded_training(train, maps, _SeenCrf, "unknown", design=design)
    assert _SeenCrf.fits and _SeenCrf.in_sample == []


# -- (c) the Stata controls: each paired with what it claims to measure -------------------------------------------


def test_the_own_training_figure_is_the_policy_on_its_folds_training_directions(floor_dir, monkeypatch):  # noqa: F811
    """``own_training_success`` (how far a policy is from its own training directions) rolls out each fold's
    policy on that fold's *training* directions: a stand-in that succeeds exactly on the directions the fold does
    not test prints 100 %; the fold's test directions in their place print 0 (start split: one fold)."""
    import routekit.follow.stata.evaluation as stata_evaluation
    from routekit.follow.stata.evaluation import evaluate_stata

    index = lambda e: int(e.id.split("/")[1])  # noqa: E731
    seen = []

    def stand_in(fold, config, envs, train, tests, params, keep_ends=False):
        tested = {index(e) for e in tests["main"]}
        out = {k: ([False] * len(v), [9.0] * len(v), [e.start for e in v]) for k, v in tests.items()}
        own = tests["self"]
        seen.append((tested, {index(e) for e in own}))
        out["self"] = ([index(e) not in tested for e in own], [0.0] * len(own), [e.start for e in own])
        return fold, config, out, [], False

    monkeypatch.setattr(stata_evaluation, "fold_config", stand_in)
    result = evaluate_stata(floor_dir, rounds=1, splits=0, progress=False, configs=["complete"])
    row = {r["config"]: r for r in result["rows"]}["complete"]
    assert seen and all(tested and own for tested, own in seen)
    assert row["own_training_success"] == 100.0


def test_the_decoder_rows_swapped_control_decodes_the_partners_words_from_the_own_start(monkeypatch):
    """Each swapped decoder row decodes the *partner's* SDCs of the row's kind (tagger's or gold) from the
    direction's own start, and its main rows the direction's own: a stand-in decoder that ends where the SDCs
    it reads name (one label per direction and kind) tells which it was given."""
    from types import SimpleNamespace

    from routekit.follow.stata import decoder_evaluation, receding

    def decoded(sdcs, start):
        return SimpleNamespace(end=(sdcs, start), start_heading=0.0, segments=[], decodes=1)

    decoder = SimpleNamespace(decode=lambda space, sdcs, start: decoded(sdcs, start))
    prior = SimpleNamespace(decode=lambda space, sdcs, start: decoded(("prior",) + sdcs, start))
    monkeypatch.setattr(receding, "follow_receding", lambda env, space, dec, sdcs, start, **kw: decoded(sdcs, start))
    sdcs_of, gold = (lambda i: ("tagged", i)), {3: ("gold", 3), 7: ("gold", 7)}
    ends = {row: {} for row in decoder_evaluation.DECODER_ROWS}
    ends.update({"swapped:" + row: {} for row in decoder_evaluation.SWAPPED_ROWS})
    d, detail = SimpleNamespace(index=3, start_region="A"), {}
    decoder_evaluation._known_map(None, decoder, prior, sdcs_of, gold, d, {3: 7}, ends, detail)
    decoder_evaluation._receding(None, None, decoder, sdcs_of, gold, d, {3: 7}, 1.0, ends, detail)
    assert {row: e[3] for row, e in ends.items()} == {
        "global-decoder": (("tagged", 3), "A"),
        "global-decoder+gold-sdcs": (("gold", 3), "A"),
        "global-decoder+prior": (("prior", "tagged", 3), "A"),
        "receding-horizon": (("tagged", 3), "A"),
        "receding-horizon+gold-sdcs": (("gold", 3), "A"),
        "swapped:global-decoder": (("tagged", 7), "A"),
        "swapped:global-decoder+gold-sdcs": (("gold", 7), "A"),
        "swapped:global-decoder+prior": (("prior", "tagged", 7), "A"),
        "swapped:receding-horizon": (("tagged", 7), "A"),
    }
