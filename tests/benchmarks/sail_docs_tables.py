"""Print docs/sail.md's tables from the saved `routekit sail eval` results (notebooks/policy_results/sail_eval_*.json).

    python tests/benchmarks/sail_docs_tables.py

The saved files are the commands' own ``--json`` output (seed 0 in full: sail_eval_unknown.json and
sail_eval_given.json; every seed's rows: sail_eval_seeds.json). tests/test_sail_docs.py checks the docs' tables
against the same files without this script.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from pathlib import Path

from routekit.backend.sail_tables import PUBLISHED, PUBLISHED_START_HEADING

ROOT = Path(__file__).resolve().parents[2]
SAVED = ROOT / "notebooks" / "policy_results"
GIVEN_SYSTEMS = {"Mei et al. 2016"}  # in effect told the start heading (NOTES.md)


def load(name: str) -> dict:
    return json.loads((SAVED / name).read_text())


def convention(name: str) -> str:
    text = PUBLISHED_START_HEADING[name]
    return text if text != "not stated in the notes" else "convention not stated in the notes; shown under unknown"


def main_table(task: str, unknown: dict, given: dict) -> str:
    col = 0 if task == "single" else 1
    what = "single: final pose" if task == "single" else "paragraph: final place"
    head = f"| {what} | heading unknown | grid | jelly | l | heading given | grid | jelly | l |"
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    g = {r["front_end"]: r for r in given[task]["rows"]}
    for r in unknown[task]["rows"]:
        s = g[r["front_end"]]
        lines.append(
            f"| routekit {r['front_end']} | **{r['accuracy']:.2f}** | "
            + " | ".join(f"{r['per_map'][m]:.2f}" for m in ("grid", "jelly", "l"))
            + f" | **{s['accuracy']:.2f}** | "
            + " | ".join(f"{s['per_map'][m]:.2f}" for m in ("grid", "jelly", "l"))
            + " |"
        )
    for name, figures in PUBLISHED.items():
        v = figures[col]
        if v is None:
            continue
        cells = ["", "", "", "", "", "", "", ""]
        cells[4 if name in GIVEN_SYSTEMS else 0] = f"{v:.2f}"
        lines.append(f"| {name} ({convention(name)}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def seeds_table(seeds: dict) -> str:
    cols = [("single", "unknown"), ("single", "given"), ("paragraph", "unknown"), ("paragraph", "given")]
    lines = [
        "| seed | single, heading unknown | single, heading given | paragraph, heading unknown | "
        "paragraph, heading given |",
        "|---|---|---|---|---|",
    ]
    values = {c: [] for c in cols}
    for seed in sorted(seeds["unknown"], key=int):
        row = []
        for task, conv in cols:
            acc = next(r["accuracy"] for r in seeds[conv][seed][task]["rows"] if r["front_end"] == "crf+grounded")
            values[task, conv].append(acc)
            row.append(f"{acc:.2f}")
        lines.append(f"| {seed} | " + " | ".join(row) + " |")
    lines.append("| mean | " + " | ".join(f"{statistics.mean(values[c]):.2f}" for c in cols) + " |")
    lines.append("| min - max | " + " | ".join(f"{min(values[c]):.2f} - {max(values[c]):.2f}" for c in cols) + " |")
    lines.append("| sd | " + " | ".join(f"{statistics.stdev(values[c]):.2f}" for c in cols) + " |")
    return "\n".join(lines)


def split_table(unknown: dict, given: dict) -> str:
    lines = [
        "| single: final pose | known start: items | accuracy | unknown start: items | accuracy, heading "
        "unknown | accuracy, heading given |",
        "|---|---|---|---|---|---|",
    ]
    g = given["single"]["start_heading_split"]
    for row, split in unknown["single"]["start_heading_split"].items():
        k, u = split["known"], split["unknown"]
        lines.append(
            f"| routekit {row} | {k['items']} | {k['accuracy']:.2f} | {u['items']} | {u['accuracy']:.2f} "
            f"| {g[row]['unknown']['accuracy']:.2f} |"
        )
    return "\n".join(lines)


def inner_table(unknown: dict, given: dict) -> str:
    lines = [
        "| convention | test map | lexicon | min count / lift | left out | epochs | inner accuracy, chosen | "
        "inner accuracy, fixed design |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for conv, res in (("unknown", unknown), ("given", given)):
        for m, rec in res["single"]["inner_selection"].items():
            c = rec["chosen"]
            thresholds = "-" if c["lexicon"] == "names" else f"{c['min_count']} / {c['min_lift']:g}"
            lines.append(
                f"| {conv} | {m} | {c['lexicon']} | {thresholds} | {', '.join(c['dropped']) or 'nothing'} "
                f"| {c['epochs']} | {rec['chosen_inner_accuracy']:.2f} | "
                f"{rec['fixed_design_inner_accuracy']:.2f} |"
            )
    return "\n".join(lines)


def choice_counts(seeds: dict) -> str:
    counts = {k: Counter() for k in ("lexicon", "dropped", "epochs")}
    n = 0
    for conv in seeds.values():
        for run in conv.values():
            for c in run["single"]["chosen"].values():
                n += 1
                lex = c["lexicon"] if c["lexicon"] == "names" else f"{c['lexicon']} {c['min_count']}/{c['min_lift']:g}"
                counts["lexicon"][lex] += 1
                counts["dropped"][", ".join(c["dropped"]) or "nothing"] += 1
                counts["epochs"][str(c["epochs"])] += 1
    lines = [f"| choice (of {n} folds: 2 conventions x 5 seeds x 3 maps) | how often |", "|---|---|"]
    for key, title in (("lexicon", "lexicon"), ("dropped", "left out"), ("epochs", "epochs")):
        for value, k in counts[key].most_common():
            lines.append(f"| {title}: {value} | {k} |")
    return "\n".join(lines)


if __name__ == "__main__":
    unknown, given = load("sail_eval_unknown.json")["result"], load("sail_eval_given.json")["result"]
    seeds = load("sail_eval_seeds.json")["seeds"]
    for title, table in (
        ("single", main_table("single", unknown, given)),
        ("paragraph", main_table("paragraph", unknown, given)),
        ("seeds", seeds_table(seeds)),
        ("split", split_table(unknown, given)),
        ("inner", inner_table(unknown, given)),
        ("choices", choice_counts(seeds)),
    ):
        print(f"<!-- {title} -->\n{table}\n")
