"""What a new user hit (issue 11, part 4): empty corpora, model files that used to crash CRFsuite, the maps folder
message and the permissions of written files. The crash tests run routekit in a subprocess, since a segfault would
take pytest down with it."""

from __future__ import annotations

import hashlib
import json
import os
import random
import stat
import struct
import subprocess
import sys
import textwrap

import pycrfsuite
import pytest
from conftest import OFFICE

from routekit.segment.crf import MODEL_MAGIC, CrfChunker
from routekit.segment.plumbing.cli import main


def routekit(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "routekit", *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def wrap(crfsuite_bytes: bytes, params: dict) -> bytes:
    """A routekit model file around any CRFsuite bytes, with a checksum that matches them."""
    meta = {
        "format": "routekit-crf",
        "format_version": 1,
        "params": params,
        "classes": [],
        "crfsuite_bytes": len(crfsuite_bytes),
        "crfsuite_sha256": hashlib.sha256(crfsuite_bytes).hexdigest(),
    }
    return MODEL_MAGIC + json.dumps(meta).encode() + b"\n" + crfsuite_bytes


def zero_label_crfsuite_model(tmp_path) -> bytes:
    """What CRFsuite writes when trained on nothing (what `segment train empty.jsonl` used to save)."""
    trainer = pycrfsuite.Trainer(verbose=False)
    trainer.train(str(tmp_path / "zero.crfsuite"))
    return (tmp_path / "zero.crfsuite").read_bytes()


def test_train_on_an_empty_corpus_is_a_one_line_error_and_writes_nothing(tmp_path):
    (tmp_path / "empty.jsonl").write_text("")
    run = routekit("segment", "train", "empty.jsonl", "-o", "e.crf", cwd=tmp_path)
    assert run.returncode == 1
    assert run.stderr.splitlines() == ["routekit: error: empty.jsonl: no instructions: the corpus is empty"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.jsonl"]


def test_estimator_refuses_to_fit_nothing():
    with pytest.raises(ValueError, match="nothing to train on"):
        CrfChunker().fit([], [])


@pytest.mark.parametrize("debug", [False, True])
def test_a_zero_label_model_is_an_error_not_a_segfault(tmp_path, debug):
    model = tmp_path / "e.crf"
    model.write_bytes(wrap(zero_label_crfsuite_model(tmp_path), CrfChunker().get_params()))
    run = routekit(*(["--debug"] if debug else []), "segment", "tag", "--model", model, "go left", cwd=tmp_path)
    assert run.returncode == 1, run.stderr
    assert "the model has no labels" in run.stderr
    if not debug:
        assert run.stderr.splitlines() == [
            f"routekit: error: {model}: corrupt model file: the model has no labels "
            "(was it trained on an empty corpus?)"
        ]


def _mutations(raw: bytes, n: int, seed: int):
    """Damaged copies of CRFsuite model bytes: random bytes, 32-bit words (counts, offsets, ids) and header fields."""
    rng = random.Random(seed)
    for _ in range(n):
        b = bytearray(raw)
        kind = rng.random()
        if kind < 0.4:
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(len(b))] = rng.randrange(256)
        else:
            words = 12 if kind > 0.7 else len(b) // 4
            i = 4 * rng.randrange(words)
            value = rng.choice([0, 1, 2, 255, 2**31, 2**32 - 1, rng.randrange(2**32), rng.randrange(len(raw))])
            b[i : i + 4] = struct.pack("<I", value)
        yield bytes(b)


def test_no_model_file_however_made_crashes_the_process(tmp_path):
    """Truncated, foreign, tampered (checksum fixed up) and 0-label models: each is rejected with a ModelError or
    tags; the process that loads them all survives. Without the structural check CRFsuite dies on some of them."""
    X = [["take", "the", "first", "right"], ["enter", "the", "door", "ahead"], ["go", "left", "now"]]
    y = [["B-GHR1", "I-GHR1", "I-GHR1", "I-GHR1"], ["B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ"], ["B-GHL1", "I-GHL1", "O"]]
    crf = CrfChunker(max_iterations=30).fit(X, y)
    good = tmp_path / "good.crf"
    crf.save(good)
    params = json.loads(good.read_bytes()[len(MODEL_MAGIC) :].split(b"\n", 1)[0])["params"]
    files = {
        "good": good.read_bytes(),
        "zero-labels": wrap(zero_label_crfsuite_model(tmp_path), params),
        "truncated": good.read_bytes()[:-7],
        "foreign": b"lCRF" + os.urandom(200),
    }
    files.update({f"m{k}": wrap(body, params) for k, body in enumerate(_mutations(crf.model_bytes_, 400, seed=11))})
    for name, data in files.items():
        (tmp_path / f"{name}.crf").write_bytes(data)
    script = textwrap.dedent("""
        import sys
        from routekit.segment.crf import CrfChunker
        from routekit.segment.plumbing.errors import ModelError
        for path in sys.argv[1:]:
            try:
                model = CrfChunker.load(path)
                for tokens in (["take", "the", "door"], ["zzz"], ["go", "left", "now", "take"]):
                    model.predict_one(tokens)
                    model.predict_marginals([tokens])
                print(path, "tags", flush=True)
            except ModelError as exc:
                print(path, "rejected", flush=True)
            except ValueError as exc:  # a string CRFsuite hands back that is not UTF-8: an exception, not a crash
                print(path, "exception", flush=True)
    """)
    run = subprocess.run(
        [sys.executable, "-c", script, *sorted(str(p) for p in tmp_path.glob("*.crf"))],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, f"the process died ({run.returncode}) after: {run.stdout.splitlines()[-1:]}"
    outcome = {os.path.basename(line.split()[0])[:-4]: line.split()[1] for line in run.stdout.splitlines()}
    assert set(outcome) == set(files)
    assert outcome["good"] == "tags"
    assert outcome["zero-labels"] == outcome["truncated"] == outcome["foreign"] == "rejected"
    assert sum(v == "rejected" for v in outcome.values()) > len(files) // 2  # most damage is caught, not tolerated


def test_corpus_stats_on_an_empty_file_is_an_error(tmp_path, capsys):
    (tmp_path / "empty.jsonl").write_text("\n\n")
    assert main(["corpus", "stats", str(tmp_path / "empty.jsonl")]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err == f"routekit: error: {tmp_path / 'empty.jsonl'}: no instructions: the corpus is empty\n"


def test_missing_maps_folder_names_the_absolute_path(tmp_path, monkeypatch, capsys):
    (tmp_path / "a1.jsonl").write_bytes((OFFICE / "a1.jsonl").read_bytes())
    monkeypatch.chdir(tmp_path)
    assert main(["corpus", "check", "a1.jsonl"]) == 1
    assert capsys.readouterr().err == f"routekit: error: {tmp_path / 'maps'}: no such maps folder\n"


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_written_files_get_the_mode_open_would_give(tmp_path, umask):
    old = os.umask(umask)
    try:
        with open(tmp_path / "by-open.txt", "w") as fh:
            fh.write("x")
        assert main(["corpus", "convert", str(OFFICE / "c2.jsonl"), "-o", str(tmp_path / "c2.conll")]) == 0
        expected = stat.S_IMODE(os.stat(tmp_path / "by-open.txt").st_mode)
        assert stat.S_IMODE(os.stat(tmp_path / "c2.conll").st_mode) == expected
        os.chmod(tmp_path / "c2.conll", 0o640)  # open("w") on an existing file keeps its mode
        assert main(["corpus", "convert", str(OFFICE / "c2.jsonl"), "-o", str(tmp_path / "c2.conll")]) == 0
        assert stat.S_IMODE(os.stat(tmp_path / "c2.conll").st_mode) == 0o640
    finally:
        os.umask(old)
