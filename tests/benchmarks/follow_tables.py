"""docs/following.md's office and SAIL Table I, and Table 4 on the office corpus (docs/decoding.md, docs/front-end.md),
rendered from the saved JSON (notebooks/policy_results/, each written by tests/benchmarks/save_result.py).

A library of ``tests/benchmarks/results.py``, the one entry point that renders (``--render``) and checks
(``--check``) every page's tables; :data:`TABLES` maps each table name to the function that renders it.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "notebooks" / "policy_results"

OFFICE_NAMES = {
    "complete+gold-chunks": "complete+gold-chunks (oracle front end)",
    "complete+chunking-selection": "complete+chunking-selection (CRF's 5 best chunkings, one chosen)",
}


def load(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text())


def made_by(doc: dict) -> str:
    """The line under a table: the command, its wall time and peak memory, and the commit it ran on."""
    p = doc.get("provenance", {})
    dirty = " (dirty)" if p.get("dirty") else ""
    return (
        f"Made by `{doc['command']}`: {doc['wall_seconds'] / 60:.1f} minutes, {doc['peak_rss_kb'] / 1e6:.1f} GB peak, "
        f"{p.get('jobs') or 1} jobs on {p.get('cores', '?')} cores, commit {str(p.get('commit', '?'))[:7]}{dirty}."
    )


def _per_fold(row: dict, folds) -> str:
    return " / ".join(f"{row['per_fold'][f]['success']:.2f}" for f in folds)


def office_table1() -> str:
    """Every office row, pooled over the three held-out floors, beside the paper's Table I where it has the row."""
    doc = load("office")
    res = doc["result"]
    paper = res["paper_table1"]
    folds = sorted(res["rows"][0]["per_fold"])
    out = [
        "| configuration | success % | mean error (m) | n | floors " + " / ".join(f[-1] for f in folds) + " "
        "| paper success % | paper error (m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        p = paper.get(r["config"])
        ps, pe = (f"{p['success']:g}", f"{p['mean_error_m']:.2f}") if p else ("", "")
        out.append(
            f"| {OFFICE_NAMES.get(r['config'], r['config'])} | {r['success']:.2f} | {r['mean_error_m']:.2f} | {r['n']} "
            f"| {_per_fold(r, folds)} | {ps} | {pe} |"
        )
    chosen = ", ".join(f"{f} {v['chosen']}" for f, v in res["epoch_selection"].items() if f != "*")
    return "\n".join(out + ["", f"Passes per round chosen on each fold's training floors: {chosen}. {made_by(doc)}"])


def sail_table1(task: str) -> str:
    """One task's SAIL rows: the mean of the three test maps' figures (the published protocol), and each map's."""
    doc = load("sail")
    rows = doc["result"][task]["rows"]
    folds = list(rows[0]["per_fold"])
    out = [
        "| configuration | success % | mean error (steps) | n | " + " / ".join(folds) + " |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['config']} | {r['success']:.2f} | {r['mean_error_m']:.2f} | {r['n']} | {_per_fold(r, folds)} |"
        )
    return "\n".join(out + ["", made_by(doc)])


def table4() -> str:
    """``routekit compare``'s Table 4 on the office corpus, as the command prints it, from its saved JSON."""
    from routekit.backend.comparison import format_table4

    doc = load("compare_office")
    return "```\n" + format_table4(doc["result"]) + "\n```\n\n" + made_by(doc)


def front_end_office() -> str:
    """The chunking columns of Table 4 (the compare run's baseline and CRF rows) beside the paper's."""
    from routekit.backend.comparison import PAPER_TABLE4

    doc = load("compare_office")
    rows = {r["front_end"]: r for r in doc["result"]["rows"]}
    out = [
        "| front end | exact P | exact R | exact F1 | overlap P | overlap R | overlap F1 | paper exact F1 | "
        "paper overlap F1 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, shown in (("baseline", "baseline"), ("crf", "CRF (Table 2 features)")):
        r, p = rows[name], PAPER_TABLE4[name]
        ex = ["-"] * 3 if r["exact"] is None else [f"{r['exact'][k]:.2f}" for k in ("precision", "recall", "f1")]
        ov = [f"{r['overlap'][k]:.2f}" for k in ("precision", "recall", "f1")]
        pe = "-" if p["exact"] is None else f"{p['exact']['f1']:g}"
        out.append(f"| {shown} | " + " | ".join(ex + ov) + f" | {pe} | {p['overlap']['f1']:g} |")
    by = {g: load(f"front_end_by_{g}")["result"] for g in ("map", "subject")}
    out += [
        "",
        f"Harder splits, the CRF alone: with `--group-by map` (train on two floors, test on the third) "
        f"{by['map']['exact']['f1']:.2f} exact / {by['map']['overlap']['f1']:.2f} overlap F1; with `--group-by "
        f"subject` (no writer in both train and test) {by['subject']['exact']['f1']:.2f} / "
        f"{by['subject']['overlap']['f1']:.2f}. {made_by(doc)}",
    ]
    return "\n".join(out)


TABLES = {
    "office_table1": office_table1,
    "sail_table1_single": lambda: sail_table1("single"),
    "sail_table1_paragraph": lambda: sail_table1("paragraph"),
    "table4_office": table4,
    "front_end_office": front_end_office,
}
"""Table name -> its markdown, from the saved files it reads."""
