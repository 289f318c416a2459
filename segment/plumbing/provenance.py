"""The provenance block of a saved result: one function, :func:`provenance`, for every JSON a command saves.

The block says how to make the file again and on what: the command line (shell-quoted, so that it re-runs as
written, and its argv), routekit's version and commit with a dirty flag (uncommitted changes to tracked files other than
the saved results themselves, :data:`RESULTS_DIR`),
the start and end time (UTC), the wall seconds and the peak resident memory of the command's processes, the
machine's cores and the ``--jobs`` given, the versions of python, numpy, python-crfsuite, scikit-learn, networkx
and spaCy, and the SHA-256 of every data file read (every file under each data directory).

Standard library only (the plumbing imports no other routekit module).
"""

from __future__ import annotations

import hashlib
import os
import platform
import resource
import shlex
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

__all__ = ["provenance", "sha256_files", "git_state", "package_versions", "peak_rss_kb"]

PACKAGES = ("numpy", "python-crfsuite", "scikit-learn", "networkx", "spacy")
"""The distributions whose versions every block records (besides python's and routekit's)."""


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def package_versions() -> dict:
    """``{"python": ..., "numpy": ..., ...}`` (``None`` for a package that is not installed)."""
    return {"python": platform.python_version(), **{name: _version(name) for name in PACKAGES}}


RESULTS_DIR = "notebooks/policy_results"
"""Where the saved results live: a change there is an earlier command's output, not a change of the code that runs
(a checkout that regenerates several results one after another is not dirty for the second)."""


def git_state(repo: Path) -> tuple[str | None, bool | None]:
    """The commit checked out in ``repo`` and whether a tracked file differs from it, the saved results under
    :data:`RESULTS_DIR` aside (``None``s outside git)."""

    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True)

    head = git("rev-parse", "HEAD")
    if head.returncode:
        return None, None
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".", f":(exclude){RESULTS_DIR}")
    return head.stdout.strip(), bool(status.stdout.strip())


def sha256_files(paths) -> dict:
    """``{path: SHA-256 hex}`` of every file under each path (a directory's files in sorted order; a file itself)."""
    out = {}
    for base in map(Path, paths):
        files = sorted(p for p in base.rglob("*") if p.is_file()) if base.is_dir() else [base]
        for p in files:
            h = hashlib.sha256()
            with open(p, "rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
            out[str(p)] = h.hexdigest()
    return out


def peak_rss_kb() -> int:
    """The peak resident memory (KB) of this process's finished children (the largest one's, as getrusage says)."""
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss


def _routekit_version(repo: Path) -> str | None:
    """The ``__version__`` of the checkout that ran (its ``__init__.py``), else the installed distribution's."""
    init = repo / "__init__.py"
    if init.is_file():
        for line in init.read_text(encoding="utf-8").splitlines():
            if line.startswith("__version__"):
                return line.split("=", 1)[1].strip().strip("\"'")
    return _version("routekit")


def _utc(t: float) -> str:
    return datetime.fromtimestamp(t, timezone.utc).isoformat(timespec="seconds")


def provenance(
    argv: list[str],
    started: float,
    ended: float,
    *,
    data_dirs=(),
    jobs: int | str | None = None,
    peak_kb: int | None = None,
    repo: Path | None = None,
    git_at_start: tuple[str, bool] | None = None,
) -> dict:
    """The provenance block (module docstring) of a command ``argv`` run from ``started`` to ``ended`` (epoch
    seconds) on the data under ``data_dirs`` with ``--jobs jobs``. ``peak_kb`` defaults to :func:`peak_rss_kb`;
    ``repo`` (whose commit is recorded) to the routekit checkout this module lives in. ``git_at_start`` is
    :func:`git_state` taken before the command ran: the code that ran is the checkout's at the start (the
    command's own outputs, a tracked predictions file say, would otherwise make it look dirty at the end); a commit
    made while it ran is recorded as ``commit_at_end``."""
    repo = Path(repo) if repo is not None else Path(__file__).resolve().parents[2]
    end_commit, end_dirty = git_state(repo)
    commit, dirty = git_at_start if git_at_start is not None else (end_commit, end_dirty)
    return {
        "command": shlex.join(argv),
        "argv": list(argv),
        "routekit": _routekit_version(repo),
        "commit": commit,
        "dirty": dirty,
        "started": _utc(started),
        "ended": _utc(ended),
        "wall_seconds": round(ended - started, 2),
        "peak_rss_kb": peak_rss_kb() if peak_kb is None else peak_kb,
        "cores": os.cpu_count(),
        "jobs": None if jobs is None else int(jobs) if str(jobs).lstrip("-").isdigit() else jobs,
        "versions": package_versions(),
        "data_sha256": sha256_files(data_dirs),
        **({"commit_at_end": end_commit} if end_commit != commit else {}),
    }
