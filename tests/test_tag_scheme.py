"""BIOES training tags: the conversion keeps every chunk, the CRF trains on BIOES and still speaks BIO, the
map-constrained decoders refuse such a model."""

import json

import pycrfsuite
import pytest
from hypothesis import given
from hypothesis import strategies as st

from routekit.backend.crf_scores import crf_arrays
from routekit.segment.crf import CrfChunker
from routekit.segment.labels import chunks, from_bioes, to_bioes
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ModelError, ParameterError, UnknownLabelError

X = [
    ["take", "the", "first", "right"],
    ["enter", "it"],
    ["take", "the", "first", "left", "and", "enter", "the", "door", "ahead"],
    ["go", "left", "then", "right"],
]
Y = [
    ["B-GHR1", "I-GHR1", "I-GHR1", "I-GHR1"],
    ["B-EDSZ", "I-EDSZ"],
    ["B-GHL1", "I-GHL1", "I-GHL1", "I-GHL1", "O", "B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ"],
    ["B-GHL1", "I-GHL1", "O", "B-GHR1"],
]

tags = st.lists(st.sampled_from(["O", "B-NP", "I-NP", "B-VP", "I-VP"]), max_size=12)


@given(tags)
def test_bioes_keeps_the_chunks(seq):
    bioes = to_bioes(seq)
    assert chunks(from_bioes(bioes)) == chunks(seq)
    for c in chunks(seq):  # S- exactly on one-token chunks, E- on the last token of longer ones
        if c.end - c.start == 1:
            assert bioes[c.start] == f"S-{c.label}"
        else:
            assert (bioes[c.start], bioes[c.end - 1]) == (f"B-{c.label}", f"E-{c.label}")
            assert all(t == f"I-{c.label}" for t in bioes[c.start + 1 : c.end - 1])
    assert [t == "O" for t in bioes] == [t == "O" for t in seq]


def test_from_bioes_rejects_other_tags():
    with pytest.raises(UnknownLabelError, match="X-NP"):
        from_bioes(["B-NP", "X-NP"])


@pytest.fixture(scope="module")
def bioes_model():
    return CrfChunker(tag_scheme="bioes", max_iterations=60).fit(X, Y)


def test_trains_on_bioes_and_predicts_what_crfsuite_predicts_read_back_as_bio(bioes_model, tmp_path):
    assert {"S-GHR1", "E-GHL1", "E-EDSZ"} <= set(bioes_model.tagger_.labels())
    assert set(bioes_model.classes_) == {t for y in Y for t in y}  # BIO only
    # the same training, done directly with CRFsuite on to_bioes(Y), tags the same
    trainer = pycrfsuite.Trainer(verbose=False)
    trainer.set_params(bioes_model._trainer_params())
    for x, y in zip(X, Y):
        trainer.append(bioes_model.features(x), to_bioes(y))
    trainer.train(str(tmp_path / "m.crfsuite"))
    tagger = pycrfsuite.Tagger()
    tagger.open(str(tmp_path / "m.crfsuite"))
    direct = [from_bioes(tagger.tag(bioes_model.features(x))) for x in X]
    assert bioes_model.predict(X) == direct == Y


def test_compiled_tagger_agrees_with_crfsuite_for_bioes(bioes_model, monkeypatch):
    small = bioes_model.predict(X)  # CRFsuite's own tagger (a small call)
    monkeypatch.setattr(CrfChunker, "COMPILE_AFTER_TOKENS", 0)
    fresh = CrfChunker(tag_scheme="bioes", max_iterations=60).fit(X, Y)
    assert fresh.predict(X) == small


def test_bioes_marginals_are_bio_distributions(bioes_model):
    (marg,) = bioes_model.predict_marginals([X[2]])
    tagger = bioes_model.tagger_
    tagger.set(bioes_model.features(X[2]))
    for i, row in enumerate(marg):
        assert set(row) == set(bioes_model.classes_)
        assert sum(row.values()) == pytest.approx(1.0)
        assert row["B-GHR1"] == pytest.approx(tagger.marginal("B-GHR1", i) + tagger.marginal("S-GHR1", i))
        assert row["I-EDSZ"] == pytest.approx(tagger.marginal("I-EDSZ", i) + tagger.marginal("E-EDSZ", i))


def test_save_load_keeps_the_scheme(bioes_model, tmp_path):
    bioes_model.save(tmp_path / "m.model")
    again = CrfChunker.load(tmp_path / "m.model")
    assert again.tag_scheme == "bioes" and again.predict(X) == bioes_model.predict(X)
    assert again.classes_ == bioes_model.classes_


def test_unknown_scheme_and_decoders_refuse_bioes(bioes_model):
    with pytest.raises(ParameterError, match="tag_scheme"):
        CrfChunker(tag_scheme="iob1").fit(X, Y)
    with pytest.raises(ModelError, match="BIOES"):
        crf_arrays(bioes_model)


def test_conll_command_trains_on_bioes(tmp_path, capsys, monkeypatch):
    from routekit.segment import conll2000

    train = tmp_path / "train.txt"
    train.write_text("".join(f"the DT B-NP\ndog{k} NN I-NP\nran VBD B-VP\n. . O\n\n" for k in range(20)))
    seen = []

    class Recording(conll2000.CrfChunker):
        def fit(self, X, y, **kw):
            seen.append(self.tag_scheme)
            return super().fit(X, y, **kw)

    monkeypatch.setattr(conll2000, "CrfChunker", Recording)
    assert (
        main(
            [
                "segment",
                "conll",
                str(train),
                "--holdout",
                "0.2",
                "--tag-scheme",
                "bioes",
                "--max-iterations",
                "20",
                "--json",
            ]
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert seen == ["bioes"] and res["tag_scheme"] == "bioes" and res["f1"] == 100.0
