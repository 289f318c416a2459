"""Which routes of a Stata floor the expert itself finishes within FOLLOW_DIR's decision limits (a diagnostic).

The ``goal`` expert (``--stata-expert goal``, the default) walks a direction's whole route in its last SDC, so the
per-SDC limit (8 decisions) bounds how far it gets; each decision moves to a known junction, end or frontier node,
so perception (the node sight range) bounds each move. For each ``--node-range`` this rolls the expert out on every
direction with gold SDCs (start heading known) and prints, per route, the share it ends within 5 m of the goal
region, the share over the floor, and how far the expert's moving decisions travel. No policy is trained: a route the expert cannot finish is out of reach of a
policy with the same limits too.

    python tests/benchmarks/stata_expert_reach.py [--data ../shared/data/stata8] [--node-range 10 25] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/stata8")
    ap.add_argument("--node-range", type=float, nargs="+", default=[10.0])
    ap.add_argument("--max-sdc-steps", type=int, default=8)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.follow.features import FeatureSpace
    from routekit.follow.rollout import follow_dir
    from routekit.follow.stata.environment import route_name, stata_environment, stata_episodes
    from routekit.follow.stata.expert_reach import STATA_MAX_STEPS
    from routekit.segment.stata import gold_annotator, load_stata_floor

    floor = load_stata_floor(args.data)
    runs = []
    for node_range in args.node_range:
        env = stata_environment(args.data, node_range=node_range)
        reached: dict[str, list[bool]] = {}
        advance: list[float] = []  # metres each moving decision travels
        episodes = stata_episodes(env, floor, floor.annotations[gold_annotator(floor)])  # one per direction
        for d, ep in zip(floor.directions, episodes):
            if not ep.subgoals:
                continue
            trace = follow_dir(
                env,
                ep,
                FeatureSpace(),
                lambda B, active, actions, expert: expert,
                label=True,
                max_steps=STATA_MAX_STEPS,
                max_sdc_steps=args.max_sdc_steps,
            )
            reached.setdefault(route_name(d), []).append(bool(env.success(ep, trace.end)))
            advance += [
                sum(env.graph.edges[u, v]["length"] for u, v in zip(s.action.move, s.action.move[1:]))
                for s in trace.steps
                if len(s.action.move) > 1
            ]
        runs.append(
            {
                "node_range_m": node_range,
                "max_sdc_steps": args.max_sdc_steps,
                "floor": round(100.0 * float(np.mean([x for v in reached.values() for x in v])), 2),
                "metres_per_move": {
                    q: round(float(np.percentile(advance, p)), 2) for q, p in (("p10", 10), ("median", 50), ("p90", 90))
                },
                "routes": {r: round(100.0 * float(np.mean(v)), 2) for r, v in sorted(reached.items())},
            }
        )
    if args.json:
        print(json.dumps(runs, indent=2))
    else:
        for r in runs:
            missed = [k for k, v in r["routes"].items() if v < 100]
            m = r["metres_per_move"]
            print(
                f"node range {r['node_range_m']:g} m: expert ends within 5 m on {r['floor']:.2f} % of the floor's "
                f"directions; routes not always finished: {', '.join(missed) or 'none'}; metres per move "
                f"{m['p10']:.1f} / {m['median']:.1f} / {m['p90']:.1f} (10th percentile / median / 90th)"
            )


if __name__ == "__main__":
    main()
