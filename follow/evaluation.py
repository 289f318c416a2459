"""Table I of the imitation-learning paper on routekit's environments: measures and the seven configurations.

Measures (pure functions of finished rollouts): *success* is the environment's own test (office: the final place
is the goal office's door) and the *error* its distance (office: metres, straight line from the final place to the
goal office's door); both are averaged over test directions, success in percent.

Office protocol: **held out by map** (leave one floor out: train on the directions of two floors, test on the
third's, pool the three test sets), so every test direction is followed through a floor the policy never saw.
Each fold trains the CRF front end on the training floors' instructions only; test SDCs are ``to_sdcs`` over the
CRF's chunks. The policy is trained on the training directions' gold-chunk SDCs (their expert sub-goals need the
gold chunks). Besides Table I's seven rows, ``complete+gold-chunks`` follows the test directions' gold-chunk SDCs
with the complete policy (the oracle front end).

``random-destination`` is the expectation for a destination drawn uniformly from the test floor's places
(complete graph knowledge, as the paper's footnote): success = the share of places that are the goal door, error =
the mean distance of all places to it.
"""

from __future__ import annotations

import sys
from typing import Sequence

import numpy as np
from joblib import delayed

from routekit.segment.cross_validation import run_parallel

from .dagger import DaggerTrainer, rollout_many
from .environments import Environment, Episode

__all__ = ["CONFIGS", "PAPER_TABLE1", "score_rollouts", "random_destination", "evaluate_office", "format_table"]

CONFIGS = ("complete", "full-map", "no-similarity", "no-stop", "no-verbs-relations", "supervised",
           "random-destination")
PAPER_TABLE1 = {"complete": (79.0, 2.39), "full-map": (85.0, 3.35), "no-similarity": (64.0, 4.44),
                "no-stop": (50.0, 7.15), "no-verbs-relations": (36.0, 16.56), "supervised": (71.0, 7.38),
                "random-destination": (5.0, 32.79)}
"""The paper's Table I: (success within 5 m in %, mean error in m), Stata floor, 14 test directions."""


def score_rollouts(envs: dict, episodes: Sequence[Episode], ends) -> tuple[list[bool], list[float]]:
    """Per-episode success and error of the end poses."""
    ok = [bool(envs[e.env].success(e, p)) for e, p in zip(episodes, ends)]
    err = [float(envs[e.env].error(e, p)) for e, p in zip(episodes, ends)]
    return ok, err


def random_destination(envs: dict, episodes: Sequence[Episode]) -> tuple[float, float]:
    """Expected success (share) and error of a uniformly random place as the destination, averaged over episodes."""
    from routekit.backend.maps import Pose

    succ, errs = [], []
    for e in episodes:
        env: Environment = envs[e.env]
        poses = [Pose(p, 0.0) for p in env.nodes]
        succ.append(np.mean([env.success(e, p) for p in poses]))
        errs.append(np.mean([env.error(e, p) for p in poses]))
    return float(np.mean(succ)), float(np.mean(errs))


def _row(config: str, ok, err) -> dict:
    return {"config": config, "success": round(100.0 * float(np.mean(ok)), 2) if len(ok) else 0.0,
            "mean_error_m": round(float(np.mean(err)), 2) if len(err) else 0.0, "n": len(ok)}


def _fold_config(fold: str, config: str, envs, train, test_crf, test_gold, trainer_params):
    if config == "random-destination":
        s, e = random_destination(envs, test_gold)
        return fold, config, [s] * 0, [], (s, e, len(test_gold))
    trainer = DaggerTrainer(config=config, **trainer_params).fit(envs, train)
    params = trainer._rollout_params()
    out = {}
    for name, test in (("crf", test_crf), ("gold", test_gold)):
        if name == "gold" and config != "complete":
            continue
        res = rollout_many(envs, test, trainer.features_, trainer.policy_, seed=trainer.seed, round_=10_000,
                           **params)
        out[name] = score_rollouts(envs, test, [r[1] for r in res])
    return fold, config, out, trainer.history_, None


def evaluate_office(*, rounds: int = 25, configs: Sequence[str] = CONFIGS, jobs: int = 1, seed: int = 0,
                    train_limit: int | None = None, progress: bool = True, **trainer_params) -> dict:
    """Leave-one-floor-out Table I on the embedded office corpus (module docstring); the ``policy eval`` JSON."""
    from routekit.backend.cli import default_corpus
    from routekit.segment.corpus import read_corpus
    from routekit.segment.crf import CrfChunker

    from .environments import office_environments, office_episodes

    instructions = read_corpus(default_corpus())
    envs = office_environments(instructions=instructions)
    tasks = []
    for fold in sorted(envs):
        train_inst = [i for i in instructions if i.map != fold]
        test_inst = [i for i in instructions if i.map == fold]
        if train_limit:
            train_inst = train_inst[::max(1, len(train_inst) // train_limit)][:train_limit]
        crf = CrfChunker().fit([i.sequence() for i in train_inst], [list(i.labels) for i in train_inst])
        train = office_episodes(train_inst, envs)
        test_gold = office_episodes(test_inst, envs)
        test_crf = office_episodes(test_inst, envs, tagger=crf)
        for config in configs:
            tasks.append(delayed(_fold_config)(fold, config, envs, train, test_crf, test_gold,
                                               dict(rounds=rounds, seed=seed, **trainer_params)))
    results = run_parallel(tasks, jobs=jobs, progress=progress, name="policy eval: fold x config",
                           describe=lambda r: f"{r[0]} {r[1]}")
    pooled: dict[str, list] = {}
    history = {}
    for fold, config, out, hist, rnd in results:
        if rnd is not None:
            pooled.setdefault(config, [[], [], 0])
            s, e, n = rnd
            pooled[config][0].append(s * n)
            pooled[config][1].append(e * n)
            pooled[config][2] += n
            continue
        history[f"{fold}/{config}"] = hist
        for name, (ok, err) in out.items():
            key = config if name == "crf" else "complete+gold-chunks"
            pooled.setdefault(key, [[], []])
            pooled[key][0].extend(ok)
            pooled[key][1].extend(err)
    rows = []
    for config in list(configs) + ["complete+gold-chunks"]:
        if config not in pooled:
            continue
        if config == "random-destination":
            ss, ee, n = pooled[config]
            rows.append({"config": config, "success": round(100 * sum(ss) / n, 2),
                         "mean_error_m": round(sum(ee) / n, 2), "n": n})
        else:
            rows.append(_row(config, *pooled[config]))
    return {"env": "office",
            "protocol": "leave one floor out (train on two floors' directions, test on the third; pooled); CRF "
                        "chunks -> to_sdcs for test SDCs, gold-chunk SDCs for training; success = ends at the goal "
                        f"office's door; error = metres to it; DAgger rounds = {rounds}, seed = {seed}",
            "rows": rows, "paper_table1": {k: {"success": v[0], "mean_error_m": v[1]} for k, v in PAPER_TABLE1.items()},
            "history": history}


def format_table(result: dict) -> str:
    lines = [f"{'configuration':24} {'success %':>9} {'mean err':>9} {'n':>5}   paper: success, error (Stata)"]
    for r in result["rows"]:
        p = PAPER_TABLE1.get(r["config"])
        paper = f"{p[0]:.0f} %, {p[1]:.2f} m" if p else ""
        lines.append(f"{r['config']:24} {r['success']:9.2f} {r['mean_error_m']:9.2f} {r['n']:5d}   {paper}")
    return "\n".join(lines)
