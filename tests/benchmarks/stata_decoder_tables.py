"""docs/stata-decoder.md's tables of the global decoder (issue 33), rendered from the saved JSON, and the saved
predictions rescored apart from the library's metric code.

    python tests/benchmarks/stata_decoder_tables.py --render    # rewrite the tables between the docs' markers
    python tests/benchmarks/stata_decoder_tables.py --check     # exit 1, naming file and row, on any difference

Each saved result ``notebooks/policy_results/NAME.json`` (written by ``tests/benchmarks/save_result.py``) renders
between ``<!-- results:NAME -->`` and ``<!-- /results -->``. Beside a decoder result lie its predictions
(``NAME.predictions.jsonl``); :func:`rescore` recomputes every row's success, the within-10/15 m shares, both
halves of the swapped control and the learned-minus-prior difference (with its paired standard error) from the end
nodes alone, with its own point-to-polygon geometry (standard library only) -- only the roadmap's node positions
and the region polygons are read from the floor.

A library of ``tests/benchmarks/results.py``, the one entry point that renders and checks every page's tables
(``results.py --render`` / ``--check``); this script's own ``--render`` / ``--check`` cover its pages only.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "notebooks" / "policy_results"
DOCS = ROOT / "docs" / "stata-decoder.md"
DECODER_RESULTS = ("stata_decoder_loro", "stata_decoder_unseen")
ROWS = ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior", "random-destination")
NAMES = {
    "global-decoder": "global-decoder (learned, tagger SDCs)",
    "global-decoder+gold-sdcs": "global-decoder+gold-sdcs",
    "global-decoder+prior": "global-decoder+prior (nothing learned)",
    "random-destination": "random-destination",
}
RADIUS = 5.0


# -- geometry, standard library only: tests/rescore.py's, shared with the policy rows' rescoring ----------------
sys.path.insert(0, str(ROOT / "tests"))
from rescore import polygon_distance, regions  # noqa: E402


@functools.lru_cache(maxsize=4)
def _floor(floor_dir: str):
    """The roadmap graph, the regions' polygons and the directions of a floor, read once per process."""
    from routekit.backend.stata.floor_map import load_stata_map
    from routekit.segment.stata import load_stata_floor

    floor_map = load_stata_map(Path(floor_dir))
    polys = regions(Path(floor_dir) / "map" / "regions.tag", floor_map.grid.resolution)
    return floor_map.roadmap.graph, polys, load_stata_floor(Path(floor_dir)).directions


def rescore(predictions: list[dict], floor_dir: Path) -> dict:
    """Per decoder row, recomputed from the predictions: success, within 10 / 15 m, swapped words against the
    original and the partner's goal; and the learned-minus-prior difference in success with its paired standard
    error over directions (module docstring)."""
    g, polys, dirs = _floor(str(floor_dir))

    def err(goal, node):
        return polygon_distance((g.nodes[node]["x"], g.nodes[node]["y"]), polys[goal])

    out = {}
    per: dict = {}
    for row in ROWS[:3]:
        if not predictions or row not in predictions[0]:
            continue
        e = [err(dirs[p["id"]].goal_region, p[row]) for p in predictions]
        per[row] = [x <= RADIUS for x in e]
        rec = {
            "success": 100.0 * sum(per[row]) / len(e),
            "within_10m": 100.0 * sum(x <= 10 for x in e) / len(e),
            "within_15m": 100.0 * sum(x <= 15 for x in e) / len(e),
            "n": len(e),
        }
        sw = [p for p in predictions if p.get("swapped:" + row) is not None]
        if sw:
            rec["swapped_words_success"] = (
                100.0 * sum(err(dirs[p["id"]].goal_region, p["swapped:" + row]) <= RADIUS for p in sw) / len(sw)
            )
            rec["swapped_words_partner_goal"] = (
                100.0 * sum(err(p["partner_goal"], p["swapped:" + row]) <= RADIUS for p in sw) / len(sw)
            )
        out[row] = {k: round(v, 2) if isinstance(v, float) else v for k, v in rec.items()}
    if "global-decoder" in per and "global-decoder+prior" in per:
        d = [int(a) - int(b) for a, b in zip(per["global-decoder"], per["global-decoder+prior"])]
        n = len(d)
        mean = sum(d) / n
        sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1)) if n > 1 else 0.0
        out["learned_minus_prior"] = {
            "points": round(100.0 * mean, 2),
            "standard_error": round(100.0 * sd / math.sqrt(n), 2),
            "n": n,
        }
    return out


# -- tables ----------------------------------------------------------------------------------------------------
def _f(v) -> str:
    return "-" if v is None else f"{v:.2f}"


def table(doc: dict) -> str:
    """The rows of a saved decoder result as a markdown table."""
    rows = {r["config"]: r for r in doc["result"]["rows"]}
    head = (
        "| row | within 5 m % | within 10 m % | within 15 m % | 5 m of centroid % | inside region % | "
        "mean error (m) | n | swapped words, original goal % | swapped words, partner's goal % |\n"
        "|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for name in ROWS:
        r = rows.get(name)
        if r is None:
            continue
        lines.append(
            f"| {NAMES[name]} | {_f(r['success'])} | {_f(r['within_10m'])} | {_f(r['within_15m'])} | "
            f"{_f(r['success_centroid'])} | {_f(r['inside_region'])} | {_f(r['mean_error_m'])} | {r['n']} | "
            f"{_f(r.get('swapped_words_success'))} | {_f(r.get('swapped_words_partner_goal'))} |"
        )
    return "\n".join(lines)


def summary(doc: dict) -> str:
    """One line under the table: the command, its time and memory, the folds' choices, the learned-minus-prior
    difference from the saved predictions."""
    res = doc["result"].get("global_decoder", doc["result"])
    choices: dict = {}
    for f in res.get("folds", []):
        sel = f.get("inner_selection", {})
        key = f"{sel.get('epochs')} passes" + (f", L2 {sel['l2']:g}" if "l2" in sel else "")
        choices[key] = choices.get(key, 0) + 1
    chosen = "; ".join(f"{k} in {v} fold{'s' if v > 1 else ''}" for k, v in sorted(choices.items()))
    paired = doc.get("rescored", {}).get("learned_minus_prior")
    diff = (
        f" Learned minus prior, within 5 m: {paired['points']:+.2f} points (paired standard error "
        f"{paired['standard_error']:.2f}, n {paired['n']})."
        if paired
        else ""
    )
    return (
        f"`{doc['command']}`: {doc['wall_seconds'] / 60:.1f} min on {doc['provenance']['cores']} cores, "
        f"{doc['peak_rss_kb'] / 1024:.0f} MB; chosen inside the folds: {chosen}; decoding "
        f"{1000 * res['decode_seconds']['median']:.0f} ms median per direction.{diff}"
    )


FACTOR_NAMES = {
    "learned": "learned (the decoder)",
    "prior": "prior weights, learned lexicon",
    "prior-no-lexicon": "prior weights, no lexicon",
    "learned-no-lexicon": "learned, lexicon zeroed",
    "learned-no-to-region": "learned, `to_region` zeroed",
    "geometry-only": "prior, geometry only (landmark columns zeroed)",
    "wordnet-only": "prior, WordNet landmark columns only",
    "lexicon-only": "prior, lexicon columns only",
    "learned-geometry-only": "learned, geometry only",
}


def factor_table(doc: dict) -> str:
    """The variants of ``stata_decoder_factors.py`` (tagger SDCs within 5 / 10 / 15 m, gold SDCs within 5 m); the
    script's JSON itself, or under ``result`` with the command's provenance (``save_result.py``)."""
    made = doc
    doc = doc.get("result", doc)
    rows = doc["rows"]
    lines = [
        "| variant | tagger SDCs, within 5 m % | within 10 m % | within 15 m % | gold SDCs, within 5 m % |",
        "|---|---|---|---|---|",
    ]
    for v in dict.fromkeys(k.split("/")[0] for k in rows):
        t, g = rows[f"{v}/tagger"], rows[f"{v}/gold"]
        lines.append(
            f"| {FACTOR_NAMES.get(v, v)} | {_f(t['success'])} | {_f(t['within_10m'])} | "
            f"{_f(t['within_15m'])} | {_f(g['success'])} |"
        )
    passes: dict = {}
    for c in doc["chosen_passes"].values():
        passes[c] = passes.get(c, 0) + 1
    chosen = ", ".join(f"{c} in {n}" for c, n in sorted(passes.items()))
    return "\n".join(lines) + (
        f"\n\n{doc['protocol']}, {rows['learned/tagger']['n']} directions; passes chosen inside the folds: {chosen}."
        + (f" Made by `{made['command']}`: {made['wall_seconds'] / 60:.1f} minutes." if "command" in made else "")
    )


DESIGN_CODE = {"21478e7": "region-free places, start-only anchors; the marginal learner and the normalise option added"}
"""What the code of a design record's commit was (the note under its table)."""


def design_table(doc: dict) -> str:
    """The rows of the design runs (``stata_decoder_design.py``): the merged rows of one run per row, or
    ``one_run_per_row.py``'s output under ``result`` with the provenance of the whole record (``save_result.py``)."""
    lines = ["| decoder parameters | within 5 m % | within 10 m % | within 15 m % |", "|---|---|---|---|"]
    rows = doc["result"]["rows"] if "result" in doc else doc["rows"]
    for r in rows:
        params = ", ".join(f"{k} {v}" for k, v in r["params"].items())
        lines.append(f"| {params} | {r['within_5m']:.1f} | {r['within_10m']:.1f} | {r['within_15m']:.1f} |")
    if "result" not in doc:
        return "\n".join(lines) + f"\n\n{rows[0]['directions']} training directions; {doc['note']}."
    prov = doc["provenance"]
    commit = prov["commit"][:7]
    code = f" ({DESIGN_CODE[commit]})" if commit in DESIGN_CODE else ""
    return "\n".join(lines) + (
        f"\n\n{rows[0]['directions']} training directions; one `stata_decoder_design.py` run per row, on the code of "
        f"commit {commit}{code}, all {len(rows)} by one command (`results.py --run stata_decoder_design_33`): "
        f"{doc['wall_seconds'] / 60:.1f} minutes, {prov['jobs']} jobs on {prov['cores']} cores; the start split's "
        "five training routes only, each held out in turn, gold SDCs."
    )


def loro_command(doc: dict) -> str:
    """The command, time and memory of issue 25/26's leave-one-route-out run (``stata_loro.json``; its rows are
    typed in the page, as measured then)."""
    dec = doc["result"]["global_decoder"]["decode_seconds"]
    return (
        f"`{doc['command']}`: {doc['wall_seconds'] / 60:.1f} min on 2 cores, {doc['peak_rss_kb'] / 1024:.0f} MB; "
        f"decoding {1000 * dec['median']:.0f} ms median per direction."
    )


STAGES = {
    "imports": "imports",
    "environment (roadmap, place graph)": "the environment (roadmap from its cache, free-space mask, place graph)",
    "decoder and tagger built": "the decoder and the tagger built from the file",
    "decoder space (disk cache)": "the decoder space from its disk cache",
    "tokenised and tagged": "tokenising (importing spaCy) and tagging",
    "decoded": "decoding",
    "grounded objects and JSON": "grounded objects and JSON",
}
"""``stata_decode_text.py``'s stages, as the page names them (the model file's read and check is left out)."""


def decode_text_speed(doc: dict) -> str:
    """``stata_decode_text.py``'s timing of ``policy decode --text`` (under ``result``, with its provenance)."""
    r, prov = doc["result"], doc["provenance"]
    trained = r.get("model_trained") or {}
    stages = "; ".join(f"{STAGES[k]} {v[0]:.2f} s" for k, v in r["stages_s"].items() if k in STAGES)
    return (
        f"`{doc['command']}` (each run a fresh process after a warm-up run; the model trained on "
        f"{Path(trained.get('floor', '?')).name} first, in {trained.get('seconds', 0):.0f} s; {prov['started'][:10]}, "
        f"load average {r['load_average'][0]:.1f} at the end): **{r['median_s']:.2f} s** median end to end over "
        f"{r['runs']} runs (fastest {r['min_s']:.2f} s), against the issue's {r['target_s']:.0f} s: "
        f"**{'met' if r['median_s'] <= r['target_s'] else 'missed'}**. By stage, in one more process: {stages}."
    )


def render_block(name: str) -> str:
    doc = json.loads((RESULTS / f"{name}.json").read_text())
    if name == "stata_loro":
        return loro_command(doc)
    if name == "stata_decode_text_floor1":
        return decode_text_speed(doc)
    if name.startswith("stata_decoder_factors"):
        return factor_table(doc)
    if name.startswith("stata_decoder_design"):
        return design_table(doc)
    return table(doc) + "\n\n" + summary(doc)


def _blocks(text: str):
    return re.finditer(r"<!-- results:(\S+) -->\n(.*?)<!-- /results -->", text, flags=re.S)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--render", action="store_true")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--rescore", metavar="NAME", help="rescore NAME's predictions and store them in its JSON")
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data" / "stata8"))
    args = ap.parse_args()
    if args.rescore:
        path = RESULTS / f"{args.rescore}.json"
        doc = json.loads(path.read_text())
        preds = [json.loads(x) for x in (RESULTS / f"{args.rescore}.predictions.jsonl").read_text().splitlines()]
        doc["rescored"] = rescore(preds, Path(args.data))
        path.write_text(json.dumps(doc, indent=1) + "\n")
        print(json.dumps(doc["rescored"], indent=1))
    text = DOCS.read_text()
    bad = 0
    new = text
    for m in _blocks(text):
        if not (RESULTS / f"{m.group(1)}.json").exists():
            print(
                f"{DOCS}: results:{m.group(1)} has no saved source {RESULTS / (m.group(1) + '.json')}", file=sys.stderr
            )
            bad += 1
            continue
        want = render_block(m.group(1)) + "\n"
        if m.group(2) != want:
            if args.check:
                print(f"{DOCS}: results:{m.group(1)} differs from {RESULTS / (m.group(1) + '.json')}", file=sys.stderr)
                bad += 1
            new = new.replace(m.group(0), f"<!-- results:{m.group(1)} -->\n{want}<!-- /results -->")
    if args.render and new != text:
        DOCS.write_text(new)
        print(f"rewrote {DOCS}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
