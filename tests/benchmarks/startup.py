"""Start-up (a benchmark, not a test; issue 28, item 4): how long ``routekit --help`` takes, what it imports, and
how long every command takes to report a missing or bad input file.

Targets: ``routekit --help`` <= 0.5 s; any command's one-line error about a missing or bad input <= 1.5 s.
Each command runs in a fresh process of the installed ``routekit`` (``python -m routekit``), ``--repeat`` times
(the median is reported, after one unmeasured warm-up run that fills the OS file cache and the bytecode caches).
``python -X importtime`` of ``routekit --help`` gives the import time and the heaviest modules it loads; a command
line that imports numpy, networkx, scikit-learn, spaCy or matplotlib before it knows its input is bad shows up
here as a slow row.

    python tests/benchmarks/startup.py [--repeat 3] [--json]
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

HERE = Path(__file__).resolve().parents[1]
BAD = HERE / "bad_inputs"
OFFICE = HERE.parent / "annotations" / "office"


def cases(tmp: Path) -> list[tuple[str, list[str]]]:
    """(what is wrong, argv) for every command: missing files, directories where files belong, broken content."""
    empty = tmp / "empty-dir"
    empty.mkdir(exist_ok=True)
    junk = tmp / "policy.json"
    junk.write_text("{not json")
    conll = tmp / "bad.conll"
    conll.write_text("He PRP B-NP\nran VBD X-VP\n")
    missing = str(tmp / "missing")
    out = str(tmp / "out")
    return [
        ("missing model", ["segment", "tag", "--model", missing, "go", "left"]),
        ("truncated model", ["segment", "tag", "--model", str(BAD / "truncated.crf"), "go", "left"]),
        ("zero-label model", ["segment", "tag", "--model", str(BAD / "zero_labels.crf"), "go", "left"]),
        ("empty corpus", ["segment", "train", str(BAD / "empty_corpus.jsonl"), "-o", out + ".crf"]),
        ("output is a directory", ["segment", "train", str(OFFICE), "-o", str(empty)]),
        ("bad JSON corpus", ["segment", "cv", str(BAD / "bad_json.jsonl")]),
        ("bad JSON corpus", ["segment", "tune", str(BAD / "bad_json.jsonl")]),
        ("missing CoNLL file", ["segment", "conll", missing]),
        ("malformed CoNLL file", ["segment", "conll", str(conll), str(conll)]),
        ("truncated model", ["sdc", "extract", "--model", str(BAD / "truncated.crf"), "go", "left"]),
        ("missing floor dir", ["sdc", "train", "--data", missing, "-o", out + ".crf"]),
        ("empty floor dir", ["sdc", "eval", "--data", str(empty)]),
        ("bad JSON corpus", ["corpus", "check", str(BAD / "bad_json.jsonl"), "--maps", str(BAD / "maps")]),
        ("missing corpus", ["corpus", "stats", missing]),
        ("bad JSON corpus", ["corpus", "convert", str(BAD / "bad_json.jsonl"), "-o", out + ".conll"]),
        ("dangling edge", ["map", "show", str(BAD / "dangling_edge.json"), "-o", out + ".png"]),
        ("map is a directory", ["map", "show", str(empty), "-o", out + ".png"]),
        ("empty floor dir", ["map", "show", "--stata", str(empty), "-o", out + ".png"]),
        ("missing map", ["map", "moves", missing, "--pose", "A1@0"]),
        ("bad JSON corpus", ["compare", str(BAD / "bad_json.jsonl"), "--maps", str(BAD / "maps")]),
        ("empty SAIL dir", ["sail", "labels", "--data", str(empty)]),
        ("empty SAIL dir", ["sail", "eval", "--data", str(empty)]),
        ("empty floor dir", ["policy", "eval", "--env", "stata", "--data", str(empty)]),
        ("empty SAIL dir", ["policy", "train", "--env", "sail", "--data", str(empty), "-o", out + ".json"]),
        ("empty floor dir", ["policy", "decode", "--env", "stata", "--data", str(empty), "-o", out + ".png"]),
        ("missing policy", ["policy", "show", "--model", missing, "-o", out + ".png"]),
        ("broken policy", ["policy", "show", "--model", str(junk), "-o", out + ".png"]),
        ("broken policy", ["policy", "eval", "--model", str(junk)]),
        ("corpus dir without maps", ["demo", "--corpus", str(empty), "-o", out]),
    ]


def timed(argv: list[str], repeat: int) -> tuple[float, subprocess.CompletedProcess]:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    runs = []
    for k in range(repeat + 1):
        started = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-m", "routekit", *argv], capture_output=True, text=True, env=env, timeout=600
        )
        if k:  # the first run warms the caches
            runs.append(time.perf_counter() - started)
    return statistics.median(runs), done


def import_profile() -> dict:
    """``python -X importtime -m routekit --help``: total import time and the five heaviest modules it loads."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "routekit", "--help"], capture_output=True, text=True
    )
    rows = []
    for line in done.stderr.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        _, self_us, cumulative, name = line.replace("import time:", "|").split("|")
        rows.append((int(cumulative), int(self_us), name[1:]))  # nested imports are indented by two spaces a level
    top_level = [r for r in rows if not r[2].startswith(" ")]
    heavy = sorted(top_level, reverse=True)[:5]
    loaded = {name.strip() for _, _, name in rows}
    return {
        "import_s": round(sum(r[0] for r in top_level) / 1e6, 3),
        "modules": len(rows),
        "heaviest": [{"module": n.strip(), "cumulative_s": round(c / 1e6, 3)} for c, _, n in heavy],
        "loads": {m: m in loaded for m in ("numpy", "networkx", "sklearn", "spacy", "matplotlib", "joblib")},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="measured runs per command (default 3; median reported)")
    ap.add_argument("--json", action="store_true", help="print the measurements as JSON")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        help_s, done = timed(["--help"], args.repeat)
        assert done.returncode == 0, done.stderr
        rows = []
        for what, argv in cases(tmp):
            seconds, done = timed(argv, args.repeat)
            lines = done.stderr.strip().splitlines()
            name = argv[0] if argv[0] in ("compare", "demo") else " ".join(argv[:2])
            rows.append(
                {
                    "command": name,
                    "input": what,
                    "seconds": round(seconds, 3),
                    "exit": done.returncode,
                    "one_line": bool(lines)
                    and lines[-1].startswith("routekit: error: ")
                    and "Traceback" not in done.stderr
                    and sum("error" in x for x in lines) == 1,
                    "message": lines[-1] if lines else "",
                }
            )
        left = sorted(p.name for p in tmp.iterdir())
    result = {
        "help_s": round(help_s, 3),
        "help_target_s": 0.5,
        "importtime": import_profile(),
        "bad_input_target_s": 1.5,
        "bad_input_max_s": max(r["seconds"] for r in rows),
        "bad_inputs": rows,
        "written": [n for n in left if n not in ("empty-dir", "policy.json", "bad.conll")],
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        imp = result["importtime"]
        print(
            f"routekit --help: {result['help_s']:.3f} s (target <= 0.5 s); -X importtime: {imp['import_s']:.3f} s "
            f"in {imp['modules']} modules; heaviest: "
            + ", ".join(f"{h['module']} {h['cumulative_s']:.3f} s" for h in imp["heaviest"])
        )
        print("  --help imports " + ", ".join(f"{m} {'yes' if v else 'no'}" for m, v in imp["loads"].items()))
        print(f"bad inputs (target <= 1.5 s each; slowest {result['bad_input_max_s']:.3f} s):")
        for r in rows:
            flag = "" if r["one_line"] and r["exit"] in (1, 2) and r["seconds"] <= 1.5 else "   <-- check"
            print(
                f"  {r['seconds']:6.3f} s  exit {r['exit']}  {r['command']:<16} {r['input']:<24} {r['message'][:90]}{flag}"
            )
        print(f"files written: {result['written'] or 'none'}; load average {result['load_average']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
