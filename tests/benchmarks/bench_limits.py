"""Limits (a benchmark, not a test): a 10,000-token instruction and a 10,000-place map.

Times tokenisation, feature extraction, CRF tagging, the map-constrained decoders and the end distribution on
instructions of 1,250 to 10,000 tokens (office instructions joined end to end), and loading, ``go`` and decoding
on a generated 100 x 100 grid floor of 10,000 places; reports each stage's time per token (flat when time grows
linearly) and the peak memory of the 10,000-token decode (tracemalloc).

    python tests/benchmarks/bench_limits.py [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

from routekit.backend.actions import bind, go
from routekit.backend.crf_scores import crf_arrays
from routekit.backend.decoding import LabelStructure, PoseTable, constrained_viterbi, end_distribution, paper_viterbi
from routekit.backend.gold_paths import maps_for, start_pose
from routekit.backend.maps import Pose, load_floor
from routekit.segment.corpus import read_corpus
from routekit.segment.crf import CrfChunker
from routekit.segment.tokenize import tokenize


def grid_floor(n: int) -> dict:
    """An n x n grid of intersections 5 m apart, with a door on the left of every eastward segment."""
    places = [{"id": f"P{i}_{j}", "kind": "intersection", "x": 5 * i, "y": 5 * j} for i in range(n) for j in range(n)]
    halls = [[f"P{i}_{j}", f"P{i + 1}_{j}"] for i in range(n - 1) for j in range(n)]
    halls += [[f"P{i}_{j}", f"P{i}_{j + 1}"] for i in range(n) for j in range(n - 1)]
    doors = [
        {"office": f"{i}-{j}", "hallway": [f"P{i}_{j}", f"P{i + 1}_{j}"], "at": 2.5, "side": "left"}
        for i in range(n - 1)
        for j in range(0, n, 10)
    ]
    return {"schema": "routekit-floor/1", "name": "grid", "places": places, "hallways": halls, "doors": doors}


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--corpus", default="annotations/office")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    corpus = read_corpus(args.corpus)
    maps = maps_for(corpus, f"{args.corpus}/maps")
    print("training a CRF on the office corpus ...", file=sys.stderr)
    model = CrfChunker().fit([i.sequence() for i in corpus], [list(i.labels) for i in corpus])
    arrays = crf_arrays(model)
    actions = LabelStructure.of(arrays.labels).actions
    first = corpus[0]
    floor = maps[first.map]
    g = bind(floor)
    table = PoseTable(g, actions)
    text_pool = [i.text for i in corpus if i.map == first.map]
    rows = []
    for target in (1250, 2500, 5000, 10000):
        parts, n = [], 0
        for t in text_pool * 50:
            parts.append(t)
            n += len(t.split())
            if n >= target:
                break
        text = " ".join(parts)
        tokens, t_tok = timed(lambda: tokenize(text))
        tokens = tokens[:target]
        feats, t_feat = timed(lambda: model.features(tokens))
        _, t_tag = timed(lambda: model.predict_one(tokens))
        state, t_state = timed(lambda: arrays.state_scores(feats))
        start = start_pose(first)
        best, t_exact = timed(
            lambda: constrained_viterbi(state, arrays.transitions, arrays.labels, start, g, table=table)
        )
        _, t_paper = timed(lambda: paper_viterbi(state, arrays.transitions, arrays.labels, start, g, table=table))
        _, t_dist = timed(lambda: end_distribution(state, arrays.transitions, arrays.labels, start, g, table=table))
        rows.append(
            {
                "tokens": len(tokens),
                "tokenize_s": round(t_tok, 3),
                "features_s": round(t_feat, 3),
                "crf_tag_s": round(t_tag, 3),
                "constrained_s": round(t_state + t_exact, 3),
                "paper_viterbi_s": round(t_state + t_paper, 3),
                "end_distribution_s": round(t_state + t_dist, 3),
                "constrained_us_per_token": round(1e6 * (t_state + t_exact) / len(tokens), 1),
                "end_distribution_us_per_token": round(1e6 * (t_state + t_dist) / len(tokens), 1),
            }
        )
        print(f"  {len(tokens)} tokens done", file=sys.stderr)
    tracemalloc.start()
    constrained_viterbi(state, arrays.transitions, arrays.labels, start, g, table=table)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "grid.json"
        path.write_text(json.dumps(grid_floor(100)))
        big, t_load = timed(lambda: load_floor(path))
    n_places = sum(1 for _, k in big.graph.nodes(data="kind") if k != "door" and k != "junction")
    walk_start = Pose("P0_0", 0)
    _, t_go = timed(lambda: go("EDL3", walk_start, big))
    _, t_go_cached = timed(lambda: go("EDL3", walk_start, big))
    big_table = PoseTable(bind(big), actions)
    short = state[:200]
    _, t_big = timed(
        lambda: constrained_viterbi(short, arrays.transitions, arrays.labels, walk_start, bind(big), table=big_table)
    )
    result = {
        "instruction_lengths": rows,
        "peak_memory_mb_10000_tokens": round(peak / 2**20, 1),
        "big_map": {
            "places": n_places,
            "graph_nodes": big.graph.number_of_nodes(),
            "load_s": round(t_load, 2),
            "go_first_call_s": round(t_go, 4),
            "go_cached_s": round(t_go_cached, 6),
            "poses_reachable_from_corner": len(big_table.poses),
            "constrained_200_tokens_s": round(t_big, 2),
        },
    }
    print(json.dumps(result, indent=2) if args.json else json.dumps(result))


if __name__ == "__main__":
    main()
