"""Speed of the DAgger policy on SAIL (a benchmark, not a test; targets from issue 12).

Times one DAgger round (expert-driven round 1 is not timed: the timed round is round 2, the current policy driving,
labelling every state, aggregating and one pass of subgradient steps) over the single sentences of SAIL's two
training maps for the test map ``l`` (grid and jelly), and the median time of one policy decision (perceive,
enumerate A_s, feature rows, costs, argmin) over that round's decisions. Targets: the round <= 30 s on 2 cores,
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
    warm = DaggerTrainer(rounds=1, jobs=args.jobs).fit(envs, train)
    t1 = time.perf_counter()
    two = DaggerTrainer(rounds=2, jobs=args.jobs).fit(envs, train)
    t2 = time.perf_counter()
    round_2 = (t2 - t1) - (t1 - t0)

    policy = two.policy_
    times = []

    def actor(B, active, actions, expert):
        return int(np.argmin(policy.costs(B, active)))

    # one decision = everything follow_dir does per step; time steps by timing whole rollouts per decision count
    for ep in train[::10]:
        s = time.perf_counter()
        trace = follow_dir(envs[ep.env], ep, two.features_, actor)
        if trace.steps:
            times.append((time.perf_counter() - s) / len(trace.steps))
    result = {"training_sentences": len(train), "round_1_s": round(t1 - t0, 2), "dagger_round_s": round(round_2, 2),
              "median_decision_ms": round(1000 * float(np.median(times)), 2), "jobs": args.jobs,
              "targets": {"dagger_round_s": 30, "median_decision_ms": 20}}
    print(json.dumps(result, indent=2) if args.json else
          f"one DAgger round over {len(train)} sentences: {result['dagger_round_s']} s (target <= 30 s); "
          f"median decision {result['median_decision_ms']} ms (target <= 20 ms)")


if __name__ == "__main__":
    main()
