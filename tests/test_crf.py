"""The CRF estimator's contract: fit returns self, clone, pickle, params, marginals, save/load and bad model files."""

import hashlib
import pickle

import pytest
from sklearn.base import clone

from routekit.segment.crf import MODEL_MAGIC, CrfChunker
from routekit.segment.plumbing.errors import ModelError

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


@pytest.fixture(scope="module")
def fitted():
    return CrfChunker(max_iterations=60).fit(X, Y)


def test_constructor_only_stores_and_fit_returns_self():
    crf = CrfChunker(c1=0.5, template="rich")
    assert not hasattr(crf, "classes_") and not hasattr(crf, "model_bytes_")
    assert crf.fit(X, Y) is crf
    assert set(crf.classes_) == {"B-GHR1", "I-GHR1", "B-EDSZ", "I-EDSZ", "B-GHL1", "I-GHL1", "O"}


def test_learns_the_training_data(fitted):
    assert fitted.predict(X) == Y


def test_params_clone_and_keyword_only():
    crf = CrfChunker(c2=0.25, max_iterations=7)
    assert crf.get_params()["c2"] == 0.25
    copy = clone(crf)
    assert copy.get_params() == crf.get_params() and copy is not crf
    crf.set_params(c1=1.5)
    assert crf.c1 == 1.5
    with pytest.raises(TypeError):
        CrfChunker("paper")  # keyword-only


def test_pickle_round_trip(fitted):
    again = pickle.loads(pickle.dumps(fitted))
    assert again.predict(X) == Y and again.model_bytes_ == fitted.model_bytes_


def test_marginals_are_distributions(fitted):
    (marg,) = fitted.predict_marginals([X[0]])
    assert len(marg) == 4
    for token in marg:
        assert sum(token.values()) == pytest.approx(1.0)
    assert max(marg[0], key=marg[0].get) == "B-GHR1"


def test_unfitted_and_unknown_settings():
    with pytest.raises(AttributeError, match="not fitted"):
        CrfChunker().predict(X)
    with pytest.raises(ValueError, match="algorithm"):
        CrfChunker(algorithm="magic").fit(X, Y)
    with pytest.raises(ValueError, match="unknown template preset"):
        CrfChunker(template="fancy").fit(X, Y)
    with pytest.raises(ValueError, match="4 sequences but 3"):
        CrfChunker().fit(X, Y[:3])


@pytest.mark.parametrize("algorithm", ["l2sgd", "ap", "pa", "arow"])
def test_other_crfsuite_algorithms(algorithm):
    crf = CrfChunker(algorithm=algorithm, max_iterations=30).fit(X, Y)
    assert crf.predict([X[1]]) == [Y[1]]


def test_save_load_round_trip(fitted, tmp_path):
    path = tmp_path / "m.crf"
    fitted.save(path)
    loaded = CrfChunker.load(path)
    assert loaded.predict(X) == fitted.predict(X)
    assert loaded.get_params()["max_iterations"] == 60
    assert path.read_bytes().startswith(MODEL_MAGIC)


def test_saving_is_atomic(fitted, tmp_path, monkeypatch):
    path = tmp_path / "m.crf"
    fitted.save(path)
    before = path.read_bytes()

    def explode(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr("routekit.segment.crf.json.dumps", explode)
    with pytest.raises(RuntimeError):
        fitted.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.crf"]


def _tamper(raw: bytes) -> bytes:
    return raw[:-10] + bytes([raw[-10] ^ 0xFF]) + raw[-9:]


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda raw: b"", "empty file"),
        (lambda raw: b"lbfgs\x00CRF1 model from another tool", "not a routekit CRF model"),
        (lambda raw: pickle.dumps({"a": 1}), "not a routekit CRF model"),
        (lambda raw: raw[: len(raw) - 100], "truncated"),
        (_tamper, "checksum mismatch"),
        (lambda raw: MODEL_MAGIC + b"{not json\n" + raw, "unreadable metadata"),
        (lambda raw: raw.replace(b'"format_version": 1', b'"format_version": 9'), "format version 9"),
    ],
)
def test_bad_model_files_are_rejected(fitted, tmp_path, make, message):
    good = tmp_path / "good.crf"
    fitted.save(good)
    bad = tmp_path / "bad.crf"
    bad.write_bytes(make(good.read_bytes()))
    with pytest.raises(ModelError, match=message) as info:
        CrfChunker.load(bad)
    assert "bad.crf" in str(info.value)


def test_foreign_bytes_with_a_valid_checksum_are_rejected(fitted, tmp_path):
    # a well-formed header around bytes CRFsuite cannot read
    import json

    body = b"definitely not a crfsuite model"
    meta = {
        "format": "routekit-crf",
        "format_version": 1,
        "params": fitted.get_params(),
        "classes": [],
        "crfsuite_bytes": len(body),
        "crfsuite_sha256": hashlib.sha256(body).hexdigest(),
    }
    bad = tmp_path / "forged.crf"
    bad.write_bytes(MODEL_MAGIC + json.dumps(meta).encode() + b"\n" + body)
    with pytest.raises(ModelError, match="corrupt model file"):
        CrfChunker.load(bad)


def test_missing_model_file(tmp_path):
    with pytest.raises(ModelError, match="no such model file"):
        CrfChunker.load(tmp_path / "none.crf")
