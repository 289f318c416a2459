"""Paths are checked before any work starts (issue 28, item 6): a directory where a file is expected, a file
where a directory is expected, a missing input, an output folder that cannot be written -- one line naming the
path, exit 1, nothing written; plus the roadmap cache and the small tables."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from conftest import OFFICE

from routekit.segment.plumbing import cli
from routekit.segment.plumbing.cli import build_parser, main

MAP = OFFICE / "maps" / "floor-a.json"


def one_error_line(capsys) -> str:
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """Every command function replaced by one that fails the test: the path check must come first."""
    parser = build_parser

    def refusing():
        p = parser()
        stack = [p]
        while stack:
            q = stack.pop()
            for action in q._actions:
                if hasattr(action, "choices") and isinstance(action.choices, dict):
                    for child in action.choices.values():
                        if child.get_default("func") is not None:
                            child.set_defaults(func=lambda args: pytest.fail("the command ran"))
                        stack.append(child)
        return p

    monkeypatch.setattr(cli, "build_parser", refusing)


CASES = [
    # (argv, the path the message names, the problem)
    (["map", "show", "{dir}", "-o", "{tmp}/x.png"], "{dir}", "is a directory, not a map file"),
    (["map", "show", "{tmp}/none.json", "-o", "{tmp}/x.png"], "{tmp}/none.json", "no such map file"),
    (["map", "show", str(MAP), "-o", "{dir}"], "{dir}", "is a directory, not a file to write"),
    (["map", "show", "--stata", str(MAP), "-o", "{tmp}/x.png"], str(MAP), "is a file, not a floor directory"),
    (["map", "moves", "{dir}", "--pose", "A1@0"], "{dir}", "is a directory, not a map file"),
    (["segment", "train", str(OFFICE), "-o", "{dir}"], "{dir}", "is a directory, not a file to write"),
    (["segment", "train", str(OFFICE), "-o", "{file}/m.crf"], "{file}", "is a file, not a folder to write into"),
    (["segment", "train", "{tmp}/none.jsonl", "-o", "{tmp}/m.crf"], "{tmp}/none.jsonl", "no such file or directory"),
    (["segment", "tag", "--model", "{dir}", "go"], "{dir}", "is a directory, not a model file"),
    (["segment", "cv", "{tmp}/none"], "{tmp}/none", "no such file or directory"),
    (["segment", "conll", "{dir}"], "{dir}", "is a directory, not a file"),
    (["corpus", "check", str(OFFICE), "--maps", "{file}"], "{file}", "is a file, not a maps folder"),
    (["corpus", "convert", str(OFFICE), "-o", "{dir}"], "{dir}", "is a directory, not a file to write"),
    (["compare", str(OFFICE), "--maps", "{tmp}/none"], "{tmp}/none", "no such maps folder"),
    (["sail", "eval", "--data", "{file}"], "{file}", "is a file, not a SAIL data directory"),
    (["sdc", "train", "--data", "{tmp}/none", "-o", "{tmp}/m.crf"], "{tmp}/none", "no such floor directory"),
    (["sdc", "extract", "--model", "{dir}", "go", "left"], "{dir}", "is a directory, not a model file"),
    (["policy", "train", "-o", "{dir}"], "{dir}", "is a directory, not a file to write"),
    (["policy", "show", "--model", "{dir}", "-o", "{tmp}/x.png"], "{dir}", "is a directory, not a policy file"),
    (["policy", "eval", "--env", "stata", "--data", "{file}"], "{file}", "is a file, not a directory"),
    (["policy", "eval", "--history", "{dir}"], "{dir}", "is a directory, not a file to write"),
    (["demo", "-o", "{file}"], "{file}", "is a file, not a folder to write into"),
]


@pytest.mark.parametrize("argv, where, problem", CASES, ids=[" ".join(c[0][:2]) + f" {k}" for k, c in enumerate(CASES)])
def test_a_bad_path_is_one_line_before_any_work(tmp_path, capsys, no_work, argv, where, problem):
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    fill = {"dir": str(tmp_path / "adir"), "file": str(tmp_path / "afile"), "tmp": str(tmp_path)}
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([a.format(**fill) for a in argv]) == 1
    assert one_error_line(capsys) == f"routekit: error: {where.format(**fill)}: {problem}"
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, no folder made


def test_an_unwritable_output_folder_is_refused_before_training(tmp_path, capsys, monkeypatch, no_work):
    """The folder's permission as os.access reports it (tests often run as root, who may write anywhere)."""
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: False if (os.fspath(p) == str(locked) and mode & os.W_OK) else real(p, mode)
    )
    assert main(["segment", "train", str(OFFICE), "-o", str(locked / "m.crf")]) == 1
    assert one_error_line(capsys) == f"routekit: error: {locked}: folder is not writable (permission denied)"
    assert main(["demo", "-o", str(locked / "pictures")]) == 1  # the nearest existing folder decides
    assert one_error_line(capsys) == f"routekit: error: {locked}: folder is not writable (permission denied)"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_an_unwritable_output_folder_for_real(tmp_path, capsys, no_work):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        assert main(["segment", "train", str(OFFICE), "-o", str(locked / "m.crf")]) == 1
        assert one_error_line(capsys) == f"routekit: error: {locked}: folder is not writable (permission denied)"
    finally:
        locked.chmod(0o755)


def test_output_folders_that_do_not_exist_yet_are_fine(tmp_path, capsys):
    """Writes make their folders (atomic_output), so a missing one is no error."""
    out = tmp_path / "new" / "deeper" / "floor.png"
    assert main(["map", "show", str(MAP), "-o", str(out)]) == 0
    assert out.is_file()


def test_train_into_a_directory_fails_at_once_not_after_training(tmp_path):
    """`segment train -o EXISTING_DIR` used to train for the whole run and then fail with a traceback."""
    import subprocess
    import sys

    started = time.monotonic()
    run = subprocess.run(
        [sys.executable, "-m", "routekit", "segment", "train", str(OFFICE), "-o", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 1
    assert run.stderr == f"routekit: error: {tmp_path}: is a directory, not a file to write\n"
    assert "crf: iteration" not in run.stderr and time.monotonic() - started < 60  # it never trained


def test_every_path_option_is_checked():
    """Every option or argument whose name says it is a path is declared with add_path_argument."""
    import argparse

    pathy = {
        "corpus",
        "map",
        "maps",
        "data",
        "stata",
        "model",
        "output",
        "input",
        "train",
        "test",
        "predictions",
        "failures",
        "history",
    }
    unchecked = []

    def walk(parser, name):
        declared = {dest for dest, _, _ in parser.get_default("_paths") or ()}
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub, child in action.choices.items():
                    walk(child, f"{name} {sub}")
            elif action.dest in pathy and parser.get_default("func") is not None and action.dest not in declared:
                unchecked.append(f"{name} {action.dest}")

    walk(build_parser(), "routekit")
    assert unchecked == []


def test_help_lists_the_commands_in_a_useful_order(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    listed = [
        line.split()[0]
        for line in out.split("COMMAND\n", 2)[-1].splitlines()
        if line.startswith("    ") and not line.startswith("     ")
    ]
    assert listed == list(cli.COMMAND_ORDER)
    assert "routekit demo" in out


def test_demo_help_lists_every_stage(capsys):
    from routekit.backend.cli import DEMO_STAGES
    from routekit.follow.cli import demo

    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    stages = [*DEMO_STAGES, *demo.stages]
    for k, stage in enumerate(stages, start=1):
        assert f"{k}. {' '.join(stage.split())}" in out


def test_sdc_extract_prints_a_table_and_json(capsys):
    import json

    assert main(["sdc", "extract", "go", "down", "the", "hall", "and", "turn", "left", "at", "the", "kitchen"]) == 0
    header, *rows = capsys.readouterr().out.splitlines()
    assert header.split() == ["SDC", "figure", "verb", "spatial", "relation", "landmark"]
    assert "SDC(" not in "\n".join(rows) and "=" not in "\n".join(rows)  # no Python reprs
    assert rows[0].split() == ["1", "-", "go", "down", "the", "hall"]
    assert main(["sdc", "extract", "--json", "go", "down", "the", "hall"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sdcs"][0]["landmark"]["text"] == "the hall"


@pytest.mark.parametrize("quiet", [False, True])
def test_demo_announces_every_stage_in_order(tmp_path, capsys, monkeypatch, quiet):
    """One line per stage on stderr, numbered over backend's stages and the later parts' (the front-end comparison
    and the policy part are replaced by stand-ins: this is about the announcements, not the figures)."""
    import re

    from routekit.backend import cli as backend_cli
    from routekit.backend import comparison

    def part(*, corpus, output, stage, quiet):
        for name in part.stages:
            stage(name)

    part.stages = ("first later stage", "second later stage")
    monkeypatch.setattr(backend_cli, "_demo_parts", lambda: [part])
    monkeypatch.setattr(comparison, "compare_front_ends", lambda *a, **k: {})
    monkeypatch.setattr(comparison, "format_table4", lambda result: "(table)")
    assert main(["demo", "-o", str(tmp_path)] + (["--quiet"] if quiet else [])) == 0
    err = capsys.readouterr().err.splitlines()
    announced = [
        m.groups() for m in (re.match(r"routekit demo \[(\d)/(\d)\] (.*) \(\d+\.\d s\)$", x) for x in err) if m
    ]
    if quiet:
        assert announced == [] and not any("routekit demo" in x for x in err)
        return
    stages = [*backend_cli.DEMO_STAGES, *part.stages]
    assert announced == [(str(k), str(len(stages)), s) for k, s in enumerate(stages, start=1)]
    assert re.match(r"routekit demo: done in \d+\.\d s$", err[-1])


HEAVY = ("numpy", "networkx", "sklearn", "spacy", "matplotlib", "joblib", "scipy", "shapely")


@pytest.mark.parametrize(
    "argv, heavy_allowed",
    [
        (["--help"], ()),
        (["segment", "tag", "--model", "{missing}", "go"], ()),
        (["segment", "train", "{missing}", "-o", "{tmp}/m.crf"], ("numpy",)),  # --template's default is parsed
        (["policy", "show", "--model", "{missing}", "-o", "{tmp}/x.png"], ()),
        (["segment", "tag", "--model", str(Path(__file__).parent / "bad_inputs" / "truncated.crf"), "go"], ("numpy",)),
        (["segment", "cv", str(Path(__file__).parent / "bad_inputs" / "bad_json.jsonl")], ("numpy",)),
    ],
)
def test_help_and_bad_inputs_do_not_import_the_heavy_libraries(tmp_path, argv, heavy_allowed):
    """What makes start-up fast (issue 28, item 4; timed by tests/benchmarks/startup.py): building the parser and
    checking paths import none of the heavy libraries, and a bad input is read before scikit-learn or spaCy."""
    import json
    import subprocess
    import sys

    fill = {"missing": str(tmp_path / "missing"), "tmp": str(tmp_path)}
    script = (
        "import json, sys\nfrom routekit.segment.plumbing.cli import main\ntry:\n    main(json.loads(sys.argv[1]))\n"
        "except SystemExit:\n    pass\n"
        f"print(json.dumps([m for m in {list(HEAVY)!r} if m in sys.modules]))"
    )
    run = subprocess.run(
        [sys.executable, "-c", script, json.dumps([a.format(**fill) for a in argv])],
        capture_output=True,
        text=True,
        timeout=120,
    )
    loaded = json.loads(run.stdout.strip().splitlines()[-1])
    assert [m for m in loaded if m not in heavy_allowed] == [], run.stderr
