"""Overhead of the Dask backend (issue 15; a benchmark, not a test).

Wall time of two parallel jobs on three runners -- joblib's local processes with ``jobs`` 1 and 2, and joblib's
Dask backend on a ``LocalCluster`` of 2 single-threaded workers (``--scheduler local:2``) -- and whether their
results are identical:

- the Stata random splits (Fig. 5; ``routekit policy eval --env stata --splits N --split-rounds 1``): ``N`` splits
  of 1 DAgger round each (docs/cluster.md's figure is N = 150; ``--splits`` runs fewer), the floor's episodes prepared
  once beforehand and not timed;
- one DAgger round (round 2 of a fresh training, as ``bench_policy.py``) over SAIL's grid and jelly sentences,
  the rollouts split into ``4 x jobs`` chunks.

The cluster is started before the timings (its start-up is reported apart), so a Dask figure is what each job
costs on a running cluster: scattering its shared inputs (the environment(s), once per worker and job) plus the
per-task scheduling.

    python tests/benchmarks/bench_cluster.py [--stata ../shared/data/stata8] [--sail ../shared/data/sail]
        [--splits 150] [--skip-dagger] [--json]
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time


def _time(fn):
    t0 = time.perf_counter()
    out = fn()
    return round(time.perf_counter() - t0, 2), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stata", default="../shared/data/stata8")
    ap.add_argument("--sail", default="../shared/data/sail")
    ap.add_argument("--splits", type=int, default=150, help="random splits to time (default 150, docs/cluster.md's)")
    ap.add_argument("--skip-dagger", action="store_true", help="time the Stata splits only")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.environments import sail_environments, sail_episodes
    from routekit.follow.evaluation import sail_tagger
    from routekit.follow.stata.prepared import stata_folds
    from routekit.follow.stata.random_splits import random_splits
    from routekit.segment.plumbing.parallel import Scheduler, use_scheduler

    runners = [("jobs 1", 1, None), ("jobs 2", 2, None), ("dask local:2", 2, "dask")]
    cluster = Scheduler(local_workers=2)
    startup, _ = _time(cluster.connect)
    print(f"LocalCluster of 2 workers started in {startup} s", file=sys.stderr)
    result = {"cluster_startup_s": startup}
    try:
        print("preparing the Stata floor's episodes", file=sys.stderr)
        data = stata_folds(args.stata, jobs=2, progress=False)
        env_bytes = len(pickle.dumps({data.env.name: data.env}))
        splits, outputs = {}, {}
        for label, jobs, backend in runners:
            with use_scheduler(cluster if backend else None):
                secs, out = _time(lambda: random_splits(data, n=args.splits, rounds=1, jobs=jobs, progress=False))
            splits[label], outputs[label] = secs, out
            print(f"  {args.splits} Stata splits, {label}: {secs} s", file=sys.stderr)
        first = outputs[runners[0][0]]
        result["stata_splits"] = {
            "n": args.splits,
            "wall_s": splits,
            "shared_env_bytes": env_bytes,
            "identical": len({json.dumps(o) for o in outputs.values()}) == 1,
            "splits_differing_from_jobs_1": {
                label: [a["split"] for a, b in zip(first["per_split"], o["per_split"]) if a != b]
                for label, o in outputs.items()
                if o != first
            },
        }
        if not args.skip_dagger:
            tagger = sail_tagger(args.stata)
            envs = sail_environments(args.sail)
            train = [e for e in sail_episodes(args.sail, envs, tagger) if e.env != "l"]
            rounds, policies = {}, {}
            for label, jobs, backend in runners:
                with use_scheduler(cluster if backend else None):
                    fitted = DaggerTrainer(rounds=2, jobs=jobs).fit(envs, train)
                rounds[label] = fitted.history_[1]["seconds"]
                policies[label] = fitted.policy_.flat().tobytes()
                print(
                    f"  one DAgger round over {len(train)} SAIL sentences, {label}: {rounds[label]} s", file=sys.stderr
                )
            result["dagger_round"] = {
                "training_sentences": len(train),
                "wall_s": rounds,
                "shared_envs_bytes": len(pickle.dumps(envs)),
                "identical": len(set(policies.values())) == 1,
            }
    finally:
        cluster.close()
    if args.json:
        print(json.dumps(result, indent=2))
        return
    s = result["stata_splits"]
    print(
        f"{s['n']} Stata splits: "
        + ", ".join(f"{k} {v} s" for k, v in s["wall_s"].items())
        + f" (identical results: {s['identical']})"
    )
    if "dagger_round" in result:
        d = result["dagger_round"]
        print(
            f"one DAgger round ({d['training_sentences']} sentences): "
            + ", ".join(f"{k} {v} s" for k, v in d["wall_s"].items())
            + f" (identical policies: {d['identical']})"
        )
    print(f"cluster start-up {result['cluster_startup_s']} s")


if __name__ == "__main__":
    main()
