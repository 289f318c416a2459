"""Table I and Fig. 5 of the imitation-learning paper on a Stata-style floor directory.

**SDCs.** The gold SDCs are one human annotator's (``stefie10`` when present, else the first human annotator in
name order; ``crf_chunker`` is never gold). Each direction's *predicted* SDCs come from an
:class:`~routekit.segment.sdc_tagger.SdcTagger` cross-validated by subject
(:func:`routekit.segment.sdc_tagger.cross_validate_sdcs`, ``sdc_folds`` folds of whole subjects): the tagger that
reads a direction never saw its subject's annotations. Policies train on the training directions' gold SDCs (the
expert's cuts need them, as on the office floors); test directions are followed with the predicted SDCs (Table I's
rows) and with the gold SDCs (``complete+gold-sdcs``, the oracle front end).

**(1) The start split** (:func:`start_split`, the paper's "directions starting to the left of a particular point
were in the training set"): directions are ordered by the x coordinate of their start region's centroid and the
threshold is the gap between two distinct start x values whose training share is nearest 16/30 (the paper's 16
training and 14 test directions); ties go to the smaller threshold. A start region's directions all fall on one
side, so the split holds out whole start places; on a floor of 10 routes x 15 subjects the achievable shares are
multiples of 15/150. Table I's seven configurations (:data:`routekit.follow.evaluation.CONFIGS`) plus
``complete+gold-sdcs``; each row also has the fractions of test directions ending within 10 m and 15 m of the
goal region (for Kollar et al. 2010's curve). ``followers`` is the human ceiling from ``follower_check.csv``
(a 1 for the subject x route; 0 and -1 count as failures), over all directions and over the test split.

Measures (:class:`~routekit.follow.stata.environment.StataEnvironment`): error = metres from the final node to the
goal region (0 inside); success = error <= 5 m.

**Beside the paper's corpus.** ``corpus`` profiles the floor's directions (:func:`corpus_profile`: gold SDCs per
direction, metres of the shortest roadmap route) next to :data:`PAPER_CORPUS`, and ``per_route`` breaks each
trained row of the start split down by route (:func:`route_breakdown`), since a floor's 150 directions are 10
routes written by 15 subjects and its test split holds only a few of those routes.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from joblib import delayed

from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.plumbing.parallel import run_parallel

from ..evaluation import CONFIGS, PAPER_TABLE1, fold_config
from .corpus_profile import PAPER_CORPUS, corpus_profile
from .criteria import random_destination_criteria, score_ends
from .decoder_evaluation import DECODER_ROWS, evaluate_global, fold_test_sdcs
from .environment import check_expert, follower_ceiling, route_breakdown, route_name
from .expert_reach import STATA_MAX_SDC_STEPS, STATA_MAX_STEPS, expert_reach, pooled_reach
from .prepared import PreparedFloor, stata_folds
from .protocol import Fold, StataProtocol
from .random_splits import random_splits
from .swapped_words import swapped_episodes, swapped_pairs
from .training import check_decoder_params

__all__ = [
    "ORACLE",
    "STATA_POLICY_DEFAULTS",
    "STATA_CONFIGS",
    "check_configs",
    "default_configs",
    "fold_decoders",
    "evaluate_stata",
]


ORACLE = "complete+gold-sdcs"
STATA_POLICY_DEFAULTS = {"max_steps": STATA_MAX_STEPS, "max_sdc_steps": STATA_MAX_SDC_STEPS, "learner": "softmax"}
"""The DAgger policy's decision limits and learner on Stata floors, unless :func:`evaluate_stata` is given others."""
STATA_CONFIGS = tuple(CONFIGS) + tuple(DECODER_ROWS)
"""What :func:`evaluate_stata`'s ``configs`` may name: Table I's seven (:data:`routekit.follow.evaluation.CONFIGS`)
and the global decoder's rows (:data:`~routekit.follow.stata.decoder_evaluation.DECODER_ROWS`); ``complete``
brings :data:`ORACLE` with it."""


def default_configs(protocol: StataProtocol) -> tuple[str, ...]:
    """:func:`evaluate_stata`'s rows when none are asked for: Table I's seven, the global decoder and the receding
    horizon on the start split; per route, the complete and supervised policies, the decoders and
    random-destination."""
    if not protocol.per_route:
        return tuple(CONFIGS) + ("global-decoder", "receding-horizon")
    return ("complete", "supervised", "global-decoder", "receding-horizon", "random-destination")


def check_configs(
    configs: Sequence[str], *, learner: str | None = None, cuts: str | None = None, decoder_params: dict | None = None
) -> None:
    """Raise a one-line :class:`~routekit.segment.plumbing.errors.ParameterError`, naming the bad value and the valid
    ones, for a configuration not in :data:`STATA_CONFIGS` (or none at all), a DAgger ``learner`` not in
    :data:`routekit.follow.dagger.LEARNERS`, an expert ``cuts`` not in
    :data:`~routekit.follow.stata.environment.EXPERTS` or ``decoder_params`` the decoder cannot use
    (:func:`~routekit.follow.stata.training.check_decoder_params`).

    Examples
    --------
    >>> check_configs(["complete", "global-decoder"])
    >>> check_configs(["complete", "full"])
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ParameterError: unknown configuration 'full' (valid: complete, full-map, no-similarity, no-stop, no-verbs-relations, supervised, random-destination, global-decoder, global-decoder+gold-sdcs, global-decoder+prior, receding-horizon, receding-horizon+gold-sdcs)
    """
    if not configs:
        raise ParameterError(f"no configuration to evaluate (valid: {', '.join(STATA_CONFIGS)})")
    for config in configs:
        if config not in STATA_CONFIGS:
            raise ParameterError(f"unknown configuration {config!r} (valid: {', '.join(STATA_CONFIGS)})")
    if learner is not None:
        from ..dagger import LEARNERS

        if learner not in LEARNERS:
            raise ParameterError(f"unknown learner {learner!r} (valid: {', '.join(LEARNERS)})")
    if cuts is not None:
        check_expert(cuts)
    check_decoder_params(decoder_params)


def fold_decoders(
    data: PreparedFloor,
    folds: Sequence[Fold],
    *,
    jobs: int = 1,
    progress: bool = True,
    decoder_params: dict | None = None,
    receding: bool = False,
) -> dict:
    """``{fold: (decoder, chosen passes, inner figures)}``: each fold's global decoder trained on its training
    directions alone (:func:`routekit.follow.stata.training.train_decoder`), in parallel."""
    tasks = [
        delayed(_fold_decoder)(name, data.env, data.floor, data.gold_sdcs, tr, decoder_params, receding)
        for name, tr, _ in folds
    ]
    return dict(
        run_parallel(tasks, jobs=jobs, progress=progress, name="global decoder training: fold", describe=lambda r: r[0])
    )


def _fold_decoder(name, env, floor, gold, train, decoder_params, receding=False):
    from .space_cache import space_of
    from .training import train_decoder

    return name, train_decoder(space_of(env), floor, gold, train, decoder_params, receding=receding)


def _fold_training(data: PreparedFloor, folds: Sequence[Fold], trained: dict) -> dict:
    """``{fold: training episodes}``: the expert's sub-goals from the fold's decoder (``cuts == "decoder"``), else
    the prepared training episodes of the fold's directions."""
    fold_train = {}
    for name, tr, _te in folds:
        if data.cuts == "decoder":
            from .planner import decoder_episodes
            from .space_cache import space_of

            fold_train[name] = decoder_episodes(
                data.env, data.floor, data.gold_sdcs, tr, trained[name][0], space_of(data.env)
            )
        else:
            fold_train[name] = [data.train[i] for i in tr]
    return fold_train


def _expert_alone(
    env, folds: Sequence[Fold], fold_train: dict, trainer_params: dict, jobs: int, progress: bool
) -> dict:
    """How often the expert alone reaches its sub-goals under the policy's decision limits, per fold and pooled."""
    rollout = {"max_steps": trainer_params["max_steps"], "max_sdc_steps": trainer_params["max_sdc_steps"]}
    reach = run_parallel(
        [delayed(expert_reach)(env, fold_train[name], name=name, **rollout) for name, _, _ in folds],
        jobs=jobs,
        progress=progress,
        name="expert alone: fold",
        describe=lambda r: f"{r['fold']}: {r['subgoals']:.1f} % of sub-goals",
    )
    return {"per_fold": reach, **pooled_reach(reach)}


def _planned_environments(data: PreparedFloor, folds: Sequence[Fold], trained: dict) -> dict:
    """``{fold: environments}`` whose planner is the fold's decoder (the policy's decoder features)."""
    from .planner import DecoderPlanner, with_planner
    from .receding import learned_unknown_cost
    from .space_cache import space_of

    env = data.env
    space = space_of(env)
    out = {}
    for name, tr, _ in folds:
        decoder, _, inner = trained[name]
        cost = (
            inner["unknown_cost"]["cost"]
            if "unknown_cost" in inner
            else learned_unknown_cost(decoder, space, data.floor, data.gold_sdcs, tr)
        )
        out[name] = {env.name: with_planner(env, DecoderPlanner(space, decoder, cost))}
    return out


def _policy_tasks(data, folds, fold_sdcs, partner, fold_train, fold_envs, policy_configs, units, params) -> list:
    """``(dispatch rank, task)`` of every (fold, policy configuration): its test sets are the fold's test
    directions with their SDCs, the oracle's gold SDCs, its own training directions and the swapped words."""
    tasks = []
    for name, _tr, te in folds:
        sdcs = fold_sdcs[name]
        main = {i: replace(data.main[i], sdcs=tuple(sdcs[i]), units=units(len(sdcs[i]))) for i in te}
        tests = {"main": [main[i] for i in te], "oracle": [data.oracle[i] for i in te], "self": fold_train[name]}
        swapped = swapped_episodes(main, {i: partner[i] for i in te if i in partner}, lambda j: sdcs[j], units)
        if swapped:
            tests["task:swapped"] = swapped
        tasks += [
            (_task_order(c), delayed(fold_config)(name, c, fold_envs[name], fold_train[name], tests, params, True))
            for c in policy_configs
        ]
    return tasks


def _policy_row(env, floor, folds, partner, config: str, fold_results: list, test_all: list) -> dict:
    """A trained policy's row (or the oracle's) over the pooled test directions, with the swapped-words control
    against the original and the partner's goal and the policy's success on its own training directions."""
    goals = [floor.directions[i].goal_region for i in test_all]
    test_set = "oracle" if config == ORACLE else "main"
    ends = [p for r in fold_results for p in r[2][test_set][2]]
    row = {"config": config, **score_ends(env, goals, [p.place for p in ends])}
    sw_ok = [ok for r in fold_results if "task:swapped" in r[2] for ok in r[2]["task:swapped"][0]]
    row["swapped_words_success"] = round(100.0 * float(np.mean(sw_ok)), 2) if config != ORACLE and sw_ok else None
    # the same rollouts against the partner direction's goal: where the swapped words lead
    sw_ids, sw_ends = _swapped_ends(folds, partner, fold_results)
    if config != ORACLE and sw_ends:
        hits = [
            env.region_distance(floor.directions[partner[i]].goal_region, p.place) <= env.success_radius
            for i, p in zip(sw_ids, sw_ends)
        ]
        row["swapped_words_partner_goal"] = round(100.0 * float(np.mean(hits)), 2)
    own = [o for r in fold_results if "self" in r[2] for o in r[2]["self"][0]]
    if own and config != ORACLE:
        row["own_training_success"] = round(100.0 * float(np.mean(own)), 2)
    return row


def _swapped_ends(folds, partner: dict, fold_results: list) -> tuple[list, list]:
    """The directions followed with their partner's words (in fold order) and the poses those rollouts ended at."""
    ends = [p for r in fold_results if "task:swapped" in r[2] for p in r[2]["task:swapped"][2]]
    ids = [
        i
        for name, _, te in folds
        for i in te
        if i in partner and "task:swapped" in next(r[2] for r in fold_results if r[0] == name)
    ]
    return ids, ends


def _policy_rows(env, floor, folds, partner, policy_configs, results, test_all) -> tuple[list, dict, dict, dict]:
    """``(rows, per_route, policy_ends, history)`` of the policy configurations (and the oracle with
    ``complete``)."""
    rows, history, per_route, policy_ends = [], {}, {}, {}
    by_config: dict[str, list] = {}
    for r in results:
        by_config.setdefault(r[1], []).append(r)
    for config in list(policy_configs) + ([ORACLE] if "complete" in policy_configs else []):
        source = "complete" if config == ORACLE else config
        if source not in by_config:
            continue
        fold_results = sorted(by_config[source], key=lambda r: [f[0] for f in folds].index(r[0]))
        if fold_results[0][4]:  # learns nothing: expected figures of a random node
            goals = [floor.directions[i].goal_region for i in test_all]
            rows.append({"config": config, **random_destination_criteria(env, goals), "swapped_words_success": None})
            continue
        row = _policy_row(env, floor, folds, partner, config, fold_results, test_all)
        test_set = "oracle" if config == ORACLE else "main"
        policy_ends[config] = dict(zip(test_all, [p.place for r in fold_results for p in r[2][test_set][2]]))
        sw_ids, sw_ends = _swapped_ends(folds, partner, fold_results)
        if config != ORACLE and sw_ends:  # the swapped-words rollouts' ends, for a rescorer's two halves
            policy_ends["swapped:" + config] = dict(zip(sw_ids, [p.place for p in sw_ends]))
        ok = [o for r in fold_results for o in r[2][test_set][0]]
        err = [e for r in fold_results for e in r[2][test_set][1]]
        per_route[config] = route_breakdown(floor, test_all, ok, err)
        if config != ORACLE:
            history[config] = {r[0]: r[3] for r in fold_results} if len(folds) > 1 else fold_results[0][3]
        rows.append(row)
    return rows, per_route, policy_ends, history


def _followers(floor, indices, test_all) -> dict | None:
    """The human followers' ceiling over all directions and the test ones (None without a follower check)."""
    ceiling = follower_ceiling(floor)
    if not ceiling:
        return None

    def share(ids):
        ids = [i for i in ids if i in ceiling]
        return {
            "success": round(100.0 * sum(ceiling[i] for i in ids) / len(ids), 2) if ids else 0.0,
            "reached": int(sum(ceiling[i] for i in ids)),
            "n": len(ids),
        }

    followers = {"all": share(indices), "test": share(test_all)}
    judged = [i for i in test_all if i in ceiling]
    followers["test_per_route"] = route_breakdown(floor, judged, [ceiling[i] for i in judged])
    return followers


def _split(data: PreparedFloor, protocol: StataProtocol, folds: Sequence[Fold]) -> dict:
    """The result's ``split``: the start split's threshold and sides, or each fold's route and sizes."""
    if protocol.per_route:
        return {"folds": [{"route": name, "train": len(tr), "test": len(te)} for name, tr, te in folds]}
    dirs = data.floor.directions
    train_idx, test_idx, threshold = data.split
    return {
        "threshold_x_m": round(threshold, 3),
        "train": len(train_idx),
        "test": len(test_idx),
        "train_starts": sorted({dirs[i].start_region for i in train_idx}),
        "test_starts": sorted({dirs[i].start_region for i in test_idx}),
    }


def _described(data, protocol, folds, rounds, seed, splits, split_rounds, max_steps) -> str:
    """The result's ``protocol`` text."""
    return (
        f"{protocol.describe(folds, split=data.split)}; policies and the global decoder train on gold SDCs "
        f"({data.gold}), expert sub-goals: {data.cuts}; test start heading unknown (policies: "
        "each heading towards a neighbour of the start node tried, lowest decision cost kept; "
        "the global decoder decodes it); success = final node within 5 m of the goal region "
        "(distance 0 inside); success_centroid = within 5 m of its centroid; inside_region = "
        "inside its polygon; error = metres to the region; swapped_words_success = success "
        "against the original goal when decoded with another direction's words from the same "
        f"start; DAgger rounds = {rounds}, seed = {seed}, decision limit {max_steps}"
        + (
            f"; random splits: {splits} splits of the same sizes, complete policy, {split_rounds} DAgger rounds"
            if not protocol.per_route
            else ""
        )
    )


def _prediction_lines(floor, test_all, global_result, policy_ends, partner: dict) -> list:
    """One line per test direction: every row's end node (``swapped:ROW``: the end of the rollout with the
    ``partner``'s words), the partner and its goal, and the decoders' segments."""
    lines = {p["id"]: p for p in (global_result or {}).pop("predictions", [])}
    for i in test_all:
        line = lines.setdefault(
            i, {"id": i, "route": route_name(floor.directions[i]), "subject": floor.directions[i].subject}
        )
        line["goal"] = floor.directions[i].goal_region
        line.setdefault("partner", partner.get(i))
        line.setdefault("partner_goal", floor.directions[partner[i]].goal_region if i in partner else None)
        for config, by in policy_ends.items():
            line[config] = by.get(i)
    return [lines[i] for i in test_all]


def _run_tasks(tasks: list, data, global_params: dict, *, decoder_rows: bool, folds, jobs: int, progress: bool):
    """Run the policy tasks (with the start split's decoder rows beside them, as one more task) and then, over
    several folds, the decoder rows; ``(policy results, decoder rows' result or None)``."""
    beside = decoder_rows and len(folds) == 1 and bool(tasks)
    if beside:  # one fold (the start split): its decoder rows run as one more task beside the policies
        tasks = tasks + [(-1, delayed(_global_task)(data, **global_params))]
    # longest first (the complete policy follows three more test sets than the others; random-destination trains
    # nothing), so that no worker idles while the last long task runs; the order changes no result
    tasks = sorted(tasks, key=lambda t: t[0])
    results = run_parallel(
        [t for _, t in tasks],
        jobs=jobs,
        progress=progress,
        name="policy eval: config",
        describe=lambda r: f"{r[0]}: {r[1]}",
    )
    global_result = next((r[2] for r in results if r[0] == _GLOBAL), None)
    results = [r for r in results if r[0] != _GLOBAL]
    if decoder_rows and not beside:  # several folds: they run in parallel, after the policies
        global_result = evaluate_global(data, jobs=jobs, progress=progress, **global_params)
    return results, global_result


def _follow_policies(data, folds, configs, global_params: dict, params: dict, *, jobs: int, progress: bool):
    """Train and follow every (fold, policy configuration), with the decoder rows beside or after them:
    ``(policy results, decoder rows' result or None, the expert alone's reach)``."""
    env = data.env
    policy_configs = [c for c in configs if c not in DECODER_ROWS]
    trains_policy = any(c != "random-destination" for c in policy_configs)  # the expert and the planner are theirs
    units = (lambda n: ()) if data.cuts == "decoder" else (lambda n: tuple([0] * n))
    trained = global_params["trained"]
    fold_train = _fold_training(data, folds, trained)
    expert = _expert_alone(env, folds, fold_train, params, jobs, progress) if trains_policy else {}
    fold_envs = {name: {env.name: env} for name, _, _ in folds}
    if data.cuts == "decoder" and trains_policy:  # the policy's decoder features: the fold's decoder planning
        fold_envs = _planned_environments(data, folds, trained)
    fold_sdcs, partner = global_params["fold_sdcs"], global_params["partner"]
    tasks = _policy_tasks(data, folds, fold_sdcs, partner, fold_train, fold_envs, policy_configs, units, params)
    decoder_rows = any(c in DECODER_ROWS for c in configs)
    results, global_result = _run_tasks(
        tasks, data, global_params, decoder_rows=decoder_rows, folds=folds, jobs=jobs, progress=progress
    )
    return results, global_result, expert


def _merge_decoder_rows(rows: list, per_route: dict, global_result: dict | None, configs) -> None:
    """Add the decoder rows (and random-destination, when asked for and not a policy row already) to ``rows``,
    their figures per route to ``per_route``."""
    if global_result is None:
        return
    for row in global_result.pop("rows"):
        if row["config"] in DECODER_ROWS:
            per_route[row["config"]] = row.pop("per_route")
            rows.append(row)
        elif not any(r["config"] == row["config"] for r in rows) and row["config"] in configs:
            rows.append(row)


def _result(data_dir, data, protocol, folds, described: str, rows, per_route, history, test_all) -> dict:
    """The result's rows with what they were measured on: the protocol, split, follower ceiling, corpus profile and
    the paper's figures."""
    env, floor = data.env, data.floor
    return {
        "env": "stata",
        "floor": env.name,
        "data": str(data_dir),
        "protocol_name": protocol.value,
        "protocol": described,
        "split": _split(data, protocol, folds),
        "rows": rows,
        "followers": _followers(floor, data.indices, test_all),
        "per_route": per_route,
        "corpus": corpus_profile(
            env, [data.train[i] for i in data.indices], routes=[route_name(floor.directions[i]) for i in data.indices]
        ),
        "paper_corpus": dict(PAPER_CORPUS),
        "paper_table1": {k: {"success": v[0], "mean_error_m": v[1]} for k, v in PAPER_TABLE1.items()},
        "history": history,
    }


def evaluate_stata(
    data_dir,
    *,
    rounds: int = 25,
    configs: Sequence[str] | None = None,
    jobs: int = 1,
    seed: int = 0,
    splits: int = 150,
    split_rounds: int | None = None,
    progress: bool = True,
    prepared: PreparedFloor | None = None,
    cuts: str = "goal",
    protocol: StataProtocol = StataProtocol.START_SPLIT,
    decoder_params: dict | None = None,
    predictions: bool = False,
    **trainer_params,
) -> dict:
    """The ``policy eval --env stata`` JSON: Table I's rows and the global decoder's
    (:mod:`routekit.follow.stata.decoder_evaluation`) under one protocol (a :class:`StataProtocol`, or its value),
    every criterion side by side with the swapped-words control, the follower ceiling, and (start split,
    ``splits > 0``) :func:`~routekit.follow.stata.random_splits.random_splits` with ``split_rounds`` DAgger rounds
    (default ``rounds``).

    ``configs`` defaults to :func:`default_configs` (any row of :data:`STATA_CONFIGS` may be asked for under any
    protocol: per route, each trains once per route). Before any work, an unknown protocol, configuration, expert
    (``cuts``), DAgger ``learner`` or decoder parameter raises a one-line ParameterError.
    """
    protocol = StataProtocol(protocol)
    configs = tuple(configs) if configs is not None else default_configs(protocol)
    trainer_params = {**STATA_POLICY_DEFAULTS, **trainer_params}
    check_configs(configs, learner=trainer_params["learner"], cuts=cuts, decoder_params=decoder_params)
    started = time.perf_counter()
    data = prepared or stata_folds(data_dir, jobs=jobs, progress=progress, cuts=cuts)
    env, floor = data.env, data.floor
    folds = data.folds(protocol)
    partner = swapped_pairs(floor, [i for _, _, te in folds for i in te])
    fold_sdcs = fold_test_sdcs(data, protocol, folds, partner, jobs=jobs, progress=progress)
    receding = any(c.startswith("receding-horizon") for c in configs)
    trained = {}  # each fold's decoder: for the decoder rows, and the expert's sub-goals with the decoder's cuts
    if data.cuts == "decoder" or any(c in DECODER_ROWS for c in configs):
        trained = fold_decoders(
            data, folds, jobs=jobs, progress=progress, decoder_params=decoder_params, receding=receding
        )
    global_params = {
        "protocol": protocol,
        "folds": folds,
        "decoder_params": decoder_params,
        "predictions": predictions,
        "fold_sdcs": fold_sdcs,
        "partner": partner,
        "trained": trained,
        "receding": receding,
    }
    params = {"rounds": rounds, "seed": seed, **trainer_params}
    split_params = {"progress": progress, "decoder_params": decoder_params, **trainer_params}
    results, global_result, expert = _follow_policies(
        data, folds, configs, global_params, params, jobs=jobs, progress=progress
    )
    test_all = [i for _, _, te in folds for i in te]
    policy_configs = [c for c in configs if c not in DECODER_ROWS]
    rows, per_route, policy_ends, history = _policy_rows(env, floor, folds, partner, policy_configs, results, test_all)
    _merge_decoder_rows(rows, per_route, global_result, configs)
    split_rounds = split_rounds or rounds
    described = _described(data, protocol, folds, rounds, seed, splits, split_rounds, trainer_params["max_steps"])
    result = _result(data_dir, data, protocol, folds, described, rows, per_route, history, test_all)
    if global_result is not None:
        result["global_decoder"] = global_result
    if predictions:
        result["predictions"] = _prediction_lines(floor, test_all, global_result, policy_ends, partner)
    if expert:
        result["expert_alone"] = expert
    result["seconds"] = {"table1": round(time.perf_counter() - started, 1)}
    if splits and not protocol.per_route:
        t0 = time.perf_counter()
        result["random_splits"] = random_splits(
            data, n=splits, rounds=split_rounds, jobs=jobs, seed=seed, **split_params
        )
        result["seconds"]["random_splits"] = round(time.perf_counter() - t0, 1)
    return result


_GLOBAL = "decoder rows"


def _task_order(config: str) -> int:
    """Dispatch rank of a configuration's task (lower first): the complete policy, which also follows the oracle
    and its own training directions, then the other DAgger rows, then ``supervised`` (one round), then
    ``random-destination`` (no training)."""
    return {"complete": 0, "supervised": 2, "random-destination": 3}.get(config, 1)


def _global_task(data: PreparedFloor, **params):
    """The decoder rows (:func:`routekit.follow.stata.decoder_evaluation.evaluate_global`) as one task of the policy
    batch, on one worker (its folds run in turn), labelled for :func:`evaluate_stata`'s progress line."""
    return _GLOBAL, params["protocol"].value, evaluate_global(data, jobs=1, progress=False, **params)
