"""Determinism (byte-identical models, identical --json) and atomic writes (a failed write leaves the old file)."""

import json

import pytest
from conftest import OFFICE

from routekit.segment.corpus import read_corpus, write_jsonl
from routekit.segment.plumbing.atomic_write import atomic_output
from routekit.segment.plumbing.cli import main


def test_same_inputs_same_model_bytes(tmp_path):
    a, b = tmp_path / "a.crf", tmp_path / "b.crf"
    for out in (a, b):
        assert main(["segment", "train", str(OFFICE / "b2.jsonl"), "-o", str(out), "--max-iterations", "30"]) == 0
    assert a.read_bytes() == b.read_bytes()


def test_segment_cv_and_compare_twice_give_identical_json(tmp_path, capsys):
    small = tmp_path / "small.jsonl"
    write_jsonl(read_corpus(OFFICE)[::10], small)
    runs = {}
    for cmd in (
        ["segment", "cv", str(small), "--folds", "3", "--seed", "5", "--max-iterations", "20", "--json"],
        [
            "compare",
            str(small),
            "--maps",
            str(OFFICE / "maps"),
            "--folds",
            "3",
            "--seed",
            "5",
            "--max-iterations",
            "20",
            "--jobs",
            "2",
            "--json",
        ],
    ):
        outs = []
        for _ in range(2):
            assert main(cmd) == 0
            outs.append(capsys.readouterr().out)
        assert outs[0] == outs[1]
        runs[cmd[0]] = json.loads(outs[0])
    assert runs["compare"]["seed"] == 5


class Boom(Exception):
    pass


def test_atomic_output_keeps_the_old_file_when_a_write_fails_half_way(tmp_path):
    target = tmp_path / "report.txt"
    target.write_text("old")
    with pytest.raises(Boom):
        with atomic_output(target) as fh:
            fh.write("half of the new")
            raise Boom
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.txt"]


def test_corpus_writer_interrupted_half_way(tmp_path):
    insts = read_corpus(OFFICE / "a1.jsonl")
    target = tmp_path / "out.jsonl"
    write_jsonl(insts[:2], target)
    before = target.read_bytes()

    def failing():
        yield insts[0]
        yield insts[1]
        raise Boom

    with pytest.raises(Boom):
        write_jsonl(failing(), target)
    assert target.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_picture_writer_interrupted_half_way(tmp_path, monkeypatch):
    import matplotlib.figure

    from routekit.backend.draw import draw_map
    from routekit.backend.maps import load_floor

    floor = load_floor(OFFICE / "maps" / "floor-b.json")
    target = tmp_path / "floor.png"
    draw_map(floor, target)
    before = target.read_bytes()
    real = matplotlib.figure.Figure.savefig

    def half(self, fh, **kw):
        fh.write(b"\x89PNG half")
        raise Boom

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half)
    with pytest.raises(Boom):
        draw_map(floor, target)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", real)
    assert target.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_predictions_file_interrupted_half_way(tmp_path, monkeypatch):
    from routekit.segment import conll2000
    from routekit.segment.corpus import Instruction

    target = tmp_path / "pred.txt"
    target.write_text("previous run\n")
    sent = Instruction("s", ("He", "ran"), ("B-NP", "B-VP"), columns=(("PRP", "VBD"),))

    def predictions():
        yield ["B-NP", "B-VP"]
        raise Boom

    with pytest.raises(Boom):
        conll2000.write_conlleval_predictions(target, [sent, sent], predictions())
    assert target.read_text() == "previous run\n"
