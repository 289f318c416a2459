"""Random splits of a Stata floor (Fig. 5 of the imitation-learning paper): ``n`` random splits with the start split's
training and test sizes, each training the complete policy (``rounds`` DAgger rounds, configurable separately, since 150
trainings must fit the machine) and following its test directions with the predicted SDCs; the splits run in parallel
through :func:`routekit.segment.plumbing.parallel.run_parallel`.
"""

from __future__ import annotations

import numpy as np
from joblib import delayed

from routekit.segment.plumbing.parallel import run_parallel

from .criteria import within_fractions
from .expert_reach import STATA_MAX_SDC_STEPS, STATA_MAX_STEPS
from .prepared import PreparedFloor

__all__ = ["random_splits"]


def _one_split(k: int, envs, train, test, trainer_params, demonstrations=None, decoder=None) -> dict:
    """One random split: train the complete policy (with the decoder's sub-goals when ``decoder`` is
    ``(floor, gold, training indices, decoder params)``: a decoder trained on the split's training directions, as
    Table I's rows train) and follow the split's test directions."""
    from ..dagger import DaggerTrainer
    from ..evaluation import follow_all, score_rollouts

    if decoder is not None:
        from .planner import decoder_episodes
        from .space_cache import space_of
        from .training import train_decoder

        env = next(iter(envs.values()))
        floor, gold, tr, params = decoder
        space = space_of(env)
        fitted = train_decoder(space, floor, gold, tr, params)[0]
        train = decoder_episodes(env, floor, gold, tr, fitted, space)
    trainer = DaggerTrainer(config="complete", **trainer_params).fit(envs, train, demonstrations=demonstrations)
    ends = follow_all(envs, test, trainer.features_, trainer.policy_, seed=trainer.seed, **trainer._rollout_params())
    ok, err = score_rollouts(envs, test, ends)
    return {
        "split": k,
        "success": round(100.0 * float(np.mean(ok)), 2),
        "mean_error_m": round(float(np.mean(err)), 2),
        **within_fractions(err),
    }


def random_splits(
    data: PreparedFloor,
    *,
    n: int = 150,
    rounds: int = 25,
    jobs: int = 1,
    seed: int = 0,
    progress: bool = True,
    decoder_params: dict | None = None,
    **trainer_params,
) -> dict:
    """Fig. 5: ``n`` random splits with the start split's sizes (module docstring); split ``k`` draws its
    permutation from ``default_rng([seed, k])``. Each split trains as Table I's rows do: with the decoder's
    sub-goals (``data.cuts == "decoder"``) a decoder is trained on the split's training directions first, its
    passes chosen inside the split."""
    from dataclasses import replace

    from ..dagger import DaggerTrainer, expert_demonstrations

    trainer_params.setdefault("max_steps", STATA_MAX_STEPS)
    trainer_params.setdefault("max_sdc_steps", STATA_MAX_SDC_STEPS)
    trainer_params.setdefault("learner", "softmax")
    env = data.env
    envs = {env.name: env}
    idx = list(data.indices)
    n_train = len(data.split.train)
    params = {"rounds": rounds, "seed": seed, **trainer_params}
    by_decoder = data.cuts == "decoder"
    demonstrations = None
    if not by_decoder:
        # the expert's passes (canonical paths) once per direction, not once per split's training
        demonstrations = expert_demonstrations(
            envs, [data.train[i] for i in idx], **DaggerTrainer(config="complete", **params)._rollout_params()
        )
    gold = data.gold_sdcs
    tasks = []
    for k in range(n):
        order = np.random.default_rng([seed, k]).permutation(len(idx))
        tr = [idx[j] for j in order[:n_train]]
        train = [data.train[i] for i in tr]
        test = [data.main[idx[j]] for j in order[n_train:]]
        if by_decoder:
            test = [replace(e, units=()) for e in test]
        tasks.append(
            delayed(_one_split)(
                k,
                envs,
                train,
                test,
                params,
                demonstrations,
                (data.floor, gold, tr, decoder_params) if by_decoder else None,
            )
        )
    per = sorted(
        run_parallel(
            tasks,
            jobs=jobs,
            progress=progress,
            name="random splits: split",
            describe=lambda r: f"split {r['split']}: {r['success']:.1f} %",
        ),
        key=lambda r: r["split"],
    )
    s = np.array([r["success"] for r in per])
    e = np.array([r["mean_error_m"] for r in per])
    return {
        "n": n,
        "rounds": rounds,
        "train": n_train,
        "test": len(idx) - n_train,
        "expert": "decoder" if by_decoder else data.cuts,
        "success_mean": round(float(s.mean()), 2),
        "success_std": round(float(s.std()), 2),
        "mean_error_mean": round(float(e.mean()), 2),
        "mean_error_std": round(float(e.std()), 2),
        "per_split": per,
    }
