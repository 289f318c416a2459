"""`routekit demo` wall time, stage by stage (a benchmark, not a test; issue 28's target: <= 60 s on 2 cores).

Runs the installed ``routekit demo`` into a temporary folder, reads its stage lines on stderr
(``routekit demo [k/N] stage (t s)``) and reports each stage's wall time, the total, and the CPU seconds of the
whole process tree (the command and its worker processes, sampled with psutil every 0.2 s, so workers that exit
before routekit are counted too). The machine's load average before and after says whether other work shared
the cores: on a machine shared with other jobs the wall time grows with their load, the CPU seconds do not.

    python tests/benchmarks/demo_time.py [--repeat 3] [--json]

With ``--repeat N`` the demo runs N times and the report is the median run's (every run's wall time in
``runs_s``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

import psutil

STAGE = re.compile(r"^routekit demo \[(\d+)/(\d+)\] (.*) \(([\d.]+) s\)$")


def run_demo() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        load_before = os.getloadavg()
        started = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-m", "routekit", "demo", "-o", tmp],
            cwd=tmp,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        cpu: dict[int, float] = {}
        done = threading.Event()

        def sample():
            root = psutil.Process(proc.pid)
            while not done.is_set():
                try:
                    for p in [root, *root.children(recursive=True)]:
                        try:
                            t = p.cpu_times()
                            cpu[p.pid] = t.user + t.system
                        except psutil.Error:
                            pass
                except psutil.Error:
                    break
                time.sleep(0.2)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
        stages = []
        for line in proc.stderr:
            m = STAGE.match(line.strip())
            if m:
                stages.append(
                    {
                        "stage": int(m[1]),
                        "of": int(m[2]),
                        "name": m[3],
                        "started_s": round(time.perf_counter() - started, 2),
                    }
                )
        out = proc.stdout.read()
        proc.wait()
        wall = time.perf_counter() - started
        done.set()
        sampler.join()
        pictures = sorted(os.listdir(tmp))
    for a, b in zip(stages, stages[1:] + [{"started_s": round(wall, 2)}]):
        a["wall_s"] = round(b["started_s"] - a["started_s"], 2)
    return {
        "returncode": proc.returncode,
        "wall_s": round(wall, 2),
        "cpu_s": round(sum(cpu.values()), 1),
        "processes": len(cpu),
        "cores": os.cpu_count(),
        "load_before": [round(x, 2) for x in load_before],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "stages": stages,
        "pictures": pictures,
        "stdout_lines": len(out.splitlines()),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the measurements as JSON")
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="runs of the demo (default 1); the report is the median run's, with every run's wall time in 'runs_s' "
        "(this machine's timings vary between runs by tens of percent)",
    )
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error("--repeat: give 1 or more")
    runs = []
    for k in range(args.repeat):
        runs.append(run_demo())
        if args.repeat > 1:
            print(f"  run {k + 1}/{args.repeat}: {runs[-1]['wall_s']:.1f} s", file=sys.stderr, flush=True)
    r = sorted(runs, key=lambda x: x["wall_s"])[(len(runs) - 1) // 2]  # the median run (the lower of two middles)
    r = {**r, "runs_s": [x["wall_s"] for x in runs], "returncode": max(x["returncode"] for x in runs)}
    if args.json:
        print(json.dumps(r, indent=2))
        return 0 if r["returncode"] == 0 else 1
    for s in r["stages"]:
        print(f"[{s['stage']}/{s['of']}] {s['wall_s']:6.1f} s  {s['name']}")
    print(
        f"routekit demo: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} CPU-s in {r['processes']} processes on "
        f"{r['cores']} cores (target <= 60 s wall); load average {r['load_before'][0]} before, "
        f"{r['load_after'][0]} after; exit {r['returncode']}; pictures {', '.join(r['pictures'])}"
    )
    return 0 if r["returncode"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
