"""The Stata protocol, the decoder's and the Stata policy's configurations are checked up front (issue 35): a bad
value raises one line of ParameterError naming it and the valid ones, before any work -- each test replaces the
first expensive call with one that fails the test if it is reached."""

from __future__ import annotations

import pytest
import test_follow_stata as hand

from routekit.follow.stata import decoder as stata_decoder
from routekit.follow.stata import decoder_evaluation, evaluation, model_training, training
from routekit.follow.stata.decoder import GlobalDecoder
from routekit.follow.stata.prepared import stata_folds
from routekit.follow.stata.protocol import StataProtocol
from routekit.segment import stata as segment_stata
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ParameterError


def _unreached(*args, **kwargs):
    pytest.fail("the work started before the bad value was reported")


class _Unread:
    """Prepared data that fail the test when read."""

    def __getattr__(self, name):
        _unreached()


def _one_line(excinfo, *words):
    text = str(excinfo.value)
    assert "\n" not in text and all(w in text for w in words), text


def test_a_protocol_parses_from_its_value_and_a_bad_one_names_the_valid_ones():
    assert StataProtocol("unseen-regions") is StataProtocol.UNSEEN_REGIONS
    assert StataProtocol(StataProtocol.START_SPLIT) is StataProtocol.START_SPLIT
    with pytest.raises(ParameterError) as excinfo:
        StataProtocol("leave-one-out")
    _one_line(excinfo, "'leave-one-out'", *(p.value for p in StataProtocol))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"protocol": "held-out"}, ("'held-out'", "start-split", "unseen-regions")),
        ({"configs": ["complete", "ful-map"]}, ("'ful-map'", "full-map", "global-decoder")),
        ({"configs": []}, ("no configuration", "complete")),
        ({"cuts": "gaol"}, ("'gaol'", "decoder", "goal", "aligned")),
        ({"learner": "adam"}, ("'adam'", "subgradient", "softmax")),
        ({"decoder_params": {"epoch": 2}}, ("'epoch'", "epochs")),
        ({"decoder_params": {"learner": "hard-em"}}, ("'hard-em'", "marginal", "perceptron")),
    ],
)
def test_evaluate_stata_checks_before_any_work(monkeypatch, kwargs, words):
    monkeypatch.setattr(evaluation, "stata_folds", _unreached)
    with pytest.raises(ParameterError) as excinfo:
        evaluation.evaluate_stata("no-such-floor", progress=False, **kwargs)
    _one_line(excinfo, *words)


def test_stata_folds_checks_the_expert_before_reading_the_floor(monkeypatch):
    monkeypatch.setattr(segment_stata, "load_stata_floor", _unreached)
    with pytest.raises(ParameterError) as excinfo:
        stata_folds("no-such-floor", cuts="by-hand", progress=False)
    _one_line(excinfo, "'by-hand'", "goal")


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"protocol": "by-route"}, ("'by-route'", "leave-one-route-out")),
        ({"decoder_params": {"rate ": 1}}, ("'rate '",)),
    ],
)
def test_evaluate_global_checks_before_reading_the_data(kwargs, words):
    with pytest.raises(ParameterError) as excinfo:
        decoder_evaluation.evaluate_global(_Unread(), progress=False, **kwargs)
    _one_line(excinfo, *words)


def test_train_decoder_checks_before_the_inner_selection(monkeypatch):
    monkeypatch.setattr(training, "select_epochs", _unreached)
    with pytest.raises(ParameterError) as excinfo:
        training.train_decoder(None, None, {}, [], {"normalise": "softmax"})
    _one_line(excinfo, "'softmax'", "none", "factor", "sdc")


def test_decoder_fit_checks_its_parameters_before_reading_the_directions(monkeypatch):
    monkeypatch.setattr(stata_decoder, "sdc_inputs", _unreached)
    with pytest.raises(ParameterError) as excinfo:
        GlobalDecoder(learn="everything").fit(None, [([], "R1", "R2")])
    _one_line(excinfo, "'everything'", "all", "grounding", "landmark")


def test_train_model_checks_the_decoder_parameters_before_reading_a_floor(monkeypatch):
    monkeypatch.setattr(segment_stata, "load_stata_floor", _unreached)
    with pytest.raises(ParameterError) as excinfo:
        model_training.train_model(["no-such-floor"], decoder_params={"learn_rows": "some"}, progress=False)
    _one_line(excinfo, "'some'", "all", "base")


def test_policy_eval_reports_a_bad_configuration_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    floor_dir = hand.make_floor(tmp_path / "floor")
    monkeypatch.setattr(evaluation, "stata_folds", _unreached)
    argv = ["policy", "eval", "--env", "stata", "--data", str(floor_dir), "--configs", "complete,bogus", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'bogus'" in err[0] and "global-decoder" in err[0], err
