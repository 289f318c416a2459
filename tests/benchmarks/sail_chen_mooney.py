"""SAIL's published protocol in full, against Chen and Mooney (2011): a result, not a test (it was one; issue 35).

    python tests/benchmarks/sail_chen_mooney.py [--data ../shared/data/sail] [--jobs 2] [--json]

Runs ``evaluate_sail`` with its defaults (leave one map out; single sentences on the full pose, paragraphs on the
place executing the data's own sentences; start heading unknown; inner design selection; seed 0) on both tasks from
one training per fold, as ``routekit sail eval --task both`` does, and checks on each task that

* the exact map-constrained decoder (``crf+constrained``) beats standing still and Chen and Mooney's figure
  (54.40 % single sentences, 16.18 % paragraphs), is the mean of the three maps' figures and is not below the plain
  CRF's;
* grounding the actions in what the follower sees (``crf+grounded``) beats the exact decoder;
* every row equals the saved run (notebooks/policy_results/sail_eval_unknown.json, whose figures docs/sail.md and
  the README show).

It prints each task's rows and exits 1 naming each check that failed (110 s wall on the shared 2-core machine).
The suite checks the same comparisons on the saved run (tests/test_sail.py::test_saved_result_beats_chen_and_mooney)
and the protocol's bookkeeping on a subset of the corpus
(test_leave_one_map_out_on_a_subset_scores_each_map_as_published).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SAVED = ROOT / "notebooks" / "policy_results" / "sail_eval_unknown.json"
CHEN_MOONEY = {"single": 54.40, "paragraph": 16.18}


def checks(task: str, result: dict, saved: dict | None) -> list[str]:
    """The names of the checks ``result`` (one task's) fails."""
    rows = {r["front_end"]: r for r in result["rows"]}
    best = rows["crf+constrained"]
    failed = []
    for ok, what in (
        (result["protocol"] == "leave-one-map-out", "protocol is leave-one-map-out"),
        (
            (result["criterion"], result["segmentation"], result["start_heading"])
            == ("pose" if task == "single" else "place", "data", "unknown"),
            "published criterion, data segmentation, unknown start heading",
        ),
        (set(rows) == {"stand-still", "crf", "crf+paper-viterbi", "crf+constrained", "crf+grounded"}, "the five rows"),
        (best["accuracy"] > rows["stand-still"]["accuracy"], "crf+constrained beats standing still"),
        (set(best["per_map"]) == {"grid", "jelly", "l"}, "one figure per map"),
        (abs(best["accuracy"] - sum(best["per_map"].values()) / 3) <= 0.01, "the figure is the maps' mean"),
        (best["accuracy"] > CHEN_MOONEY[task], f"crf+constrained beats Chen and Mooney's {CHEN_MOONEY[task]}"),
        (best["accuracy"] >= rows["crf"]["accuracy"], "crf+constrained is not below crf"),
        (rows["crf+grounded"]["accuracy"] > best["accuracy"], "crf+grounded beats crf+constrained"),
        (saved is None or result["rows"] == saved[task]["rows"], f"the rows are the saved ones ({SAVED.name})"),
    ):
        if not ok:
            failed.append(f"{task}: {what}")
    return failed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/sail")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-saved", action="store_true", help="do not compare the rows with the saved run")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.backend.sail_eval import evaluate_sail

    t0 = time.perf_counter()
    result = evaluate_sail(args.data, "both", jobs=args.jobs, progress=not args.json)
    seconds = round(time.perf_counter() - t0, 1)
    saved = None if args.no_saved else json.loads(SAVED.read_text())["result"]
    failed = [f for task in ("single", "paragraph") for f in checks(task, result[task], saved)]
    rows = {t: {r["front_end"]: r["accuracy"] for r in result[t]["rows"]} for t in ("single", "paragraph")}
    if args.json:
        print(json.dumps({"seconds": seconds, "rows": rows, "chen_mooney": CHEN_MOONEY, "failed": failed}, indent=1))
    else:
        for task, figures in rows.items():
            print(f"{task} (Chen and Mooney {CHEN_MOONEY[task]:.2f}):")
            for name, accuracy in figures.items():
                print(f"  {name:20} {accuracy:6.2f}")
        print(f"{seconds} s; " + ("every check holds" if not failed else "FAILED: " + "; ".join(failed)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
