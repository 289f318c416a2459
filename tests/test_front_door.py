"""The README's install and test commands (issue 28, item 2): they work as written on a fresh Debian 12 or Ubuntu
image as root (no sudo there) and as a user with sudo, inside a virtual environment (Debian's Python refuses
``pip install`` outside one), and ``.ci/run`` runs exactly them."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    """The lines of the README's first two bash blocks: the two commands, then the test command."""
    blocks = re.findall(r"```bash\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), flags=re.S)
    lines = [line for block in blocks[:2] for line in block.splitlines() if line.strip()]
    assert lines, "the README lost its install commands"
    return lines


def test_ci_runs_the_readme_commands_as_written():
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    missing = [line for line in readme_commands() if line.strip() not in ci]
    assert missing == []


def test_the_commands_need_no_sudo_and_use_a_virtual_environment():
    text = "\n".join(readme_commands())
    assert not re.search(r"(^|[&;|]\s*)sudo\s", text, flags=re.M), "a bare sudo fails on images without it"
    assert "python3 -m venv .venv && . .venv/bin/activate && pip install ." in text
    assert "python3-venv" in text and "wordnet-base" in text  # Debian's python3 lacks venv without python3-venv
    for line in readme_commands():
        if "pip install" in line:
            assert line.startswith(("python3 -m venv .venv && . .venv/bin/activate", ". .venv/bin/activate")), line


def test_the_sudo_prefix_is_empty_for_root_and_sudo_for_a_user(tmp_path):
    """``$(command -v sudo)`` as the commands use it: nothing where there is no sudo, sudo's path where there is."""
    import os
    import subprocess

    (tmp_path / "bin").mkdir()
    fake = tmp_path / "bin" / "sudo"
    fake.write_text('#!/bin/sh\necho SUDO "$@"\n')
    fake.chmod(0o755)
    line = "$(command -v sudo) echo apt-get update"
    without = subprocess.run(
        ["/bin/sh", "-c", line], env={"PATH": str(tmp_path / "none")}, capture_output=True, text=True
    )
    assert without.stdout == "apt-get update\n", without.stderr
    with_sudo = subprocess.run(
        ["/bin/sh", "-c", line],
        env={**os.environ, "PATH": f"{tmp_path / 'bin'}:/bin:/usr/bin"},
        capture_output=True,
        text=True,
    )
    assert with_sudo.stdout == "SUDO echo apt-get update\n"
