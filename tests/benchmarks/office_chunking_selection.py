"""Office floors: follow each test direction with the CRF's k best chunkings and let a selector choose (issue 12).

A diagnostic, not a Table I row: ``routekit policy eval --env office`` follows the CRF's best chunking only. For each
leave-one-floor-out fold it trains what Table I's ``complete`` row trains (a CRF and the complete policy on the two
training floors, gold-chunk SDCs, 10 DAgger rounds by default, the passes the inner selection chose: 2, 2, 5), then

* **candidates**: the CRF's ``--k`` best map-free chunkings of a direction (k-best Viterbi over the label lattice,
  :func:`routekit.backend.decoding.constrained_viterbi` with every move legal), each turned into SDCs by
  ``to_sdcs`` and followed by the policy;
* **selector rows**: each training floor's directions chunked by a CRF trained on the *other* training floor alone
  (so the chunkings are those of unseen text) and followed by the fold's policy, each candidate labelled by
  whether it reaches the goal office; the test floor is never read here;
* **selector**: a logistic regression (scikit-learn, standardised features, C = 1) over 12 features of a candidate
  and its rollout -- the CRF score gap to the best chunking, the mean chosen action cost and its gap to the best
  chunking's, the largest chosen cost, the mean and smallest margin between the chosen and the next action's
  cost, ending at a door, every SDC ended by STOP, the chunk-count gap, being the best chunking, a door label last,
  decisions per SDC; the candidate of highest predicted success is followed.

It prints the test floors' success of the first chunking (Table I's ``complete``), of the selector, and of an
oracle that knows which candidate succeeds, per floor and pooled, plus the selector's fit on its own rows (each
training floor's rows scored by a selector fitted on the other's).

    python tests/benchmarks/office_chunking_selection.py [--k 5] [--rounds 10] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

PASSES = {"floor-a": 2, "floor-b": 2, "floor-c": 5}  # `policy eval --env office`'s inner selection (README)


def kbest_chunkings(crf, arrays, tokens, k: int) -> list[tuple[tuple[str, ...], float]]:
    """The CRF's k best labellings of ``tokens`` with their scores (map-free: every move is legal); ``arrays`` is
    :func:`routekit.backend.crf_scores.crf_arrays` of ``crf``."""
    from routekit.backend.decoding import constrained_viterbi
    from routekit.backend.maps import Pose

    state = arrays.state_scores(crf.features(list(tokens)))
    got = constrained_viterbi(state, arrays.transitions, arrays.labels, Pose("anywhere", 0.0),
                              lambda label, pose: pose, k=k, prune=False)
    return [(d.tags, d.score) for d in got]


def candidates(envs, crf, trainer, instructions, k: int) -> list[np.ndarray]:
    """Per direction: the (k x 12) selector features of its candidates and which reach the goal office."""
    from routekit.backend.crf_scores import crf_arrays
    from routekit.backend.maps import Pose
    from routekit.follow.environments import Episode, office_sdc_sequence
    from routekit.follow.policy import choose
    from routekit.follow.rollout import follow_dir
    from routekit.segment.labels import chunks

    params = trainer._rollout_params()
    arrays = crf_arrays(crf)  # once per CRF, not once per direction
    out = []
    for inst in instructions:
        rows, ok = [], []
        for rank, (tags, score) in enumerate(kbest_chunkings(crf, arrays, inst.tokens, k)):
            cs = chunks(tags)
            sdcs, owner = office_sdc_sequence(inst.tokens, cs)
            ep = Episode(inst.id, inst.map, Pose(inst.start[0], inst.start[1]), tuple(sdcs), None, inst.goal,
                         inst.text or " ".join(inst.tokens), inst.map, tuple(owner))
            env = envs[ep.env]
            rng = np.random.default_rng([trainer.seed, 10_000, 0])
            costs, margins = [], []

            def actor(B, active, actions, expert):
                c = trainer.policy_.costs(B, active)
                pick = choose(c, rng)
                costs.append(float(c[pick]))
                second = np.partition(c, 1)[1] if len(c) > 1 else c[0]
                margins.append(float(second - c.min()))
                return pick

            trace = follow_dir(env, ep, trainer.features_, actor, **params)
            rows.append((score, float(np.mean(costs)) if costs else 0.0, max(costs, default=0.0),
                         float(np.mean(margins)) if margins else 0.0, min(margins, default=0.0),
                         env.floor.office_of(trace.end.place) is not None,
                         sum(s.action.is_stop for s in trace.steps) == len(sdcs), len(cs), rank == 0,
                         bool(cs) and cs[-1].label.startswith("ED"), len(trace.steps) / max(len(sdcs), 1)))
            ok.append(bool(env.success(ep, trace.end)))
        r = np.array(rows, dtype=float)
        x = np.column_stack([r[:, 0] - r[0, 0], r[:, 1], r[:, 1] - r[0, 1], r[:, 2], r[:, 3], r[:, 4], r[:, 5],
                             r[:, 6], r[:, 7] - r[0, 7], r[:, 8], r[:, 9], r[:, 10]])
        out.append((x, np.array(ok)))
    return out


def fit_selector(groups):
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    X = np.vstack([x for x, _ in groups])
    y = np.concatenate([ok for _, ok in groups])
    return make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=2000)).fit(X, y)


def success(groups, pick) -> float:
    return round(100.0 * float(np.mean([ok[pick(x)] for x, ok in groups])), 2)


def fold(test_floor: str, k: int, rounds: int) -> dict:
    from routekit.backend.cli import default_corpus
    from routekit.follow.dagger import DaggerTrainer
    from routekit.follow.environments import office_environments, office_episodes
    from routekit.segment.corpus import read_corpus
    from routekit.segment.crf import CrfChunker

    instructions = read_corpus(default_corpus())
    envs = office_environments(instructions=instructions)
    on = lambda *floors: [i for i in instructions if i.map in floors]  # noqa: E731
    a, b = sorted(f for f in envs if f != test_floor)
    crf_of = lambda insts: CrfChunker().fit([i.sequence() for i in insts], [list(i.labels) for i in insts])  # noqa
    trainer = DaggerTrainer(config="complete", rounds=rounds, epochs=PASSES[test_floor]).fit(
        envs, office_episodes(on(a, b), envs))
    own = {x: candidates(envs, crf_of(on(y)), trainer, on(x), k) for x, y in ((a, b), (b, a))}
    test = candidates(envs, crf_of(on(a, b)), trainer, on(test_floor), k)
    selector = fit_selector(own[a] + own[b])
    best = lambda model: (lambda x: int(np.argmax(model.predict_proba(x)[:, 1])))  # noqa: E731
    print(f"  office chunking selection: fold {test_floor} done", file=sys.stderr, flush=True)
    return {"fold": test_floor, "n": len(test),
            "first_chunking": success(test, lambda x: 0), "selector": success(test, best(selector)),
            "oracle": round(100.0 * float(np.mean([ok.any() for _, ok in test])), 2),
            "selector_on_training_floors": {
                "first_chunking": round((success(own[a], lambda x: 0) + success(own[b], lambda x: 0)) / 2, 2),
                "cross_fitted_selector": round((success(own[b], best(fit_selector(own[a])))
                                                + success(own[a], best(fit_selector(own[b])))) / 2, 2)}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--k", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from joblib import Parallel, delayed

    folds = Parallel(n_jobs=args.jobs)(delayed(fold)(f, args.k, args.rounds) for f in sorted(PASSES))
    n = sum(f["n"] for f in folds)
    pooled = {key: round(sum(f[key] * f["n"] for f in folds) / n, 2) for key in ("first_chunking", "selector", "oracle")}
    result = {"k": args.k, "rounds": args.rounds, "folds": folds, "pooled": pooled}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for f in folds:
            print(f"{f['fold']}: first chunking {f['first_chunking']} %, selector {f['selector']} %, "
                  f"oracle {f['oracle']} %")
        print(f"pooled: first chunking {pooled['first_chunking']} %, selector {pooled['selector']} %, "
              f"oracle {pooled['oracle']} %")


if __name__ == "__main__":
    main()
