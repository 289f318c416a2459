"""How well the policy fits its own training directions on a Stata floor under each expert (a diagnostic, not a
test; it chose ``--stata-expert``'s default on training directions only).

Takes the first ``--n`` directions with gold SDCs, trains a supervised policy for ``--rounds`` rounds on them with
each expert's sub-goals (:data:`routekit.follow.stata.environment.EXPERTS`), and prints the share of those same
directions it ends within 5 m of the goal region (start heading known).

    python tests/benchmarks/stata_expert_fit.py [--data ../shared/data/stata8] [--n 40] [--rounds 2] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/stata8")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.evaluation import follow_all, score_rollouts
    from routekit.follow.stata.environment import EXPERTS, stata_environment, stata_episodes
    from routekit.follow.stata.expert_reach import STATA_MAX_STEPS
    from routekit.segment.stata import gold_annotator, load_stata_floor

    env = stata_environment(args.data)
    floor = load_stata_floor(args.data)
    envs = {env.name: env}
    out = {"n": args.n, "rounds": args.rounds, "training_success": {}}
    for cuts in EXPERTS:
        episodes = [
            e for e in stata_episodes(env, floor, floor.annotations[gold_annotator(floor)], cuts=cuts) if e.subgoals
        ][: args.n]
        trainer = DaggerTrainer(
            rounds=args.rounds, schedule="supervised", max_steps=STATA_MAX_STEPS, jobs=args.jobs
        ).fit(envs, episodes)
        ends = follow_all(
            envs, episodes, trainer.features_, trainer.policy_, jobs=args.jobs, **trainer._rollout_params()
        )
        ok, _ = score_rollouts(envs, episodes, ends)
        out["training_success"][cuts] = round(100.0 * float(np.mean(ok)), 2)
    print(
        json.dumps(out, indent=2)
        if args.json
        else "\n".join(f"{k}: {v:.2f} % of its own training directions" for k, v in out["training_success"].items())
    )


if __name__ == "__main__":
    main()
