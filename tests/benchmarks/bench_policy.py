"""Speed of the DAgger policy on SAIL (a benchmark, not a test; targets from issue 12).

Times one DAgger round (round 2 of a fresh training, the current policy driving: rollouts, the expert's labels
for every state, aggregation and the subgradient passes; round 1 is expert-driven) over the single sentences of SAIL's two
training maps for the test map ``l`` (grid and jelly), and the time of one policy decision (perceive, enumerate
A_s, feature rows, costs, argmin, move): each of every tenth training sentence's rollouts is timed and divided by
its decisions, and the median over those rollouts is reported. Targets: the round <= 30 s on 2 cores,
the median decision <= 20 ms.

    python tests/benchmarks/bench_policy.py [--data ../shared/data/sail] [--stata ../shared/data/stata8] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/sail")
    ap.add_argument("--stata", default="../shared/data/stata8")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.environments import sail_environments, sail_episodes
    from routekit.follow.evaluation import sail_tagger
    from routekit.follow.rollout import follow_dir

    tagger = sail_tagger(args.stata)
    envs = sail_environments(args.data)
    train = [e for e in sail_episodes(args.data, envs, tagger) if e.env != "l"]
    print(f"{len(train)} training sentences (grid, jelly)", file=sys.stderr)
    t0 = time.perf_counter()
    two = DaggerTrainer(rounds=2, jobs=args.jobs).fit(envs, train)
    total = time.perf_counter() - t0
    round_2 = two.history_[1]["seconds"]

    policy = two.policy_
    times = []

    def actor(B, active, actions, expert):
        return int(np.argmin(policy.costs(B, active)))

    for ep in train[::10]:
        s = time.perf_counter()
        trace = follow_dir(envs[ep.env], ep, two.features_, actor)
        if trace.steps:
            times.append((time.perf_counter() - s) / len(trace.steps))
    result = {
        "training_sentences": len(train),
        "fit_s": round(total, 2),
        "round_1_s": two.history_[0]["seconds"],
        "dagger_round_s": round_2,
        "median_decision_ms": round(1000 * float(np.median(times)), 2),
        "jobs": args.jobs,
        "targets": {"dagger_round_s": 30, "median_decision_ms": 20},
    }
    print(
        json.dumps(result, indent=2)
        if args.json
        else f"one DAgger round over {len(train)} sentences: {result['dagger_round_s']} s (target <= 30 s); "
        f"median decision {result['median_decision_ms']} ms (target <= 20 ms)"
    )


if __name__ == "__main__":
    main()
