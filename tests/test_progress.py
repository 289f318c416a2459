"""Progress on stderr: a tqdm bar with an ETA on a terminal, one line per finished unit otherwise, nothing with
--quiet (issue 11, part 4)."""

from __future__ import annotations

import io
import re
import sys

import pytest
from conftest import OFFICE
from joblib import delayed

from routekit.segment.corpus import read_corpus, write_jsonl
from routekit.segment.plumbing.cli import build_parser, main
from routekit.segment.plumbing.parallel import run_parallel


class Terminal(io.StringIO):
    def isatty(self):
        return True


def _run(monkeypatch, stream, **kwargs):
    monkeypatch.setattr(sys, "stderr", stream)
    tasks = [delayed(pow)(2, k) for k in range(4)]
    return run_parallel(tasks, jobs=1, name="cv: fold", describe=lambda r: f"{r} items", **kwargs)


def test_a_terminal_gets_a_bar_with_an_eta(monkeypatch):
    stream = Terminal()
    assert _run(monkeypatch, stream) == [1, 2, 4, 8]
    out = stream.getvalue()
    assert "cv: fold" in out and "4/4" in out and "8 items" in out
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", out)  # elapsed < remaining: tqdm's ETA
    assert " done" not in out


def test_a_pipe_gets_one_line_per_finished_unit(monkeypatch):
    stream = io.StringIO()
    assert _run(monkeypatch, stream) == [1, 2, 4, 8]
    assert stream.getvalue().splitlines() == [f"  cv: fold {k}/4 done ({2 ** (k - 1)} items)" for k in range(1, 5)]


@pytest.mark.parametrize("stream", [io.StringIO, Terminal])
def test_no_progress_is_silent(monkeypatch, stream):
    out = stream()
    assert _run(monkeypatch, out, progress=False) == [1, 2, 4, 8]
    assert out.getvalue() == ""


@pytest.mark.parametrize(
    "command",
    [
        ["segment", "cv"],
        ["segment", "train"],
        ["compare"],
        ["sail", "eval"],
        ["sdc", "eval"],
        ["demo"],
        ["policy", "train"],
        ["policy", "eval"],
    ],
)
def test_long_commands_take_quiet(command):
    parser = build_parser()
    for word in command:
        parser = next(a for a in parser._actions if hasattr(a, "choices") and isinstance(a.choices, dict)).choices[word]
    assert "--quiet" in parser._option_string_actions


@pytest.mark.parametrize("command", [["segment", "cv"], ["compare", "--maps", str(OFFICE / "maps")]])
def test_quiet_silences_the_fold_lines(tmp_path, capsys, command):
    small = tmp_path / "small.jsonl"
    write_jsonl(read_corpus(OFFICE)[::15], small)
    argv = [
        *command[: 1 + (command[0] == "segment")],
        str(small),
        *command[1 + (command[0] == "segment") :],
        "--folds",
        "2",
        "--max-iterations",
        "3",
        "--json",
    ]
    assert main(argv) == 0
    assert "fold 2/2 done" in capsys.readouterr().err
    assert main(argv + ["--quiet"]) == 0
    assert "fold" not in capsys.readouterr().err.replace("2-fold", "")
