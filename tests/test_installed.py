"""routekit as installed, seen from a directory outside the checkout (issue 11, part 2): the old top-level module
names are gone, and the embedded office corpus resolves through the package, not the working directory."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(args, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # only what is installed
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("old", ["segment", "backend", "follow"])
def test_old_top_level_names_do_not_import(tmp_path, old):
    done = run(["-c", f"import {old}"], tmp_path)
    assert done.returncode == 1
    assert f"ModuleNotFoundError: No module named '{old}'" in done.stderr


def test_routekit_imports_with_its_version_and_sub_packages(tmp_path):
    done = run(
        [
            "-c",
            "import routekit, routekit.segment.crf, routekit.backend.decoding, routekit.follow; "
            "print(routekit.__version__)",
        ],
        tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() and done.stdout.strip()[0].isdigit()


def test_default_corpus_resolves_outside_the_checkout(tmp_path):
    done = run(["-m", "routekit", "corpus", "check", "--json"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == {"instructions": 450, "failures": 0, "ok": 450, "messages": []}
    where = run(["-c", "from routekit.backend.cli import default_corpus; print(default_corpus())"], tmp_path)
    corpus = Path(where.stdout.strip())
    assert corpus.name == "office" and (corpus / "maps" / "floor-a.json").is_file()
    assert tmp_path not in corpus.parents
    assert list(tmp_path.iterdir()) == []  # nothing written where it ran


def test_stats_of_the_default_corpus_equal_those_of_the_checkout_copy(tmp_path):
    default = run(["-m", "routekit", "corpus", "stats", "--json"], tmp_path)
    checkout = run(["-m", "routekit", "corpus", "stats", str(ROOT / "annotations" / "office"), "--json"], tmp_path)
    assert default.returncode == checkout.returncode == 0
    assert json.loads(default.stdout) == json.loads(checkout.stdout)


def test_the_script_and_every_entry_point_resolve():
    """pyproject.toml's ``routekit`` script is the command-line framework's ``run`` (which ``python -m routekit``
    calls too), and every entry point it declares names a function of the checkout. (An installed copy reads the
    entry points from its metadata: after a change here, ``pip install`` again.)"""
    import importlib

    tomllib = pytest.importorskip("tomllib")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert project["scripts"] == {"routekit": "routekit.segment.plumbing.cli:run"}
    assert "from routekit.segment.plumbing.cli import run" in (ROOT / "__main__.py").read_text(encoding="utf-8")
    targets = [*project["scripts"].values(), *(v for group in project["entry-points"].values() for v in group.values())]
    for target in targets:
        module, _, name = target.partition(":")
        assert callable(getattr(importlib.import_module(module), name)), target
