"""How long one DAgger round and one policy decision take on a Stata floor (issue 34's targets: <= 5 s a round,
<= 5 ms a decision, median, on 2 cores).

    python tests/benchmarks/stata_policy_speed.py [--data ../shared/data/stata8] [--rounds 3] [--jobs 2]
        [--stata-expert goal|decoder] [--json]

Trains the complete policy as ``policy eval --env stata`` does on the start split's training directions (its
defaults: the goal expert, the softmax learner, the per-SDC limit of 20; with ``--stata-expert decoder`` the
decoder's sub-goals and planner features, the decoder's passes fixed at 0 here instead of chosen, which changes
its weights, not its cost), prints each round's wall time, then times every decision of the policy following the
test directions (features, planner and choice; perception included).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2].parent / "shared" / "data" / "stata8"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--stata-expert", default="goal", choices=("goal", "decoder"))
    args = ap.parse_args(argv)

    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.rollout import follow_dir
    from routekit.follow.stata.expert_reach import STATA_MAX_SDC_STEPS, STATA_MAX_STEPS
    from routekit.follow.stata.planner import DecoderPlanner, decoder_episodes, with_planner
    from routekit.follow.stata.prepared import stata_folds
    from routekit.follow.stata.receding import learned_unknown_cost
    from routekit.follow.stata.space_cache import space_of
    from routekit.follow.stata.training import train_decoder

    data = stata_folds(args.data, jobs=args.jobs, cuts=args.stata_expert, progress=False)
    env, floor = data.env, data.floor
    gold = data.gold_sdcs
    tr, te, _ = data.split
    planned = env
    if args.stata_expert == "decoder":
        space = space_of(env)
        decoder = train_decoder(space, floor, gold, tr, {"epoch_candidates": (0,)})[0]
        planned = with_planner(
            env, DecoderPlanner(space, decoder, learned_unknown_cost(decoder, space, floor, gold, tr))
        )
        train = decoder_episodes(planned, floor, gold, tr, decoder, space)
    else:
        train = [data.train[i] for i in tr]
    trainer = DaggerTrainer(
        rounds=args.rounds,
        max_steps=STATA_MAX_STEPS,
        max_sdc_steps=STATA_MAX_SDC_STEPS,
        learner="softmax",
        jobs=args.jobs,
        progress=True,
    )
    started = time.perf_counter()
    trainer.fit({env.name: planned}, train)
    fit_seconds = time.perf_counter() - started
    policy = trainer.policy_
    times = []

    def actor(B, active, actions, expert):
        return int(np.argmin(policy.costs(B, active)))

    for i in te:
        ep = data.main[i]
        t0 = time.perf_counter()
        trace = follow_dir(
            planned, ep, trainer.features_, actor, max_steps=STATA_MAX_STEPS, max_sdc_steps=STATA_MAX_SDC_STEPS
        )
        times.append((time.perf_counter() - t0) / max(len(trace.steps), 1))
    out = {
        "expert": args.stata_expert,
        "fit_seconds": round(fit_seconds, 2),
        "round_seconds": [h["seconds"] for h in trainer.history_],
        "round_seconds_max": max(h["seconds"] for h in trainer.history_),
        "decision_ms_median": round(1000 * float(np.median(times)), 2),
        "decision_ms_p90": round(1000 * float(np.percentile(times, 90)), 2),
        "directions": len(te),
        "training_directions": len(train),
        "jobs": args.jobs,
    }
    print(
        json.dumps(out, indent=2)
        if args.json
        else f"DAgger rounds: {out['round_seconds']} s (max {out['round_seconds_max']} s); one decision: median "
        f"{out['decision_ms_median']} ms, 90th percentile {out['decision_ms_p90']} ms"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
