"""The global decoder keeps scikit-learn's estimator contract (issue 35): ``get_params`` / ``set_params``, a constructor
that stores its parameters unchanged, ``sklearn.base.clone`` giving an unfitted copy with equal parameters."""

from __future__ import annotations

import pytest
from sklearn.base import clone

from routekit.follow.stata import GlobalDecoder as exported
from routekit.follow.stata.decoder import GlobalDecoder
from routekit.follow.stata.feature_names import FEATURES
from routekit.segment.plumbing.errors import ParameterError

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
