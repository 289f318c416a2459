"""routekit's estimators follow scikit-learn's estimator contract (issue 35, item 4), so ``sklearn.base.clone`` and
``GridSearchCV`` work on them.

Each estimator is one :class:`Case` of :data:`CASES`: a factory for an estimator with some non-default parameters,
other values for ``set_params``, its training data and the fitted attributes two fits are compared on. Every test
is parametrized over :data:`CASES`, so adding an estimator is adding a case.

scikit-learn's ``check_parameters_default_constructible``, ``check_no_attributes_set_in_init``,
``check_get_params_invariance`` and ``check_set_params`` never fit, so they are called directly. The checks that
fit (``check_dont_overwrite_parameters``, ``check_estimators_overwrite_params``, ``check_fit_idempotent``, ...) do
not apply: they fit on numeric arrays ``X`` and these estimators fit on token sequences, environments and episodes,
or per-sentence candidate groups. :func:`test_fit_keeps_the_parameters_and_adds_only_fitted_attributes` and
:func:`test_a_clone_fitted_on_the_same_data_learns_the_same` check the same rules on each estimator's own data.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from conftest import OFFICE
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.metrics import make_scorer
from sklearn.model_selection import GridSearchCV
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)
from sklearn.utils.validation import check_is_fitted

from routekit.backend.maps import Pose
from routekit.backend.sail_grounded import FEATURES, GroundedReranker
from routekit.follow.dagger import DaggerTrainer
from routekit.follow.environments import Episode, OfficeEnvironment, SubGoal
from routekit.segment.corpus import read_corpus
from routekit.segment.crf import CrfChunker
from routekit.segment.metrics import exact_match
from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.sdc import Sdc, Span
from routekit.segment.sdc_tagger import SdcTagger

X = [
    ["take", "the", "first", "right"],
    ["enter", "the", "door", "ahead"],
    ["take", "the", "first", "left", "and", "enter", "the", "door", "ahead"],
    ["go", "left"],
]
Y = [
    ["B-GHR1", "I-GHR1", "I-GHR1", "I-GHR1"],
    ["B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ"],
    ["B-GHL1", "I-GHL1", "I-GHL1", "I-GHL1", "O", "B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ"],
    ["B-GHL1", "I-GHL1"],
]


def _crf_training(request) -> tuple:
    return X, Y


def _sdc_training(request) -> tuple:
    tokens = "walk through the door".split()
    sdcs = [Sdc(verb=Span(0, 1), spatial_relation=Span(1, 2), landmark=Span(2, 4))]
    return [tokens] * 3, [sdcs] * 3


def _named_sdc(verb: str, relation: str, landmark: str) -> Sdc:
    return Sdc(
        verb=Span(None, None, verb), spatial_relation=Span(None, None, relation), landmark=Span(None, None, landmark)
    )


def _dagger_training(request) -> tuple:
    """Two directions from S on the corridor floor (conftest.corridor_doc), with gold sub-goals."""
    env = OfficeEnvironment(request.getfixturevalue("corridor"), elevator_places=["S"])
    start = Pose("S", 90.0)
    episodes = [
        Episode("a", "corridor", start, (_named_sdc("enter", "left", "second door"),), (SubGoal("D103"),), "103"),
        Episode("b", "corridor", start, (_named_sdc("enter", "right", "first door"),), (SubGoal("D102"),), "102"),
    ]
    return {"corridor": env}, episodes


def _reranker_training(request) -> tuple:
    """Per sentence, five candidates' features and which of them succeed."""
    rng = np.random.default_rng(0)
    return ([(rng.normal(size=(5, len(FEATURES))), rng.random(5) < 0.4) for _ in range(30)],)


def _dagger_state(trainer: DaggerTrainer) -> dict:
    return {
        "w": trainer.policy_.w,
        "W": trainer.policy_.W,
        "t": trainer.policy_.t,
        "params": trainer.policy_.params,
        "features": trainer.features_.to_json(),
        "blocks": trainer.data_.blocks,
        "experts": trainer.data_.experts,
        "counts": trainer.data_.counts,
        "history": [{k: v for k, v in h.items() if "seconds" not in k} for h in trainer.history_],
    }


@dataclass(frozen=True)
class Case:
    """One estimator of the contract tests."""

    factory: Callable[[], Any]
    """An unfitted estimator, with some parameters away from their defaults."""
    other: dict
    """``set_params`` values that differ from the factory's."""
    training: Callable[[pytest.FixtureRequest], tuple]
    """``fit``'s positional arguments (the pytest request gives fixtures)."""
    state: Callable[[Any], dict]
    """The fitted attributes two fits on the same data must agree on."""
    bad: tuple[dict, str] | None
    """Parameters ``fit`` refuses before any work, and the message (a regex) naming the bad value."""


CASES = [
    pytest.param(
        Case(
            factory=lambda: CrfChunker(c2=0.3, max_iterations=20, template=["U00:%x[0,0]", "B"]),
            other={"c1": 0.0, "algorithm": "l2sgd", "template": "rich", "tag_scheme": "bioes"},
            training=_crf_training,
            state=lambda crf: {"model_bytes_": crf.model_bytes_, "classes_": crf.classes_},
            bad=({"tag_scheme": "bilou"}, "tag_scheme must be one of bio, bioes, got 'bilou'"),
        ),
        id="CrfChunker",
    ),
    pytest.param(
        Case(
            factory=lambda: SdcTagger(c1=0.2, max_iterations=15),
            other={"c2": 1.0, "max_iterations": None},
            training=_sdc_training,
            state=lambda tagger: {"crf_": tagger.crf_.model_bytes_, "params": tagger.crf_.get_params()},
            bad=None,  # no parameter of its own to check: its CRF checks c1, c2 and max_iterations
        ),
        id="SdcTagger",
    ),
    pytest.param(
        Case(
            factory=lambda: DaggerTrainer(rounds=2, seed=3, max_steps=30),
            other={"learner": "softmax", "lam": 1e-3, "jobs": 2, "progress": True},
            training=_dagger_training,
            state=_dagger_state,
            bad=({"schedule": "warm"}, "unknown schedule 'warm' \\(expected dagger, dagger-cold or supervised\\)"),
        ),
        id="DaggerTrainer",
    ),
    pytest.param(
        Case(
            factory=lambda: GroundedReranker(epochs=3, seed=1, dropped=("end words",)),
            other={"epochs": 7, "dropped": ("start pose", "wall words")},
            training=_reranker_training,
            state=lambda reranker: {"coef_": reranker.coef_, "n_sentences_": reranker.n_sentences_},
            bad=(
                {"dropped": ("colour words",)},
                "unknown feature group 'colour words'.*expected some of chunk landmarks",
            ),
        ),
        id="GroundedReranker",
    ),
]


def _assert_same(a, b, where: str = "") -> None:
    """Equal values, arrays compared element by element (recursively through dicts, lists and tuples)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)) and any(isinstance(x, (np.ndarray, dict, list, tuple)) for x in a):
        assert type(a) is type(b) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)
    else:
        assert a == b, where


def _fitted(case: Case, request):
    estimator = case.factory()
    return estimator, estimator.fit(*case.training(request))


@pytest.mark.parametrize("case", CASES)
def test_the_constructor_only_stores_its_parameters(case):
    name = type(case.factory()).__name__
    check_parameters_default_constructible(name, case.factory())
    check_no_attributes_set_in_init(name, case.factory())
    check_get_params_invariance(name, case.factory())
    check_set_params(name, case.factory())
    estimator = type(case.factory())(**case.other)
    assert all(getattr(estimator, k) is v for k, v in case.other.items())  # stored as given: no copy, no check


@pytest.mark.parametrize("case", CASES)
def test_set_params_round_trips(case):
    estimator = case.factory()
    given = estimator.get_params()
    assert estimator.set_params(**case.other) is estimator
    assert estimator.get_params() == {**given, **case.other}
    assert type(estimator)(**estimator.get_params()).get_params() == estimator.get_params()
    estimator.set_params(**given)
    assert estimator.get_params() == case.factory().get_params()


@pytest.mark.parametrize("case", CASES)
def test_a_clone_is_unfitted_with_equal_parameters(case, request):
    original, fitted = _fitted(case, request)
    assert fitted is original  # fit returns self
    check_is_fitted(fitted)
    copied = clone(fitted)
    assert copied is not fitted and type(copied) is type(fitted)
    assert copied.get_params() == fitted.get_params()
    assert not [k for k in vars(copied) if k.endswith("_")]
    with pytest.raises(NotFittedError):
        check_is_fitted(copied)


@pytest.mark.parametrize("case", CASES)
def test_fit_keeps_the_parameters_and_adds_only_fitted_attributes(case, request):
    estimator = case.factory()
    params = copy.deepcopy(estimator.get_params())
    public = {k for k in vars(estimator) if not k.startswith("_")}
    estimator.fit(*case.training(request))
    _assert_same(estimator.get_params(), params)
    added = {k for k in vars(estimator) if not k.startswith("_")} - public
    assert added and all(k.endswith("_") for k in added), added


@pytest.mark.parametrize("case", CASES)
def test_a_clone_fitted_on_the_same_data_learns_the_same(case, request):
    _, fitted = _fitted(case, request)
    again = clone(fitted).fit(*case.training(request))
    _assert_same(case.state(again), case.state(fitted))


@pytest.mark.parametrize("case", [c for c in CASES if c.values[0].bad is not None])
def test_fit_refuses_a_bad_parameter_before_any_work(case, request):
    params, message = case.bad
    estimator = case.factory().set_params(**params)
    with pytest.raises(ParameterError, match=message):
        estimator.fit(*case.training(request))


def test_fit_refuses_other_bad_parameters():
    with pytest.raises(ParameterError, match="algorithm must be one of lbfgs, l2sgd, ap, pa, arow, got 'magic'"):
        CrfChunker(algorithm="magic").fit(X, Y)
    with pytest.raises(ParameterError, match="unknown template preset 'fancy' \\(presets: paper, "):
        CrfChunker(template="fancy").fit(X, Y)
    with pytest.raises(ParameterError, match="epochs must be at least 1, got 0"):
        GroundedReranker(epochs=0).fit([])
    for params, message in (
        ({"rounds": 0}, "rounds must be at least 1, got 0"),
        ({"learner": "adam"}, "unknown learner 'adam' \\(expected one of subgradient, softmax\\)"),
        ({"config": "no-map"}, "unknown configuration 'no-map' \\(expected one of complete, "),
    ):
        with pytest.raises(ParameterError, match=message):
            DaggerTrainer(**params).fit({}, [])


def test_a_supervised_configuration_reads_no_schedule():
    """``config="supervised"`` always uses the supervised schedule, so ``schedule`` is not checked (as before)."""
    with pytest.raises(ParameterError, match="no training directions"):
        DaggerTrainer(config="supervised", schedule="warm").fit({}, [])


def test_the_policy_records_every_parameter_but_jobs_and_progress():
    trainer = DaggerTrainer(jobs=2, progress=True)
    assert set(trainer.get_params()) - set(trainer.policy_params()) == {"jobs", "progress"}
    assert list(trainer.policy_params())[:3] == ["rounds", "schedule", "config"]  # the policy file's order


def _exact_f1(gold, predicted) -> float:
    return exact_match(gold, predicted).f1


def test_grid_search_over_the_crf_chunker_scores_what_a_hand_made_search_does():
    instructions = read_corpus(OFFICE)[:24]
    X_office = [i.sequence() for i in instructions]
    y_office = [list(i.labels) for i in instructions]
    grid = {"c2": [0.01, 1.0]}
    search = GridSearchCV(
        CrfChunker(max_iterations=15), grid, scoring=make_scorer(_exact_f1), cv=2, error_score="raise"
    ).fit(X_office, y_office)
    assert search.best_params_["c2"] in grid["c2"]
    assert len(search.cv_results_["mean_test_score"]) == 2
    assert search.best_estimator_.get_params()["c2"] == search.best_params_["c2"]
    predicted = search.best_estimator_.predict(X_office[:3])
    assert [len(p) for p in predicted] == [len(x) for x in X_office[:3]]
    # the search's scores derived by hand: each c2 fitted on one half, scored on the other (cv=2 is unshuffled halves)
    by_hand = []
    for c2 in grid["c2"]:
        scores = []
        for test in (slice(0, 12), slice(12, 24)):
            train = [k for k in range(24) if k not in range(24)[test]]
            crf = CrfChunker(max_iterations=15, c2=c2).fit([X_office[k] for k in train], [y_office[k] for k in train])
            scores.append(exact_match(y_office[test], crf.predict(X_office[test])).f1)
        by_hand.append(np.mean(scores))
    assert search.cv_results_["mean_test_score"] == pytest.approx(by_hand)
    assert search.best_score_ == pytest.approx(max(by_hand))
    assert search.best_params_["c2"] == grid["c2"][int(np.argmax(by_hand))]
