"""Per-instruction latency of constrained_viterbi next to CRFsuite's own tagging (a benchmark, not a test).

Trains one CRF on every other instruction of the office corpus, then for each held-out instruction times, in the
same run and on the same pre-extracted attributes: CRFsuite's tagger (``Tagger.tag``), and routekit's exact map-constrained decoder (state
scores from the model's arrays plus ``constrained_viterbi`` with the map's pose table already built). Target: the
decoder within 10x of CRFsuite's tagging. Also reports Algorithm 4.1 (``paper_viterbi``).

    python tests/benchmarks/bench_decoding.py [--corpus annotations/office] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import pycrfsuite

from routekit.backend.actions import bind
from routekit.backend.crf_scores import crf_arrays
from routekit.backend.decoding import LabelStructure, PoseTable, constrained_viterbi, execute_tags, paper_viterbi
from routekit.backend.gold_paths import maps_for, start_pose
from routekit.segment.corpus import read_corpus
from routekit.segment.crf import CrfChunker


def best_of(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--corpus", default="annotations/office")
    ap.add_argument("--repeat", type=int, default=5, help="time each call this many times, keep the fastest")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    corpus = read_corpus(args.corpus)
    maps = maps_for(corpus, f"{args.corpus}/maps")
    train, held_out = corpus[0::2], corpus[1::2]
    print(f"training on {len(train)} instructions, decoding {len(held_out)} held-out ones ...", file=sys.stderr)
    model = CrfChunker().fit([i.sequence() for i in train], [list(i.labels) for i in train])
    arrays = crf_arrays(model)
    actions = LabelStructure.of(arrays.labels).actions
    gos = {n: bind(m) for n, m in maps.items()}
    tables = {n: PoseTable(gos[n], actions) for n in maps}
    tagger = model.tagger_
    rows = {"crfsuite_tag": [], "constrained_viterbi": [], "paper_viterbi": []}
    illegal = 0
    for inst in held_out:
        feats = model.features(inst.sequence())
        items = pycrfsuite.ItemSequence(feats)
        go, table, start = gos[inst.map], tables[inst.map], start_pose(inst)
        table.add(start)  # the map's pose table is built once and shared, as in routekit compare
        rows["crfsuite_tag"].append(best_of(lambda: tagger.tag(items), args.repeat))
        illegal += execute_tags(tagger.tag(items), start, go) is None

        def exact():
            state = arrays.state_scores(feats)
            return constrained_viterbi(state, arrays.transitions, arrays.labels, start, go, table=table)

        def greedy():
            state = arrays.state_scores(feats)
            return paper_viterbi(state, arrays.transitions, arrays.labels, start, go, table=table)

        rows["constrained_viterbi"].append(best_of(exact, args.repeat))
        rows["paper_viterbi"].append(best_of(greedy, args.repeat))
    result = {
        "instructions": len(held_out),
        "mean_tokens": round(float(np.mean([len(i.tokens) for i in held_out])), 1),
        "plain_viterbi_illegal_share": round(illegal / len(held_out), 4),
    }
    for name, times in rows.items():
        t = np.array(times) * 1e3
        result[name] = {"median_ms": round(float(np.median(t)), 4), "p95_ms": round(float(np.percentile(t, 95)), 4)}
    for q in ("median_ms", "p95_ms"):
        result[f"constrained_over_crfsuite_{q[:-3]}"] = round(
            result["constrained_viterbi"][q] / result["crfsuite_tag"][q], 2
        )
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in result.items():
            print(f"{k:32} {v}")


if __name__ == "__main__":
    main()
