"""Run a routekit command that prints JSON and save its result with a provenance block, atomically.

    python tests/benchmarks/save_result.py -o notebooks/policy_results/NAME.json -- \\
        routekit policy eval --env stata --data ../shared/data/stata8 --protocol unseen-regions --json --jobs 2
    python tests/benchmarks/save_result.py -o notebooks/policy_results/NAME.json -- \\
        python tests/benchmarks/stata_policy_speed.py --json      # a benchmark script that prints JSON

The saved file is ``{"command", "wall_seconds", "peak_rss_kb", "provenance", "result"}``: the command as typed
(``routekit ...``), the wall time and the peak resident memory of the command's processes (its workers included:
the largest child's, as ``getrusage`` reports), and ``provenance`` -- routekit's version and commit (with a dirty
flag), start and end time (UTC), the machine's cores and the ``--jobs`` given, the versions of python, numpy,
python-crfsuite, scikit-learn, networkx and spaCy, and the SHA-256 of every file under each ``--data`` directory.
The command's stderr (progress) passes through; a command that fails leaves no file.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import resource
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _version(name: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _data_files(command: list[str]) -> dict:
    out = {}
    for k, arg in enumerate(command[:-1]):
        if arg == "--data":
            base = Path(command[k + 1])
            files = sorted(p for p in base.rglob("*") if p.is_file()) if base.is_dir() else [base]
            for p in files:
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()


def provenance(command: list[str], started: float, ended: float) -> dict:
    """The provenance block of a saved result (module docstring)."""
    jobs = next((command[k + 1] for k, a in enumerate(command[:-1]) if a == "--jobs"), None)
    return {
        "routekit": _version("routekit"),
        "commit": _git("rev-parse", "HEAD"),
        "dirty": bool(_git("status", "--porcelain", "--untracked-files=no")),
        "started": datetime.fromtimestamp(started, timezone.utc).isoformat(timespec="seconds"),
        "ended": datetime.fromtimestamp(ended, timezone.utc).isoformat(timespec="seconds"),
        "cores": os.cpu_count(),
        "jobs": None if jobs is None else int(jobs),
        "versions": {
            "python": platform.python_version(),
            "numpy": _version("numpy"),
            "python-crfsuite": _version("python-crfsuite"),
            "scikit-learn": _version("scikit-learn"),
            "networkx": _version("networkx"),
            "spacy": _version("spacy"),
        },
        "data_sha256": _data_files(command),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", required=True, type=Path)
    ap.add_argument("command", nargs=argparse.REMAINDER, help="-- then the routekit command (prints JSON)")
    args = ap.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command or command[0] not in ("routekit", "python"):
        ap.error("give the command after --, starting with routekit (or python, for a benchmark script)")
    started = time.time()
    argv = (
        [sys.executable, "-m", "routekit", *command[1:]] if command[0] == "routekit" else [sys.executable, *command[1:]]
    )
    proc = subprocess.run(argv, stdout=subprocess.PIPE, text=True)
    ended = time.time()
    if proc.returncode:
        print(f"save_result: the command exited {proc.returncode}; nothing written", file=sys.stderr)
        return proc.returncode
    result = json.loads(proc.stdout)
    doc = {
        "command": " ".join(command),
        "wall_seconds": round(ended - started, 2),
        "peak_rss_kb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
        "provenance": provenance(command, started, ended),
        "result": result,
    }
    tmp = args.output.with_suffix(args.output.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    os.replace(tmp, args.output)
    print(f"wrote {args.output} ({doc['wall_seconds']} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
