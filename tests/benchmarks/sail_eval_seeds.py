"""`routekit sail eval` over several seeds and both start-heading conventions, as one command (docs/sail.md's seed
table; saved as ``notebooks/policy_results/sail_eval_seeds.json`` through ``results.py --run sail_eval_seeds``).

Runs ``routekit sail eval --data DIR --task both --start-heading H --seed S --jobs J --json`` for every convention
``H`` and seed ``S``, one after the other, and prints ``{"seeds": {H: {S: {"command", "single", "paragraph"}}},
"seconds": {"H seed S": wall seconds}}``: each run's rows, start-heading split and inner choices as the command
printed them (its ``provenance`` and predictions aside). A failing run stops the script with its exit status.

    python tests/benchmarks/sail_eval_seeds.py [--data ../shared/data/sail] [--seeds 0 1 2 3 4] [--jobs 2] --json
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/sail")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--start-heading", nargs="+", default=["unknown", "given"], choices=["unknown", "given"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true", help="print JSON (the only output)")
    args = ap.parse_args(argv)
    seeds: dict = {}
    seconds: dict = {}
    for heading in args.start_heading:
        for seed in args.seeds:
            command = ["routekit", "sail", "eval", "--data", args.data, "--task", "both"]
            command += ["--start-heading", heading, "--seed", str(seed), "--jobs", str(args.jobs), "--json"]
            print(f"sail_eval_seeds: {heading} seed {seed}", file=sys.stderr)
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "routekit", *command[1:], "--quiet"], stdout=subprocess.PIPE)
            if done.returncode:
                print(f"sail_eval_seeds: {shlex.join(command)} exited {done.returncode}", file=sys.stderr)
                return done.returncode
            seconds[f"{heading} seed {seed}"] = round(time.perf_counter() - t0, 2)
            result = json.loads(done.stdout)
            seeds.setdefault(heading, {})[str(seed)] = {
                "command": shlex.join(command),
                **{task: result[task] for task in ("single", "paragraph")},
            }
    print(json.dumps({"seeds": seeds, "seconds": seconds}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
