"""The global decoder keeps scikit-learn's estimator contract (issue 35): ``get_params`` / ``set_params``, a constructor
that stores its parameters unchanged, ``sklearn.base.clone`` giving an unfitted copy with equal parameters."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import (
    check_get_params_invariance,
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
    check_set_params,
)
from sklearn.utils.validation import check_is_fitted
from test_stata_decoder import floor_dir  # noqa: F401  (the hand-made floor with a third route)

from routekit.follow.stata import GlobalDecoder as exported
from routekit.follow.stata.decoder import GlobalDecoder
from routekit.follow.stata.environment import stata_environment
from routekit.follow.stata.feature_names import FEATURES
from routekit.follow.stata.space import decoder_space
from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.stata import gold_annotator, load_stata_floor

PARAMS = {"epochs": 3, "learner": "perceptron", "l2": 30.0, "lexicon": False, "learn": "landmark", "seed": 7}


def _fitted() -> GlobalDecoder:
    """A fitted decoder without a floor: the JSON a model file keeps."""
    doc = {"params": PARAMS, "vocabulary": {"v:go": 1}, "weights": [[0.5] * len(FEATURES)] * 2, "lexicon": []}
    return GlobalDecoder.from_json(doc)


def test_the_package_exports_the_decoder():
    assert exported is GlobalDecoder


def test_the_constructor_stores_every_parameter_unchanged():
    default = GlobalDecoder().get_params()
    decoder = GlobalDecoder(**PARAMS)
    assert decoder.get_params() == {**default, **PARAMS}
    assert all(getattr(decoder, k) is v for k, v in decoder.get_params().items())
    assert not [k for k in vars(decoder) if k.endswith("_")]  # nothing fitted before fit


def test_clone_gives_an_unfitted_decoder_with_equal_parameters():
    fitted = _fitted()
    assert hasattr(fitted, "weights_")
    copy = clone(fitted)
    assert type(copy) is GlobalDecoder and copy is not fitted
    assert copy.get_params() == fitted.get_params() == {**GlobalDecoder().get_params(), **PARAMS}
    assert not [k for k in vars(copy) if k.endswith("_")]
    assert clone(GlobalDecoder(**PARAMS)).get_params(deep=True) == GlobalDecoder(**PARAMS).get_params(deep=False)


def test_get_params_round_trips_through_set_params():
    source = GlobalDecoder(**PARAMS)
    target = GlobalDecoder()
    assert target.set_params(**source.get_params()) is target
    assert target.get_params() == source.get_params()
    with pytest.raises(ParameterError, match="unknown decoder parameter 'epoch' .*epochs"):
        target.set_params(epoch=1)


def test_scikit_learn_s_own_checks_of_the_constructor_pass():
    for check in (
        check_parameters_default_constructible,
        check_no_attributes_set_in_init,
        check_get_params_invariance,
        check_set_params,
    ):
        check("GlobalDecoder", GlobalDecoder(**PARAMS))


def test_fit_returns_self_keeps_the_parameters_and_a_clone_fitted_again_learns_the_same(floor_dir):
    env = stata_environment(floor_dir)
    space = decoder_space(env)
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations[gold_annotator(floor)]
    data = [(gold[i], floor.directions[i].start_region, floor.directions[i].goal_region) for i in sorted(gold)]
    decoder = GlobalDecoder(epochs=1, learner="perceptron")
    params = decoder.get_params()
    with pytest.raises(NotFittedError):
        check_is_fitted(decoder)
    assert decoder.fit(space, data) is decoder
    check_is_fitted(decoder)
    assert decoder.get_params() == params
    assert {k for k in vars(decoder) if not k.startswith("_")} - set(params) == {
        "fitted_on_",
        "vocabulary_",
        "lexicon_",
        "history_",
        "snapshots_",
        "weights_",
    }
    copy = clone(decoder)
    with pytest.raises(NotFittedError):
        check_is_fitted(copy)
    again = copy.fit(space, data)
    np.testing.assert_array_equal(again.weights_, decoder.weights_)
    assert again.lexicon_ == decoder.lexicon_ and again.vocabulary_ == decoder.vocabulary_
