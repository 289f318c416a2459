"""Run a benchmark script once per ``--params`` value and print its JSON outputs as the rows of one result.

A design record (docs/stata-decoder.md's "What was tried") is one run of a script per design variant; this driver
makes the whole record one command, so ``results.py --run`` can regenerate it with one provenance block::

    python tests/benchmarks/one_run_per_row.py --script tests/benchmarks/stata_decoder_design.py \\
        --params-each '[{"epochs": 0}, {"epochs": 3}]' -- --space '{"max_move": 30}' --jobs 2 --json

The script is the one in the checkout this driver lives in (``save_result.py --checkout DIR --script-from COMMIT``
writes this driver into an older worktree, whose own script then runs on its own code). Every argument after
``--`` goes to every run; each run's ``--params`` is one element of ``--params-each`` (a JSON list). The output is
``{"script", "args", "rows"}``, the rows in the order given; a run that fails stops the driver with its message.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--script", required=True, help="the benchmark script, relative to the checkout")
    ap.add_argument("--params-each", required=True, help="a JSON list: one --params value per run")
    ap.add_argument("rest", nargs=argparse.REMAINDER, help="-- then the arguments every run gets")
    args = ap.parse_args()
    try:
        each = json.loads(args.params_each)
    except json.JSONDecodeError as exc:
        ap.error(f"--params-each: not JSON ({exc})")
    if not isinstance(each, list) or not all(isinstance(p, dict) for p in each):
        ap.error("--params-each: give a JSON list of objects")
    script = ROOT / args.script
    if not script.is_file():
        ap.error(f"--script: {script} is not a file")
    rest = args.rest[1:] if args.rest[:1] == ["--"] else args.rest
    rows = []
    for k, params in enumerate(each, 1):
        argv = [sys.executable, str(script), "--params", json.dumps(params), *rest]
        done = subprocess.run(argv, stdout=subprocess.PIPE, text=True)
        if done.returncode:
            sys.exit(f"one_run_per_row: run {k} ({json.dumps(params)}) exited {done.returncode}")
        rows.append(json.loads(done.stdout))
        print(f"  run {k}/{len(each)} done", file=sys.stderr)
    print(json.dumps({"script": args.script, "args": rest, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
