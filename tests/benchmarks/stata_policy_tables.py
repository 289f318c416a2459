"""Print the markdown tables of docs/stata-policy.md, and docs/following.md's Stata headline, from the saved JSON
(notebooks/policy_results/).

    python tests/benchmarks/stata_policy_tables.py

The tables in the docs are this script's output; tests/test_stata_policy.py checks them against the JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "notebooks" / "policy_results"
KEYS = ("success", "within_10m", "within_15m", "success_centroid", "inside_region", "mean_error_m", "n",
        "swapped_words_success", "own_training_success")
HEADER = ("| row | within 5 m % | within 10 m % | within 15 m % | 5 m of centroid % | inside region % | mean error (m) "
          "| n | swapped words % | own training directions % |")
NAMES = {"complete": "complete (DAgger, unknown map)", "supervised": "supervised (unknown map)",
         "receding-horizon": "receding-horizon (unknown map)", "global-decoder": "global-decoder (known map)",
         "complete+gold-sdcs": "complete+gold-sdcs", "random-destination": "random-destination"}


def cells(row: dict) -> list[str]:
    return ["-" if row.get(k) is None else str(row[k]) if k == "n" else f"{row[k]:.2f}" for k in KEYS]


def table(rows: list[dict]) -> str:
    out = [HEADER, "|" + "---|" * (len(KEYS) + 1)]
    for r in rows:
        out.append("| " + " | ".join([NAMES.get(r["config"], r["config"])] + cells(r)) + " |")
    return "\n".join(out)


def per_route(result: dict) -> str:
    """Per test route of the start split: n, shortest route, complete %, its mean error, gold SDCs %, followers %."""
    per, oracle = result["per_route"]["complete"], result["per_route"]["complete+gold-sdcs"]
    out = ["| test route | n | shortest route (m) | complete % | mean error (m) | gold SDCs % | human followers % |",
           "|---|---|---|---|---|---|---|"]
    for r, v in per.items():
        out.append(f"| {r} | {v['n']} | {result['corpus']['route_m_by_route'][r]:.1f} | {v['success']:.2f} | "
                   f"{v['mean_error_m']:.2f} | {oracle[r]['success']:.2f} | "
                   f"{result['followers']['test_per_route'][r]['success']:.2f} |")
    return "\n".join(out)


HEADLINE = ("complete", "supervised", "receding-horizon", "global-decoder", "random-destination")


def headline(start: dict, loro: dict) -> str:
    """docs/following.md's Stata headline: within 5 m / 10 m and the swapped-words control, both protocols, beside
    the paper."""
    from routekit.follow.evaluation import PAPER_TABLE1

    s = {r["config"]: r for r in start["rows"]}
    lo = {r["config"]: r for r in loro["rows"]}
    out = ["| row | start split: within 5 m % | within 10 m % | swapped words % | leave-one-route-out: within 5 m % "
           "| within 10 m % | swapped words % | paper (its corpus) % |", "|---|---|---|---|---|---|---|---|"]

    def f(r, k):
        return "-" if r is None or r.get(k) is None else f"{r[k]:.2f}"
    for c in HEADLINE:
        a, b = s.get(c), lo.get(c)
        paper = PAPER_TABLE1.get(c, (None,))[0]
        out.append(f"| {NAMES.get(c, c)} | {f(a, 'success')} | {f(a, 'within_10m')} | {f(a, 'swapped_words_success')} "
                   f"| {f(b, 'success')} | {f(b, 'within_10m')} | {f(b, 'swapped_words_success')} | "
                   f"{'-' if paper is None else f'{paper:g}'} |")
    return "\n".join(out)


def leave_one_route_out(decoder_rows: dict, dagger_rows: dict | None) -> dict:
    """The leave-one-route-out result with the DAgger rows of their own run (``stata_loro_dagger.json``: the same
    protocol, folds and tagger SDCs, ``--configs complete,supervised``) put first, for the headline."""
    if dagger_rows is None:
        return decoder_rows
    return {**decoder_rows, "rows": dagger_rows["rows"] + decoder_rows["rows"]}


def main() -> None:
    docs = {}
    for name in ("stata.json", "stata_loro.json", "stata_loro_dagger.json"):
        if not (RESULTS / name).exists():
            continue
        doc = json.loads((RESULTS / name).read_text())
        docs[name] = doc["result"]
        print(f"<!-- {name}: {doc['command']} -->")
        print(table(doc["result"]["rows"]))
        print()
    print(per_route(docs["stata.json"]))
    print()
    print(headline(docs["stata.json"], leave_one_route_out(docs["stata_loro.json"],
                                                           docs.get("stata_loro_dagger.json"))))


if __name__ == "__main__":
    main()
