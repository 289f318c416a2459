"""Why the unknown-map policy does or does not fit its expert on a Stata floor (issue 34, item 1; a diagnostic).

    python tests/benchmarks/stata_policy_diagnosis.py [--data ../shared/data/stata8] [--rounds 5] [--jobs 2]
        [--json] [--learner hinge|ranking] [--action-set product|movement] [-o FILE]

One training set: the start split's training directions of ``--data`` (gold SDCs), trained exactly as ``policy eval
--env stata`` trains the ``complete`` row under the same expert (``--expert decoder``: the fold's global decoder,
its passes chosen inside the fold, gives the sub-goals and the planner features; ``goal``: no decoder). It trains the policy by DAgger and reports

* per round: decisions added, aggregate size, the hinge loss of every epoch, agreement with the expert (the same
  row of A_s; and the same *movement*, whatever landmark the row is paired with);
* the expert alone under the same limits: how often it STOPs at every sub-goal and ends in the goal region;
* with the final policy rolled out on the same training directions (the expert labelling every state): agreement
  by SDC position (first, middle, last) and by the expert's action kind (STOP, turn, path); how often the sub-goal
  place is itself a candidate's end (``subgoal_is_candidate``) and how often the expert's chosen row gets closer to
  it along the full map (``expert_progress``); the rank of the expert's row under the learned costs; how many
  decisions have another row whose features equal the expert's row but whose movement differs
  (``indistinguishable``: no linear cost can prefer the expert there); the candidates per decision;
  own-training success (final node within 5 m of the goal region).

Nothing here is a reported figure of a test set: it reads training directions only.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def _movement(a) -> tuple:
    return (a.kind, a.end, a.move)


def diagnose(planned, train, features, policy, **rollout_params) -> dict:
    """Roll ``policy`` out on ``train`` with the expert labelling every state, under the trainer's step limits
    (``rollout_params``); the per-decision statistics."""
    from routekit.follow.rollout import expert_choice, follow_dir  # noqa: F401

    rows = []

    for ep in train:
        n = len(ep.sdcs)
        log = []

        def actor(B, active, actions, expert, ep=ep, log=log):
            c = policy.costs(B, active)
            k = int(np.argmin(c))
            order = np.argsort(c, kind="stable")
            rank = int(np.flatnonzero(order == expert)[0])
            same = np.flatnonzero(np.all(np.abs(B - B[expert]) < 1e-9, axis=1))
            em = _movement(actions[expert])
            log.append(
                {
                    "rank": rank,
                    "n": len(actions),
                    "row_ok": k == expert,
                    "move_ok": _movement(actions[k]) == em,
                    "kind": actions[expert].kind,
                    "ends": {a.end.place for a in actions},
                    "indistinct": any(_movement(actions[j]) != em for j in same),
                }
            )
            return k

        trace = follow_dir(planned, ep, features, actor, label=True, **rollout_params)
        for s, entry in zip(trace.steps, log):
            pos = "first" if s.sdc == 0 else ("last" if s.sdc == n - 1 else "middle")
            goal = ep.subgoals[s.sdc].place
            entry["pos"] = pos
            entry["subgoal_is_candidate"] = goal in entry.pop("ends")
            d_here = planned.distance(s.pose.place, goal)
            entry["progress"] = (
                s.action.is_stop
                or planned.distance(s.action.end.place, goal) < d_here - 1e-9
                or s.action.kind == "turn"
            )
            rows.append(entry)
        rows[-1]["success"] = bool(planned.success(ep, trace.end))
    return _summarise(rows, len(train))


def _summarise(rows, n_episodes) -> dict:
    def share(xs):
        xs = list(xs)
        return round(100.0 * float(np.mean(xs)), 2) if xs else None

    out = {
        "decisions": len(rows),
        "agreement_row": share(r["row_ok"] for r in rows),
        "agreement_movement": share(r["move_ok"] for r in rows),
        "by_position": {
            p: {
                "n": sum(r["pos"] == p for r in rows),
                "agreement_movement": share(r["move_ok"] for r in rows if r["pos"] == p),
            }
            for p in ("first", "middle", "last")
        },
        "by_expert_kind": {
            k: {
                "n": sum(r["kind"] == k for r in rows),
                "agreement_movement": share(r["move_ok"] for r in rows if r["kind"] == k),
            }
            for k in ("stop", "turn", "path")
        },
        "expert_rank": {
            "median": float(np.median([r["rank"] for r in rows])),
            "top1": share(r["rank"] == 0 for r in rows),
            "top5": share(r["rank"] < 5 for r in rows),
        },
        "subgoal_is_candidate": share(r["subgoal_is_candidate"] for r in rows),
        "expert_progress": share(r["progress"] for r in rows),
        "indistinguishable": share(r["indistinct"] for r in rows),
        "candidates": {"median": float(np.median([r["n"] for r in rows])), "max": int(max(r["n"] for r in rows))},
        "own_training_success": share(r["success"] for r in rows if "success" in r),
        "directions": n_episodes,
    }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2].parent / "shared" / "data" / "stata8"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("-o", "--output")
    ap.add_argument("--trainer", default="{}", help="extra DaggerTrainer parameters, as JSON")
    ap.add_argument(
        "--expert",
        default="decoder",
        choices=("decoder", "goal", "aligned"),
        help="the expert's sub-goals (routekit.follow.stata.environment.EXPERTS)",
    )
    args = ap.parse_args(argv)

    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.stata.environment import stata_environment
    from routekit.follow.stata.expert_reach import STATA_MAX_STEPS
    from routekit.follow.stata.planner import DecoderPlanner, decoder_episodes, with_planner
    from routekit.follow.stata.protocol import floor_start_split
    from routekit.follow.stata.receding import learned_unknown_cost
    from routekit.follow.stata.space_cache import space_of
    from routekit.follow.stata.training import train_decoder
    from routekit.segment.stata import gold_annotator, load_stata_floor

    t0 = time.perf_counter()
    floor = load_stata_floor(args.data)
    env = stata_environment(args.data)
    gold = floor.annotations[gold_annotator(floor)]
    tr, _, _ = floor_start_split(env, floor, sorted(gold))
    space = space_of(env)
    if args.expert == "decoder":  # the decoder's sub-goals and its planner features, as policy eval trains them
        decoder, passes, _ = train_decoder(space, floor, gold, tr)
        planned = with_planner(
            env, DecoderPlanner(space, decoder, learned_unknown_cost(decoder, space, floor, gold, tr))
        )
        train = decoder_episodes(planned, floor, gold, tr, decoder, space)
        print(f"decoder trained ({passes} passes)", file=sys.stderr)
    else:  # no decoder: policy eval attaches the planner with the decoder's sub-goals only
        from routekit.follow.stata.environment import stata_episodes

        planned = env
        train = [e for e in stata_episodes(env, floor, gold, indices=tr, cuts=args.expert) if e.subgoals]
    print(f"{len(train)} training episodes in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    trainer = DaggerTrainer(
        rounds=args.rounds, max_steps=STATA_MAX_STEPS, jobs=args.jobs, progress=True, **json.loads(args.trainer)
    )
    from routekit.follow.stata.expert_reach import expert_reach

    reach = expert_reach(planned, train, **{k: v for k, v in trainer._rollout_params().items() if k != "full_map"})
    trainer.fit({env.name: planned}, train)
    out = {
        "data": args.data,
        "training_directions": len(train),
        "rounds": args.rounds,
        "expert": args.expert,
        "trainer": trainer.policy_params(),
        "history": trainer.history_,
        "expert_alone": reach,
        "final": diagnose(planned, train, trainer.features_, trainer.policy_, **trainer._rollout_params()),
        "wall_seconds": round(time.perf_counter() - t0, 1),
    }
    text = json.dumps(out, indent=2)
    if args.output:
        Path(args.output).write_text(text + "\n")
    print(text if args.json else json.dumps(out["final"], indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
