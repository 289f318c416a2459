"""Ctrl-C (a benchmark, not a test; issue 28, item 5): seconds from the first SIGINT to the end of the command.

Each command starts in its own session; once its worker processes are busy (or after a few seconds of work), one
or two SIGINTs (0.3 s apart) go to its whole process group, as a terminal's Ctrl-C does. Reported: the seconds to
the end, the exit status (target 130), whether stderr's last line is ``routekit: interrupted`` with no traceback,
how many lines it had printed on stdout (0, except for the demo, which prints each stage's table as the stage
ends), how many of its processes were still alive 0.5 s later (target 0), and the files left behind (no
temporary ``.NAME.*.tmp`` file of a half-done write; the demo's pictures of stages already finished stay).
Target: <= 2 s.

    python tests/benchmarks/interrupts.py [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

OFFICE = Path(__file__).resolve().parents[2] / "annotations" / "office"


def commands(tmp: Path) -> list[tuple[list[str], int]]:
    """(argv, worker processes to wait for) of commands that run for minutes when left alone."""
    return [
        (["segment", "cv", str(OFFICE), "--jobs", "2", "--max-iterations", "0", "--quiet"], 2),
        (["segment", "train", str(OFFICE), "-o", str(tmp / "m.crf"), "--max-iterations", "0", "--quiet"], 0),
        (["compare", str(OFFICE), "--jobs", "2", "--quiet"], 2),
        (["policy", "eval", "--jobs", "2", "--quiet", "--rounds", "25"], 2),
        (["demo", "-o", str(tmp / "demo"), "--quiet"], 2),
    ]


def workers(root: psutil.Process) -> int:
    n = 0
    for child in root.children(recursive=True):
        try:
            n += "resource_tracker" not in " ".join(child.cmdline())
        except psutil.Error:
            pass
    return n


def session_left(sid: int) -> int:
    n = 0
    for p in psutil.process_iter():
        try:
            n += os.getsid(p.pid) == sid and p.status() != psutil.STATUS_ZOMBIE
        except (psutil.Error, OSError):
            pass
    return n


def measure(argv: list[str], need: int, signals: int, cwd: Path) -> dict:
    proc = subprocess.Popen(
        [sys.executable, "-m", "routekit", *argv],
        cwd=cwd,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    root = psutil.Process(proc.pid)
    deadline = time.monotonic() + 120
    while workers(root) < need and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    time.sleep(3.0)
    sent = time.monotonic()
    for k in range(signals):
        os.killpg(proc.pid, signal.SIGINT)
        if k + 1 < signals:
            time.sleep(0.3)
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    took = time.monotonic() - sent
    time.sleep(0.5)
    lines = err.strip().splitlines()
    return {
        "command": argv[0] if argv[0] in ("compare", "demo") else " ".join(argv[:2]),
        "signals": signals,
        "seconds": round(took, 2),
        "exit": proc.returncode,
        "clean": bool(lines) and lines[-1] == "routekit: interrupted" and "Traceback" not in err,
        "stdout_lines": len(out.splitlines()),
        "left": session_left(proc.pid),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the measurements as JSON")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for argv, need in commands(tmp):
            for signals in (1, 2):
                rows.append(measure(argv, need, signals, tmp))
                if not args.json:
                    r = rows[-1]
                    print(
                        f"{r['seconds']:5.2f} s  exit {r['exit']}  {'clean' if r['clean'] else 'NOT CLEAN'}  "
                        f"{r['stdout_lines']:3d} stdout lines  {r['left']} left  {r['signals']} x Ctrl-C  {r['command']}",
                        flush=True,
                    )
        written = sorted(p.name for p in tmp.rglob("*") if p.is_file())
    half = [n for n in written if n.endswith(".tmp")]
    summary = {
        "rows": rows,
        "max_seconds": max(r["seconds"] for r in rows),
        "target_s": 2.0,
        "written": written,
        "half_written": half,
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"slowest {summary['max_seconds']:.2f} s (target <= 2 s); files written: {written or 'none'} "
            f"(half-written: {half or 'none'}); "
            f"load average {summary['load_average']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
