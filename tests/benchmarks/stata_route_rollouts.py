"""Where the Stata policy leaves the expert's route, per test route of the start split (a diagnostic).

Trains the complete policy as ``routekit policy eval --env stata --rounds R`` does for its Table I row (the start
split's training directions, gold SDCs, the ``goal`` expert) and follows each test direction of the chosen routes
with its gold SDCs from the expert's start heading, so neither the tagger nor the unknown start heading is in
the way. For each route it prints how many rollouts end within 5 m, how many never leave the expert's shortest
path (no place of the rollout is more than ``--off`` metres, default 2, from a place of that path: they stop
short or arrive), and where the others first leave it: the last place on it (metres) and the compass direction
of the step that leaves (heading 0 = east, counter-clockwise, as the roadmap's). Of those that never leave it, it
counts how many declared the goal with STOP and how many ran out of decisions (the per-SDC limit or the
direction's), and how far along the path they ended (the share of its length up to the nearest path place).

    python tests/benchmarks/stata_route_rollouts.py [--data ../shared/data/stata8] [--route R16-R22] [--rounds 10]
        [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter

import numpy as np

COMPASS = ("east", "north", "west", "south")


def compass(heading: float) -> str:
    """The compass word of a heading in degrees (0 = east, counter-clockwise)."""
    return COMPASS[int(((heading % 360.0) + 45.0) // 90.0) % 4]


def _along(env, path, k: int) -> float:
    """Share of ``path``'s length up to its ``k``-th place."""
    steps = [env.graph.edges[a, b]["length"] for a, b in zip(path, path[1:])]
    return float(sum(steps[:k]) / sum(steps)) if steps else 1.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/stata8")
    ap.add_argument("--route", action="append", help="a test route, e.g. R16-R22 (repeatable; default: all)")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--off", type=float, default=2.0, help="metres from the expert's path that count as off it")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.policy import choose
    from routekit.follow.rollout import follow_dir
    from routekit.follow.stata.environment import expert_path, route_name
    from routekit.follow.stata.expert_reach import STATA_MAX_STEPS
    from routekit.follow.stata.prepared import stata_folds

    data = stata_folds(args.data, jobs=args.jobs, progress=False)
    env, floor = data.env, data.floor
    train_idx, test_idx, _ = data.split
    route_of = {i: route_name(floor.directions[i]) for i in test_idx}
    wanted = args.route or sorted(set(route_of.values()))
    unknown = set(wanted) - set(route_of.values())
    if unknown:
        sys.exit(
            f"error: not a test route of the start split: {', '.join(sorted(unknown))} "
            f"(test routes: {', '.join(sorted(set(route_of.values())))})"
        )
    print(f"training the complete policy ({args.rounds} DAgger rounds) on {len(train_idx)} directions", file=sys.stderr)
    trainer = DaggerTrainer(
        config="complete", rounds=args.rounds, seed=args.seed, max_steps=STATA_MAX_STEPS, progress=True
    ).fit({env.name: env}, [data.train[i] for i in train_idx])
    actor = lambda B, active, actions, expert: choose(trainer.policy_.costs(B, active))  # noqa: E731
    out = {}
    for route in wanted:
        stats = Counter()
        errors, departures, covered = [], Counter(), []
        for i in (i for i in test_idx if route_of[i] == route):
            ep = data.train[i]  # gold SDCs, the expert's start heading
            path = expert_path(env, ep.start.place, ep.subgoals[-1].place)
            trace = follow_dir(env, ep, trainer.features_, actor, **trainer._rollout_params())
            errors.append(env.error(ep, trace.end))
            stats["n"] += 1
            stats["within_5m"] += bool(env.success(ep, trace.end))
            along = np.array([env.position(p) for p in path])
            off = [float(np.min(np.hypot(*(along - env.position(p)).T))) > args.off for p in trace.route]
            leave = next((k for k, o in enumerate(off) if o), None)
            if leave is None:
                stats["never_left_the_path"] += 1
                last = trace.steps[-1] if trace.steps else None
                done = last is not None and last.action.is_stop and last.sdc == len(ep.sdcs) - 1
                stats["never_left_declared_goal" if done else "never_left_out_of_decisions"] += 1
                end = int(np.argmin(np.hypot(*(along - env.position(trace.end.place)).T)))
                covered.append(_along(env, path, end))
                continue
            a, b = trace.route[leave - 1], trace.route[leave]
            x, y = env.position(a)
            departures[f"at ({x:.1f}, {y:.1f}) m going {compass(env.heading_to(a, b))}"] += 1
        out[route] = {
            **dict(stats),
            "mean_error_m": round(float(np.mean(errors)), 2),
            "never_left_share_covered_median": round(float(np.median(covered)), 2) if covered else None,
            "left_the_path": dict(departures.most_common()),
        }
    if args.json:
        print(json.dumps({"rounds": args.rounds, "seed": args.seed, "off_m": args.off, "routes": out}, indent=2))
    else:
        for route, r in out.items():
            share = r["never_left_share_covered_median"]
            print(
                f"{route}: {r['within_5m']} of {r['n']} within 5 m (mean error {r['mean_error_m']:.2f} m); "
                f"{r.get('never_left_the_path', 0)} never left the expert's path ("
                f"{r.get('never_left_declared_goal', 0)} declared the goal, "
                f"{r.get('never_left_out_of_decisions', 0)} ran out of decisions"
                + (f", median {100 * share:.0f} % of the path covered)" if share is not None else ")")
            )
            for where, k in r["left_the_path"].items():
                print(f"  {k:3d} left it {where}")


if __name__ == "__main__":
    main()
