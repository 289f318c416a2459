"""``policy decode --text`` end to end (a benchmark, not a test; issue 33 item 6): process start, imports, the floor's
environment and decoder space, the model file read, the sentence tokenised, tagged and decoded, the JSON printed.

Target: <= 2 s on a map-only floor, after one unmeasured warm-up run (which fills the roadmap and decoder-space
caches, the OS file cache and the bytecode caches). Each run is a fresh ``python -m routekit`` process; the median
and the fastest of ``--repeat`` runs are reported, then (in one more process) how long each stage takes, in wall
and CPU seconds (CPU time is the steadier figure on a machine other work shares), so a slow total says where the
time goes.

    python tests/benchmarks/stata_decode_text.py --data ../shared/data/stata8 --model stata8.decoder \\
        [--start R10] [--text "..."] [--repeat 5] [--json]

Without ``--model`` a model is trained first (``policy train --env stata --config global-decoder``, 1-3 minutes on
floor 8) into a temporary folder, on ``--train-data`` (default ``--data``): a map-only floor such as the first
floor's is timed with a model of floor 8::

    python tests/benchmarks/stata_decode_text.py --data ../shared/data/stata1-map --train-data ../shared/data/stata8 \\
        --start R5 --text "Walk past the elevators and go to the tables near the windows." --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TEXT = "Go down the hall past the elevators and take the second door on the right."

STAGES = r"""
import json, sys, time
t = [("start", time.perf_counter(), time.process_time())]
def mark(name):
    t.append((name, time.perf_counter(), time.process_time()))
from routekit.follow.stata import model_file, space_cache, typed_sentence
from routekit.follow.stata.environment import stata_environment

mark("imports")
doc = model_file.read_model_document(sys.argv[2])
mark("model file read and checked")
env = stata_environment(sys.argv[1])
mark("environment (roadmap, place graph)")
model = model_file.model_from_document(doc, sys.argv[2])
mark("decoder and tagger built")
space = space_cache.cached_space(env)
mark("decoder space (disk cache)")
tokens, sdcs = typed_sentence.text_sdcs(model, sys.argv[4])
mark("tokenised and tagged")
decoded = model.decoder.decode(space, sdcs, sys.argv[3])
mark("decoded")
typed_sentence.decoded_json(model.decoder, space, tokens, sdcs, decoded)
mark("grounded objects and JSON")
print(json.dumps({b[0]: [round(b[1] - a[1], 3), round(b[2] - a[2], 3)] for a, b in zip(t, t[1:])}))
"""


def run(argv: list[str]) -> tuple[float, subprocess.CompletedProcess]:
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, *argv],
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    return time.perf_counter() - started, done


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True, help="a Stata-style floor directory")
    ap.add_argument("--model", help="a decoder model file (default: train one on --train-data first)")
    ap.add_argument(
        "--train-data",
        help="without --model: the floor (with directions) to train the model on (default --data); a map-only "
        "floor's timing trains on another floor",
    )
    ap.add_argument("--start", default="R10", help="start region (default R10)")
    ap.add_argument("--text", default=TEXT)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        model, trained = args.model, None
        if model is None:
            model = str(Path(tmp) / "bench.decoder")
            seconds, done = run(
                [
                    "-m",
                    "routekit",
                    "policy",
                    "train",
                    "--env",
                    "stata",
                    "--config",
                    "global-decoder",
                    "--data",
                    args.train_data or args.data,
                    "-o",
                    model,
                    "--quiet",
                ]
            )
            if done.returncode:
                sys.exit(done.stderr)
            print(f"trained {model} in {seconds:.1f} s", file=sys.stderr)
            trained = {"floor": args.train_data or args.data, "seconds": round(seconds, 1)}
        argv = [
            "-m",
            "routekit",
            "policy",
            "decode",
            "--env",
            "stata",
            "--data",
            args.data,
            "--model",
            model,
            "--text",
            args.text,
            "--start",
            args.start,
            "--json",
        ]
        times = []
        for k in range(args.repeat + 1):
            seconds, done = run(argv)
            if done.returncode:
                sys.exit(done.stderr)
            if k:  # the first run warms the caches
                times.append(seconds)
        sdcs = len(json.loads(done.stdout)["sdcs"])
        _, stages = run(["-c", STAGES, args.data, model, args.start, args.text])
        if stages.returncode:
            sys.exit(stages.stderr)
        result = {
            "command": "routekit " + " ".join(argv[2:]),
            "runs": len(times),
            "median_s": round(statistics.median(times), 3),
            "min_s": round(min(times), 3),
            "max_s": round(max(times), 3),
            "sdcs": sdcs,
            "target_s": 2.0,
            "stages_s": json.loads(stages.stdout),
            "load_average": list(os.getloadavg()),
            "model_trained": trained,
        }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(
            f"policy decode --text: median {result['median_s']:.2f} s, fastest {result['min_s']:.2f} s, slowest "
            f"{result['max_s']:.2f} s over {result['runs']} runs after a warm-up ({sdcs} SDCs; target 2 s)"
        )
        print(f"  {'stage (one more process)':36} {'wall s':>7} {'CPU s':>7}")
        for name, (wall, cpu) in result["stages_s"].items():
            print(f"  {name:36} {wall:7.3f} {cpu:7.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
