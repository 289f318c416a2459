"""The checks engineers run before committing (issue 35, item 5): ruff's lint and format check are clean.

The rules are pyproject.toml's ``[tool.ruff]``; ``.pre-commit-config.yaml`` runs the same two commands on each commit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff() -> str:
    found = shutil.which("ruff")
    if found is None:
        if os.environ.get("ROUTEKIT_REQUIRE_SHARED") == "1":
            pytest.fail("ruff is not installed (pip install '.[test]' installs it)")
        pytest.skip("ruff is not installed (pip install '.[test]' installs it)")
    return found


@pytest.mark.parametrize("check", [["check", "."], ["format", "--check", "."]], ids=["lint", "format"])
def test_ruff_is_clean(check):
    proc = subprocess.run([_ruff(), *check], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_pre_commit_runs_the_same_two_checks():
    config = (ROOT / ".pre-commit-config.yaml").read_text()
    assert "id: ruff\n" in config and "id: ruff-format" in config
