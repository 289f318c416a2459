"""Run a routekit command that prints JSON and save its result with a provenance block, atomically.

    python tests/benchmarks/save_result.py -o notebooks/policy_results/NAME.json -- \\
        routekit policy eval --env stata --data ../shared/data/stata8 --protocol unseen-regions --json --jobs 2
    python tests/benchmarks/save_result.py -o notebooks/policy_results/NAME.json -- \\
        python tests/benchmarks/stata_policy_speed.py --json      # a benchmark script that prints JSON

The saved file is ``{"command", "argv", "wall_seconds", "peak_rss_kb", "provenance", "result"}``: the command as
typed (``routekit ...``, shell-quoted with :func:`shlex.join` so that it re-runs as written) and its argv, the wall
time and the peak resident memory of the command's processes (its workers included: the largest child's, as
``getrusage`` reports), and ``provenance``, written by ``routekit.segment.plumbing.provenance`` (the one function
for every saved result): the same four, routekit's version and commit (with a dirty flag), start and end time
(UTC), the machine's cores and the ``--jobs`` given, the versions of python, numpy, python-crfsuite, scikit-learn,
networkx and spaCy, and the SHA-256 of every file under each ``--data`` directory and each ``--reads`` path (the
data a command reads without a ``--data`` option: the embedded office corpus, say).
``--checkout DIR`` runs another checkout's code (``results.py --run`` makes a worktree at a registered commit,
for a record of the code before a change) from this directory, and records that checkout's commit.
``--script-from COMMIT`` (with ``--checkout``) first writes the benchmark script the command runs, as it is at
``COMMIT``, into that checkout: a script that came after the code it measures (issue 33's factor script was written
at 21478e7 and run on its parent's code) or a driver that runs the checkout's own script once per row; the block
records it as ``script_from`` ``{"path", "commit", "sha256"}``.
The command's stderr (progress) passes through; a command that fails leaves no file.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _option(command: list[str], name: str) -> list[str]:
    """Every value given to ``name`` in ``command`` (``--data DIR`` or ``--data=DIR``)."""
    out = [command[k + 1] for k, a in enumerate(command[:-1]) if a == name]
    return out + [a.split("=", 1)[1] for a in command if a.startswith(name + "=")]


def provenance(command: list[str], started: float, ended: float, git_at_start=None, reads=(), repo=None) -> dict:
    """The provenance block of a saved result: :func:`routekit.segment.plumbing.provenance.provenance`'s, on the
    ``--data`` directories of ``command`` and the other data it ``reads``, its ``--jobs``, with the checkout's state
    when it started."""
    from routekit.segment.plumbing.provenance import provenance as block

    jobs = _option(command, "--jobs")
    return block(
        command,
        started,
        ended,
        data_dirs=[*_option(command, "--data"), *reads],
        jobs=jobs[0] if jobs else None,
        git_at_start=git_at_start,
        repo=repo,
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-o", "--output", required=True, type=Path)
    ap.add_argument(
        "--checkout",
        type=Path,
        metavar="DIR",
        help="run that checkout's routekit (a worktree at an older commit, say) and record its commit",
    )
    ap.add_argument(
        "--reads",
        action="append",
        default=[],
        metavar="PATH",
        help="data the command reads besides its --data directories (hashed too); repeatable",
    )
    ap.add_argument(
        "--script-from",
        metavar="COMMIT",
        help="with --checkout: run the command's benchmark script as it is at COMMIT (recorded as script_from)",
    )
    ap.add_argument("command", nargs=argparse.REMAINDER, help="-- then the routekit command (prints JSON)")
    args = ap.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command or command[0] not in ("routekit", "python"):
        ap.error("give the command after --, starting with routekit (or python, for a benchmark script)")
    if args.script_from and not (args.checkout and command[0] == "python" and len(command) > 1):
        ap.error("--script-from needs --checkout and a python benchmark script command")
    from routekit.segment.plumbing.provenance import git_state

    script_from = None
    if args.script_from:
        import hashlib

        shown = subprocess.run(
            ["git", "show", f"{args.script_from}:{command[1]}"], cwd=args.checkout, capture_output=True
        )
        if shown.returncode:
            why = shown.stderr.decode(errors="replace").strip().splitlines()[-1:] or ["git show failed"]
            ap.error(f"--script-from: {args.script_from}:{command[1]} is not in {args.checkout}'s history ({why[0]})")
        text = shown.stdout
        (args.checkout / command[1]).write_bytes(text)
        commit = subprocess.run(
            ["git", "rev-parse", args.script_from], cwd=args.checkout, capture_output=True, text=True, check=True
        ).stdout.strip()
        script_from = {"path": command[1], "commit": commit, "sha256": hashlib.sha256(text).hexdigest()}
    checkout = args.checkout or Path(__file__).resolve().parents[2]
    at_start = git_state(checkout)
    started = time.time()
    argv = (
        [sys.executable, "-m", "routekit", *command[1:]] if command[0] == "routekit" else [sys.executable, *command[1:]]
    )
    env = None
    if args.checkout:  # that checkout's routekit (and its benchmark scripts), run from here
        link = Path(tempfile.mkdtemp(prefix="routekit-checkout-"))
        (link / "routekit").symlink_to(args.checkout.resolve(), target_is_directory=True)
        env = {**os.environ, "PYTHONPATH": str(link)}
        if command[0] == "python" and len(argv) > 1 and not Path(argv[1]).is_absolute():
            argv[1] = str(args.checkout.resolve() / argv[1])
    proc = subprocess.run(argv, stdout=subprocess.PIPE, text=True, env=env)
    ended = time.time()
    if proc.returncode:
        print(f"save_result: the command exited {proc.returncode}; nothing written", file=sys.stderr)
        return proc.returncode
    result = json.loads(proc.stdout)
    prov = provenance(command, started, ended, at_start, args.reads, repo=checkout)
    if script_from:
        prov["script_from"] = script_from
    doc = {
        "command": prov["command"],
        "argv": prov["argv"],
        "wall_seconds": prov["wall_seconds"],
        "peak_rss_kb": prov["peak_rss_kb"],
        "provenance": prov,
        "result": result,
    }
    tmp = args.output.with_suffix(args.output.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    os.replace(tmp, args.output)
    print(f"wrote {args.output} ({doc['wall_seconds']} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
