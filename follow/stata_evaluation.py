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

**(2) Random splits** (:func:`random_splits`, Fig. 5): ``n`` random splits with the start split's training and test
sizes, each training the complete policy (``rounds`` DAgger rounds, configurable separately, since 150 trainings
must fit the machine) and following its test directions with the predicted SDCs; the splits run in parallel
through :func:`routekit.segment.plumbing.parallel.run_parallel`.

Measures (:class:`~routekit.follow.stata_environment.StataEnvironment`): error = metres from the final node to the
goal region (0 inside); success = error <= 5 m.

**Beside the paper's corpus.** ``corpus`` profiles the floor's directions (:func:`corpus_profile`: gold SDCs per
direction, metres of the shortest roadmap route) next to :data:`PAPER_CORPUS`, and ``per_route`` breaks each
trained row of the start split down by route (:func:`route_breakdown`), since a floor's 150 directions are 10
routes written by 15 subjects and its test split holds only a few of those routes.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import networkx as nx
import numpy as np
from joblib import delayed

from routekit.segment.plumbing.parallel import run_parallel

from .evaluation import CONFIGS, PAPER_TABLE1, fold_config
from .stata_environment import (
    StataEnvironment,
    follower_ceiling,
    route_breakdown,
    route_name,  # noqa: F401
    stata_environment,
    stata_episodes,
)

__all__ = [
    "PAPER_SPLIT",
    "STATA_MAX_SDC_STEPS",
    "gold_annotator",
    "start_split",
    "floor_start_split",
    "predicted_sdcs",
    "follower_ceiling",
    "stata_folds",
    "evaluate_stata",
    "random_splits",
    "within_fractions",
    "ORACLE",
    "STATA_MAX_STEPS",
    "PAPER_CORPUS",
    "corpus_profile",
    "route_breakdown",
]

PAPER_SPLIT = (16, 14)
"""The paper's training and test direction counts (Section IV)."""
ORACLE = "complete+gold-sdcs"
PAPER_CORPUS = {"directions": 30, "sdcs_per_direction_mean": 2.5, "route_m_mean": 28.8}
"""The paper's corpus (Section V): 30 directions, 2.5 SDCs each and 28.8 m travelled on average."""
STATA_MAX_STEPS = 250
"""FOLLOW_DIR's decision limit on these floors (DAgger's default is 40), sized so that the expert finishes: with the
decoder's sub-goals (``cuts="decoder"``) an SDC takes the expert at most 7 decisions on floor 8 (STOP included;
median 5 for the SDC that needs most), directions have up to 27 SDCs, and the per-SDC limit of 8 stays
(:func:`expert_reach` reports how often the expert reaches every sub-goal under these limits)."""


STATA_MAX_SDC_STEPS = 20
"""FOLLOW_DIR's per-SDC decision limit on these floors (8 elsewhere): with the goal expert (``--stata-expert
goal``) the last SDC walks the whole route, which 8 decisions cut short (:func:`expert_reach` reports how often
the expert alone reaches the goal under the limits: on every training direction of floor 8 with 20)."""


def gold_annotator(floor) -> str:
    """The annotator whose SDCs are gold: ``stefie10`` if present, else the first human one by name."""
    humans = [a for a in sorted(floor.annotations) if a != "crf_chunker"]
    if not humans:
        from routekit.segment.plumbing.errors import DataDirError

        raise DataDirError("no human annotations (annotations/<annotator>/subject_row_KK.xml)", path=floor.path)
    return "stefie10" if "stefie10" in humans else humans[0]


def start_split(
    start_x: Sequence[float], *, ratio: tuple[int, int] = PAPER_SPLIT
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(train indices, test indices, threshold)``: directions starting left of the threshold train.

    The threshold is the midpoint of a gap between consecutive distinct start x values; the one whose training
    share is nearest ``ratio[0] / sum(ratio)`` wins (the smaller threshold on ties).

    Examples
    --------
    >>> tr, te, t = start_split([0, 0, 1, 1, 2, 2, 3, 3, 3, 3])
    >>> len(tr), len(te), t
    (6, 4, 2.5)
    """
    x = np.asarray(start_x, dtype=float)
    values = np.unique(x)
    if len(values) < 2:
        from routekit.segment.plumbing.errors import ParameterError

        raise ParameterError("the start split needs directions from at least two start x positions")
    target = ratio[0] / sum(ratio)
    cuts = (values[:-1] + values[1:]) / 2
    shares = np.array([(x < c).mean() for c in cuts])
    best = int(np.argmin(np.abs(shares - target) + 1e-12 * np.arange(len(cuts))))
    t = float(cuts[best])
    return np.flatnonzero(x < t), np.flatnonzero(x >= t), t


def floor_start_split(env, floor, indices: Sequence[int]) -> tuple[list[int], list[int], float]:
    """:func:`start_split` of a floor's directions ``indices`` by their start regions' centroid x: ``(training
    direction indices, test direction indices, threshold)``."""
    tr, te, t = start_split([env.floor.regions[floor.directions[i].start_region].centroid[0] for i in indices])
    return [indices[k] for k in tr], [indices[k] for k in te], t


def predicted_sdcs(
    floor, *, gold: str | None = None, folds: int = 5, jobs: int = 1, factory=None, progress: bool = True
) -> dict[int, list]:
    """Each direction's SDCs from a tagger trained on other subjects' gold annotations (module docstring)."""
    from routekit.segment.sdc_tagger import SdcTagger, cross_validate_sdcs

    gold = gold or gold_annotator(floor)
    idx = floor.annotated_by(gold)
    tokens = [list(floor.directions[i].tokens) for i in idx]
    subjects = [floor.directions[i].subject for i in idx]
    n_subjects = len(set(subjects))
    out = cross_validate_sdcs(
        tokens,
        [floor.annotations[gold][i] for i in idx],
        subjects,
        folds=min(folds, n_subjects),
        jobs=jobs,
        factory=factory or SdcTagger,
        progress=progress,
    )
    return dict(zip(idx, out))


def within_fractions(errors: Sequence[float], radii=(10.0, 15.0)) -> dict:
    """Shares of directions ending within each radius (metres) of the goal region."""
    e = np.asarray(errors, dtype=float)
    return {f"within_{r:g}m": round(100.0 * float((e <= r).mean()), 2) if len(e) else 0.0 for r in radii}


def stata_folds(
    data_dir,
    *,
    jobs: int = 1,
    sdc_folds: int = 5,
    tagger_factory=None,
    progress: bool = True,
    env_params: dict | None = None,
    cuts: str = "goal",
) -> dict:
    """Everything the protocols need: environment, floor, start split, and the episodes of every direction
    (``train``: gold SDCs with expert sub-goals; ``main``: predicted SDCs; ``oracle``: gold SDCs; the test ones
    flagged heading-unknown)."""
    from routekit.segment.stata import load_stata_floor

    floor = load_stata_floor(data_dir)  # first: a map-only floor is refused before its environment is built
    env = stata_environment(data_dir, **(env_params or {}))
    gold = gold_annotator(floor)
    gold_sdcs = floor.annotations[gold]
    predicted = predicted_sdcs(floor, gold=gold, folds=sdc_folds, jobs=jobs, factory=tagger_factory, progress=progress)
    idx = sorted(set(gold_sdcs) & set(predicted))
    start_x = [env.floor.regions[floor.directions[i].start_region].centroid[0] for i in idx]
    return {
        "env": env,
        "floor": floor,
        "gold": gold,
        "indices": idx,
        "start_x": start_x,
        "split": floor_start_split(env, floor, idx),
        "cuts": cuts,
        # with the decoder's cuts the training episodes are built per fold (decoder_episodes); these, with
        # the goal as the only sub-goal, give the corpus profile's route lengths
        "train": dict(
            zip(idx, stata_episodes(env, floor, gold_sdcs, indices=idx, cuts="goal" if cuts == "decoder" else cuts))
        ),
        "main": dict(
            zip(idx, stata_episodes(env, floor, predicted, indices=idx, expert=False, heading_unknown=True, cuts=cuts))
        ),
        "oracle": dict(
            zip(idx, stata_episodes(env, floor, gold_sdcs, indices=idx, expert=False, heading_unknown=True, cuts=cuts))
        ),
    }


def corpus_profile(env: StataEnvironment, episodes, *, routes: Sequence[str] | None = None) -> dict:
    """How long a floor's directions are, to set beside :data:`PAPER_CORPUS`: SDCs per direction (of the given
    episodes, e.g. the gold ones) and metres of the shortest roadmap route from the start node to the expert's
    goal node (episodes without sub-goals are left out of the route figures). With ``routes`` (each episode's
    route name) the profile also has ``route_m_by_route``, each route's length (its directions share their start
    and goal nodes, so the first one's is taken).

    The paper gives the distance its directions travel; no path is recorded here, so the shortest route is the
    nearest comparable figure (a lower bound on what a follower travels)."""

    def stats(x):
        x = np.asarray(x, dtype=float)
        if not len(x):
            return {"mean": 0.0, "median": 0.0, "min": 0.0, "max": 0.0}
        return {
            "mean": round(float(x.mean()), 2),
            "median": round(float(np.median(x)), 2),
            "min": round(float(x.min()), 2),
            "max": round(float(x.max()), 2),
        }

    episodes = list(episodes)
    metres = [
        nx.shortest_path_length(env.graph, e.start.place, e.subgoals[-1].place, weight="length") if e.subgoals else None
        for e in episodes
    ]
    out = {
        "directions": len(episodes),
        "sdcs_per_direction": stats([len(e.sdcs) for e in episodes]),
        "route_m": stats([m for m in metres if m is not None]),
    }
    if routes is not None:
        if len(routes) != len(episodes):
            raise ValueError(f"{len(episodes)} episodes but {len(routes)} route names")
        by: dict[str, float] = {}
        for r, m in zip(routes, metres):
            if m is not None:
                by.setdefault(r, round(float(m), 2))
        out["route_m_by_route"] = dict(sorted(by.items()))
    return out


def _swapped_episodes(episodes: dict, partner: dict, sdcs_of, units=lambda n: tuple([0] * n)) -> list:
    """Each test episode with its partner direction's SDCs (start and goal kept): the swapped-words control."""
    from dataclasses import replace

    return [
        replace(episodes[i], sdcs=tuple(sdcs_of(partner[i])), units=units(len(sdcs_of(partner[i])))) for i in partner
    ]


def expert_reach(env, episodes, *, name: str = "", max_steps: int = STATA_MAX_STEPS, max_sdc_steps: int = 8) -> dict:
    """How often the expert, rolled out alone under the policy's decision limits, reaches every sub-goal of a
    direction (STOPs at each SDC's sub-goal place, one STOP per SDC) and the goal (within the success radius).
    ``episodes`` need sub-goals; the percentages are over them."""
    from .features import FeatureSpace
    from .rollout import follow_dir

    bare = FeatureSpace()
    every = goal = 0
    decisions = []
    for ep in episodes:
        trace = follow_dir(
            env,
            ep,
            bare,
            lambda B, active, actions, expert: expert,
            label=True,
            max_steps=max_steps,
            max_sdc_steps=max_sdc_steps,
        )
        stops = [s for s in trace.steps if s.action.is_stop]
        every += len(stops) == len(ep.sdcs) and all(s.action.end.place == ep.subgoals[s.sdc].place for s in stops)
        goal += env.success(ep, trace.end)
        decisions.append(len(trace.steps))
    n = max(len(episodes), 1)
    return {
        "fold": name,
        "n": len(episodes),
        "subgoals": round(100.0 * every / n, 2),
        "goal": round(100.0 * goal / n, 2),
        "decisions_max": int(max(decisions, default=0)),
    }


def _pooled_reach(per_fold: list) -> dict:
    n = sum(r["n"] for r in per_fold)
    return {
        "n": n,
        "subgoals": round(sum(r["subgoals"] * r["n"] for r in per_fold) / max(n, 1), 2),
        "goal": round(sum(r["goal"] * r["n"] for r in per_fold) / max(n, 1), 2),
        "decisions_max": max((r["decisions_max"] for r in per_fold), default=0),
    }


def fold_decoders(
    data: dict,
    folds,
    *,
    jobs: int = 1,
    progress: bool = True,
    decoder_params: dict | None = None,
    receding: bool = False,
) -> dict:
    """``{fold: (decoder, chosen passes, inner figures)}``: each fold's global decoder trained on its training
    directions alone (:func:`routekit.follow.stata_global.train_decoder`), in parallel."""
    gold = data["floor"].annotations[data["gold"]]
    tasks = [
        delayed(_fold_decoder)(name, data["env"], data["floor"], gold, tr, decoder_params, receding)
        for name, tr, _ in folds
    ]
    return dict(
        run_parallel(tasks, jobs=jobs, progress=progress, name="global decoder training: fold", describe=lambda r: r[0])
    )


def _fold_decoder(name, env, floor, gold, train, decoder_params, receding=False):
    from .stata_global import space_of, train_decoder

    return name, train_decoder(space_of(env), floor, gold, train, decoder_params, receding=receding)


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
    prepared=None,
    cuts: str = "goal",
    protocol: str = "start-split",
    decoder_params: dict | None = None,
    predictions: bool = False,
    **trainer_params,
) -> dict:
    """The ``policy eval --env stata`` JSON: Table I's rows and the global decoder's
    (:mod:`routekit.follow.stata_global`) under one protocol (``start-split``, ``leave-one-route-out`` or ``unseen-regions``), every
    criterion side by side with the swapped-words control, the follower ceiling, and (start split, ``splits >
    0``) :func:`random_splits` with ``split_rounds`` DAgger rounds (default ``rounds``).

    ``configs`` defaults to Table I's seven and ``global-decoder`` on the start split, and to ``global-decoder``
    and ``random-destination`` on leave-one-route-out (any Table I row may be asked for there too: each trains
    once per route)."""
    from dataclasses import replace

    from .stata_global import (
        DECODER_ROWS,
        PROTOCOLS,
        evaluate_global,
        fold_predictions,
        protocol_folds,
        random_destination_criteria,
        score_ends,
        swapped_pairs,
    )

    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r} (expected one of {', '.join(PROTOCOLS)})")
    if configs is None:
        configs = (
            tuple(CONFIGS) + ("global-decoder", "receding-horizon")
            if protocol == "start-split"
            else ("complete", "supervised", "global-decoder", "receding-horizon", "random-destination")
        )
    started = time.perf_counter()
    trainer_params.setdefault("max_steps", STATA_MAX_STEPS)
    trainer_params.setdefault("max_sdc_steps", STATA_MAX_SDC_STEPS)
    trainer_params.setdefault("learner", "softmax")
    data = prepared or stata_folds(data_dir, jobs=jobs, progress=progress, cuts=cuts)
    cuts = data.get("cuts", cuts)  # prepared data say which expert their training episodes were built for
    env, floor = data["env"], data["floor"]
    envs = {env.name: env}
    gold = floor.annotations[data["gold"]]
    folds = protocol_folds(data, protocol)
    partner = swapped_pairs(floor, [i for _, _, te in folds for i in te])
    if protocol == "start-split":
        fold_sdcs = {folds[0][0]: {i: list(e.sdcs) for i, e in data["main"].items()}}
    else:
        fold_sdcs = fold_predictions(floor, gold, folds, partner, jobs=jobs, progress=progress)
    policy_configs = [c for c in configs if c not in DECODER_ROWS]
    trains_policy = any(c != "random-destination" for c in policy_configs)  # the expert and the planner are theirs
    units = (lambda n: ()) if cuts == "decoder" else (lambda n: tuple([0] * n))
    trained, expert = {}, {}
    if cuts == "decoder" or any(c in DECODER_ROWS for c in configs):
        trained = fold_decoders(
            data,
            folds,
            jobs=jobs,
            progress=progress,
            decoder_params=decoder_params,
            receding=any(c.startswith("receding-horizon") for c in configs),
        )
    fold_train = {}
    for name, tr, _te in folds:
        if cuts == "decoder":
            from .stata_global import decoder_episodes, space_of

            fold_train[name] = decoder_episodes(env, floor, gold, tr, trained[name][0], space_of(env))
        else:
            fold_train[name] = [data["train"][i] for i in tr]
    if trains_policy:
        rollout = {"max_steps": trainer_params["max_steps"], "max_sdc_steps": trainer_params["max_sdc_steps"]}
        reach = run_parallel(
            [delayed(expert_reach)(env, fold_train[name], name=name, **rollout) for name, _, _ in folds],
            jobs=jobs,
            progress=progress,
            name="expert alone: fold",
            describe=lambda r: f"{r['fold']}: {r['subgoals']:.1f} % of sub-goals",
        )
        expert = {"per_fold": reach, **_pooled_reach(reach)}
    fold_envs = {name: envs for name, _, _ in folds}
    if cuts == "decoder" and trains_policy:  # the policy's decoder features: the fold's decoder planning
        from .stata_global import space_of
        from .stata_receding import DecoderPlanner, learned_unknown_cost, with_planner

        space = space_of(env)
        for name, tr, _ in folds:
            decoder, _, inner = trained[name]
            cost = (
                inner["unknown_cost"]["cost"]
                if "unknown_cost" in inner
                else learned_unknown_cost(decoder, space, floor, gold, tr)
            )
            fold_envs[name] = {env.name: with_planner(env, DecoderPlanner(space, decoder, cost))}
    tasks = []
    for name, _tr, te in folds:
        sdcs = fold_sdcs[name]
        main = {i: replace(data["main"][i], sdcs=tuple(sdcs[i]), units=units(len(sdcs[i]))) for i in te}
        tests = {"main": [main[i] for i in te], "oracle": [data["oracle"][i] for i in te], "self": fold_train[name]}
        swapped = _swapped_episodes(main, {i: partner[i] for i in te if i in partner}, lambda j: sdcs[j], units)
        if swapped:
            tests["task:swapped"] = swapped
        tasks += [
            (
                _task_order(c),
                delayed(fold_config)(
                    name,
                    c,
                    fold_envs[name],
                    fold_train[name],
                    tests,
                    {"rounds": rounds, "seed": seed, **trainer_params},
                    True,
                ),
            )
            for c in policy_configs
        ]
    decoder_rows = any(c in DECODER_ROWS for c in configs)
    global_params = {
        "protocol": protocol,
        "decoder_params": decoder_params,
        "predictions": predictions,
        "fold_sdcs": fold_sdcs,
        "partner": partner,
        "trained": trained,
        "receding": any(c.startswith("receding-horizon") for c in configs),
    }
    beside = decoder_rows and len(folds) == 1 and bool(tasks)
    if beside:  # one fold (the start split): its decoder rows run as one more task beside the policies
        tasks.append((-1, delayed(_global_task)(data, **global_params)))
    # longest first (the complete policy follows three more test sets than the others; random-destination trains
    # nothing), so that no worker idles while the last long task runs; the order changes no result
    tasks.sort(key=lambda t: t[0])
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
    test_all = [i for _, _, te in folds for i in te]
    goals = [floor.directions[i].goal_region for i in test_all]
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
            row = {"config": config, **random_destination_criteria(env, goals), "swapped_words_success": None}
            rows.append(row)
            continue
        test_set = "oracle" if config == ORACLE else "main"
        ends = [p for r in fold_results for p in r[2][test_set][2]]
        row = {"config": config, **score_ends(env, goals, [p.place for p in ends])}
        policy_ends[config] = dict(zip(test_all, [p.place for p in ends]))
        sw_ok = [ok for r in fold_results if "task:swapped" in r[2] for ok in r[2]["task:swapped"][0]]
        row["swapped_words_success"] = round(100.0 * float(np.mean(sw_ok)), 2) if config != ORACLE and sw_ok else None
        # the same rollouts against the partner direction's goal: where the swapped words lead
        sw_ends = [p for r in fold_results if "task:swapped" in r[2] for p in r[2]["task:swapped"][2]]
        sw_ids = [
            i
            for name, _, te in folds
            for i in te
            if i in partner and "task:swapped" in next(r[2] for r in fold_results if r[0] == name)
        ]
        if config != ORACLE and sw_ends:
            hits = [
                env.region_distance(floor.directions[partner[i]].goal_region, p.place) <= env.success_radius
                for i, p in zip(sw_ids, sw_ends)
            ]
            row["swapped_words_partner_goal"] = round(100.0 * float(np.mean(hits)), 2)
        ok = [o for r in fold_results for o in r[2][test_set][0]]
        err = [e for r in fold_results for e in r[2][test_set][1]]
        per_route[config] = route_breakdown(floor, test_all, ok, err)
        own = [o for r in fold_results if "self" in r[2] for o in r[2]["self"][0]]
        if own and config != ORACLE:
            row["own_training_success"] = round(100.0 * float(np.mean(own)), 2)
        if config != ORACLE:
            history[config] = {r[0]: r[3] for r in fold_results} if len(folds) > 1 else fold_results[0][3]
        rows.append(row)
    if global_result is not None:
        for row in global_result.pop("rows"):
            if row["config"] in DECODER_ROWS:
                per_route[row["config"]] = row.pop("per_route")
                rows.append(row)
            elif not any(r["config"] == row["config"] for r in rows) and row["config"] in configs:
                rows.append(row)
    ceiling = follower_ceiling(floor)
    followers = None
    if ceiling:

        def share(ids):
            ids = [i for i in ids if i in ceiling]
            return {
                "success": round(100.0 * sum(ceiling[i] for i in ids) / len(ids), 2) if ids else 0.0,
                "reached": int(sum(ceiling[i] for i in ids)),
                "n": len(ids),
            }

        followers = {"all": share(data["indices"]), "test": share(test_all)}
        judged = [i for i in test_all if i in ceiling]
        followers["test_per_route"] = route_breakdown(floor, judged, [ceiling[i] for i in judged])
    split_rounds = split_rounds or rounds
    if protocol == "start-split":
        train_idx, test_idx, threshold = data["split"]
        split = {
            "threshold_x_m": round(threshold, 3),
            "train": len(train_idx),
            "test": len(test_idx),
            "train_starts": sorted({floor.directions[i].start_region for i in train_idx}),
            "test_starts": sorted({floor.directions[i].start_region for i in test_idx}),
        }
        described = (
            f"start split: directions whose start region's centroid has x < {threshold:.2f} m train "
            f"({len(train_idx)} directions), the rest test ({len(test_idx)}), the training share "
            "nearest the paper's 16:14; test SDCs from an SDC tagger cross-validated by subject"
        )
    else:
        split = {"folds": [{"route": name, "train": len(tr), "test": len(te)} for name, tr, te in folds]}
        described = (
            f"leave-one-route-out: each of the {len(folds)} routes in turn tests and the other routes' directions train"
            if protocol == "leave-one-route-out"
            else f"unseen-regions: each of the {len(folds)} routes in turn tests and only the routes sharing "
            "neither its start nor its goal region train"
        )
        described += (
            "; test SDCs from an SDC tagger trained per fold on the training directions; figures pooled over the folds"
        )
    result = {
        "env": "stata",
        "floor": env.name,
        "data": str(data_dir),
        "protocol_name": protocol,
        "protocol": f"{described}; policies and the global decoder train on gold SDCs ({data['gold']}), "
        f"expert sub-goals: {data.get('cuts', 'goal')}; test start heading unknown (policies: "
        "each heading towards a neighbour of the start node tried, lowest decision cost kept; "
        "the global decoder decodes it); success = final node within 5 m of the goal region "
        "(distance 0 inside); success_centroid = within 5 m of its centroid; inside_region = "
        "inside its polygon; error = metres to the region; swapped_words_success = success "
        "against the original goal when decoded with another direction's words from the same "
        f"start; DAgger rounds = {rounds}, seed = {seed}, decision limit "
        f"{trainer_params['max_steps']}"
        + (
            f"; random splits: {splits} splits of the same sizes, complete policy, {split_rounds} DAgger rounds"
            if protocol == "start-split"
            else ""
        ),
        "split": split,
        "rows": rows,
        "followers": followers,
        "per_route": per_route,
        "corpus": corpus_profile(
            env,
            [data["train"][i] for i in data["indices"]],
            routes=[route_name(floor.directions[i]) for i in data["indices"]],
        ),
        "paper_corpus": dict(PAPER_CORPUS),
        "paper_table1": {k: {"success": v[0], "mean_error_m": v[1]} for k, v in PAPER_TABLE1.items()},
        "history": history,
    }
    if global_result is not None:
        result["global_decoder"] = global_result
    if predictions:  # one line per test direction: every row's end node, and the decoders' segments
        lines = {p["id"]: p for p in (global_result or {}).pop("predictions", [])}
        for i in test_all:
            line = lines.setdefault(
                i, {"id": i, "route": route_name(floor.directions[i]), "subject": floor.directions[i].subject}
            )
            line["goal"] = floor.directions[i].goal_region
            for config, by in policy_ends.items():
                line[config] = by.get(i)
        result["predictions"] = [lines[i] for i in test_all]
    if expert:
        result["expert_alone"] = expert
    result["seconds"] = {"table1": round(time.perf_counter() - started, 1)}
    if splits and protocol == "start-split":
        t0 = time.perf_counter()
        result["random_splits"] = random_splits(
            data,
            n=splits,
            rounds=split_rounds,
            jobs=jobs,
            seed=seed,
            progress=progress,
            decoder_params=decoder_params,
            **trainer_params,
        )
        result["seconds"]["random_splits"] = round(time.perf_counter() - t0, 1)
    return result


_GLOBAL = "decoder rows"


def _task_order(config: str) -> int:
    """Dispatch rank of a configuration's task (lower first): the complete policy, which also follows the oracle
    and its own training directions, then the other DAgger rows, then ``supervised`` (one round), then
    ``random-destination`` (no training)."""
    return {"complete": 0, "supervised": 2, "random-destination": 3}.get(config, 1)


def _global_task(data: dict, **params):
    """The decoder rows (:func:`routekit.follow.stata_global.evaluate_global`) as one task of the policy batch,
    on one worker (its folds run in turn), labelled for :func:`evaluate_stata`'s progress line."""
    from .stata_global import evaluate_global

    return _GLOBAL, params["protocol"], evaluate_global(data, jobs=1, progress=False, **params)


def _one_split(k: int, envs, train, test, trainer_params, demonstrations=None, decoder=None) -> dict:
    """One random split: train the complete policy (with the decoder's sub-goals when ``decoder`` is
    ``(floor, gold, training indices, decoder params)``: a decoder trained on the split's training directions, as
    Table I's rows train) and follow the split's test directions."""
    from .dagger import DaggerTrainer
    from .evaluation import follow_all, score_rollouts

    if decoder is not None:
        from .stata_global import decoder_episodes, space_of, train_decoder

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
    data: dict,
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
    sub-goals (``data["cuts"] == "decoder"``) a decoder is trained on the split's training directions first, its
    passes chosen inside the split."""
    from dataclasses import replace

    from .dagger import DaggerTrainer, expert_demonstrations

    trainer_params.setdefault("max_steps", STATA_MAX_STEPS)
    trainer_params.setdefault("max_sdc_steps", STATA_MAX_SDC_STEPS)
    trainer_params.setdefault("learner", "softmax")
    env = data["env"]
    envs = {env.name: env}
    idx = list(data["indices"])
    n_train = len(data["split"][0])
    params = {"rounds": rounds, "seed": seed, **trainer_params}
    by_decoder = data.get("cuts") == "decoder"
    demonstrations = None
    if not by_decoder:
        # the expert's passes (canonical paths) once per direction, not once per split's training
        demonstrations = expert_demonstrations(
            envs, [data["train"][i] for i in idx], **DaggerTrainer(config="complete", **params)._rollout_params()
        )
    gold = data["floor"].annotations[data["gold"]]
    tasks = []
    for k in range(n):
        order = np.random.default_rng([seed, k]).permutation(len(idx))
        tr = [idx[j] for j in order[:n_train]]
        train = [data["train"][i] for i in tr]
        test = [data["main"][idx[j]] for j in order[n_train:]]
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
                (data["floor"], gold, tr, decoder_params) if by_decoder else None,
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
        "expert": "decoder" if by_decoder else data.get("cuts", "goal"),
        "success_mean": round(float(s.mean()), 2),
        "success_std": round(float(s.std()), 2),
        "mean_error_mean": round(float(e.mean()), 2),
        "mean_error_std": round(float(e.std()), 2),
        "per_split": per,
    }
