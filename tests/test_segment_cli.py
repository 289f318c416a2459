"""routekit segment train / tag / conll on small data."""

import json

import pytest
from conftest import OFFICE, shared_data

from routekit.segment.plumbing.cli import main


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "office.crf"
    assert main(["segment", "train", str(OFFICE / "a1.jsonl"), "-o", str(path), "--max-iterations", "40"]) == 0
    return path


def test_train_writes_a_loadable_model(model):
    from routekit.segment.crf import CrfChunker

    crf = CrfChunker.load(model)
    assert crf.max_iterations == 40 and "B-GHR1" in crf.classes_


def test_tag_prints_tokens_labels_and_chunks(model, capsys):
    assert (
        main(
            [
                "segment",
                "tag",
                "--model",
                str(model),
                "--json",
                "Take the first right, then enter the second door on the left.",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["tokens"][:3] == ["Take", "the", "first"] and len(out["labels"]) == len(out["tokens"])
    assert [c["label"] for c in out["chunks"]] == ["GHR1", "EDL2"]
    assert (
        main(
            [
                "segment",
                "tag",
                "--model",
                str(model),
                "Take the first right, then enter the second door",
                "on the left.",
            ]
        )
        == 0
    )
    rows, chunk_lines = capsys.readouterr().out.rstrip().split("\n\n")
    header, *rows = rows.splitlines()
    assert header.split() == ["token", "tag"]
    assert [r.split() for r in rows] == [[t, l] for t, l in zip(out["tokens"], out["labels"])]
    assert chunk_lines.splitlines() == ["chunks:"] + [f"{c['label']}: {c['text']}" for c in out["chunks"]]


def test_tag_errors(model, tmp_path, capsys):
    assert main(["segment", "tag", "--model", str(model), "   "]) == 1
    assert "empty instruction" in capsys.readouterr().err
    bad = tmp_path / "zero.crf"
    bad.write_bytes(b"")
    assert main(["segment", "tag", "--model", str(bad), "go left"]) == 1
    assert "zero.crf: empty file" in capsys.readouterr().err


def test_template_file_option(tmp_path, capsys):
    tpl = tmp_path / "t.txt"
    tpl.write_text("# words and lower case\nU00:%x[0,0]\nU01:%x[0,lower]\nB\n")
    out = tmp_path / "m.crf"
    assert (
        main(
            [
                "segment",
                "train",
                str(OFFICE / "c2.jsonl"),
                "-o",
                str(out),
                "--template",
                str(tpl),
                "--max-iterations",
                "5",
            ]
        )
        == 0
    )
    from routekit.segment.crf import CrfChunker

    loaded = CrfChunker.load(out)
    assert loaded.template == ["U00:%x[0,0]", "U01:%x[0,lower]", "B"]
    assert loaded.features(["Door"]) == [["U00=Door", "U01=door"]]


def test_conll2000_slice(tmp_path, capsys):
    folder = shared_data("conll2000")
    pred = tmp_path / "pred.txt"
    assert (
        main(
            [
                "segment",
                "conll",
                str(folder / "train.txt"),
                str(folder / "test.txt"),
                "--limit",
                "750",
                "--max-iterations",
                "60",
                "--predictions",
                str(pred),
                "--json",
            ]
        )
        == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert set(res) >= {"precision", "recall", "f1", "train_s", "tag_tokens_per_s"}
    assert res["f1"] > 85  # a twelfth of the training data (750 of 8,936 sentences) still chunks well
    first = pred.read_text().splitlines()[0].split(" ")
    assert len(first) == 4 and first[0] == "Rockwell" and first[1] == "NNP"  # word POS gold predicted


def _tiny_conll(path, n):
    """``n`` made-up ``word POS chunk`` sentences, each word naming its sentence so that leaks show."""
    path.write_text("".join(f"s{k} DT B-NP\nran{k} VBD B-VP\n.\t.\tO\n\n" for k in range(n)))
    return path


def test_conll_holdout_never_reads_the_test_set_and_trains_without_its_held_out_part(tmp_path, monkeypatch, capsys):
    """A recording stand-in for the chunker and the reader: --holdout 0.1 reads TRAIN only, trains on its first
    90 % of sentences and scores exactly the last 10 %, none of which it trained on."""
    from routekit.segment import conll2000

    train = _tiny_conll(tmp_path / "train.txt", 40)
    read, seen = [], {}
    real_read = conll2000.read_conll
    monkeypatch.setattr(conll2000, "read_conll", lambda path, **kw: read.append(path) or real_read(path, **kw))

    class Recording(conll2000.CrfChunker):
        def fit(self, X, y, **kw):
            seen["fit"] = [x[0][0] for x in X]
            return super().fit(X, y, **kw)

        def predict(self, X):
            seen["predict"] = [x[0][0] for x in X]
            return super().predict(X)

    monkeypatch.setattr(conll2000, "CrfChunker", Recording)
    assert main(["segment", "conll", str(train), "--holdout", "0.1", "--max-iterations", "5", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert read == [train]
    assert seen["fit"] == [f"s{k}" for k in range(36)] and seen["predict"] == [f"s{k}" for k in range(36, 40)]
    assert (res["scored_on"], res["train_sentences"], res["scored_sentences"]) == ("holdout", 36, 4)
    assert res["n_features"] > 0


def test_conll_needs_exactly_one_of_test_file_and_holdout(tmp_path, capsys):
    train = _tiny_conll(tmp_path / "train.txt", 5)
    assert main(["segment", "conll", str(train), str(train), "--holdout", "0.1"]) == 2
    assert main(["segment", "conll", str(train)]) == 2
    assert main(["segment", "conll", str(train), "--holdout", "1.5"]) == 2
    assert "--holdout" in capsys.readouterr().err
