"""The global decoder's rows on a Stata-style floor: the start split and leave-one-route-out, every criterion side by
side, and the swapped-words control.

**Rows.** ``global-decoder`` decodes each test direction's tagger SDCs over the full, known map
(:class:`routekit.follow.stata_decoder.GlobalDecoder`); ``global-decoder+gold-sdcs`` decodes its gold SDCs with the
same weights. Both learn from the training directions' gold SDCs only.

**Protocols** (:func:`protocol_folds`):

- ``start-split``: the imitation-learning paper's split (:func:`routekit.follow.stata_evaluation.start_split`); test
  SDCs come from the tagger cross-validated by subject that Table I's rows read;
- ``leave-one-route-out``: each of the floor's routes (start region -> goal region) in turn is the test set and the
  directions of every other route train; the SDC tagger is trained per fold on the training directions alone, so
  nothing fitted -- tagger, lexicon, weights -- sees a held-out route's words. Figures pool the test directions of
  all folds.
- ``unseen-regions``: the transfer proxy, a floor the decoder has not seen as nearly as one floor allows. Each route
  in turn is the test set, as in leave-one-route-out, and only the routes that share *neither* of its regions train
  (every other route that starts or ends where it does is held out with it), so no training direction begins or
  ends in the test route's start or goal area, or describes the way into them from there. The tagger is trained per
  fold on the training directions, as in leave-one-route-out.

**Criteria** (:func:`criteria`), all from the final place's position: ``success`` within 5 m of the goal region's
polygon (distance 0 inside; the imitation-learning paper's radius, the project's Table I criterion),
``success_centroid`` within 5 m of the polygon's centroid, ``inside_region`` the final place inside the polygon
(the original code's criterion), ``within_10m`` and ``within_15m`` of the polygon (Kollar et al. 2010's curve),
and ``mean_error_m``.

**Swapped-words control** (:func:`swapped_pairs`): each test direction whose start region begins more than one
route is decoded from its own start with the words of another direction that leaves from the same start region for
a different goal (the same subject's where there is one), and scored against the *original* goal
(``swapped_words_success``): a follower that grounds the words falls to the random-destination level on it
(``random-destination``: the expectation over a uniformly random roadmap node, under each criterion). The same
decodes scored against the *partner's* goal (``swapped_words_partner_goal``) are the positive half: a follower that
goes where the words lead reaches the partner's goal about as often as it reaches its own with its own words.
Directions from a start region with a single route have no partner (since issue 33; before, the nearest other start
region's direction stood in, which does not share the start).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from joblib import delayed
from shapely.geometry import Point

from routekit.segment.plumbing.parallel import run_parallel

from .stata_decoder import goal_alignment  # noqa: F401  (re-exported: the expert's alignment)
from .stata_environment import route_name

__all__ = [
    "goal_alignment",
    "decoder_episodes",
    "DECODER_ROWS",
    "PROTOCOLS",
    "CRITERIA",
    "criteria",
    "score_ends",
    "random_destination_criteria",
    "swapped_pairs",
    "protocol_folds",
    "decoder_fold",
    "evaluate_global",
    "fold_tagger",
    "fold_predictions",
    "select_epochs",
    "train_decoder",
    "space_of",
    "decoder_places",
    "EPOCH_CANDIDATES",
    "L2_CANDIDATES",
    "MAX_MOVE",
]

DECODER_ROWS = (
    "global-decoder",
    "global-decoder+gold-sdcs",
    "global-decoder+prior",
    "receding-horizon",
    "receding-horizon+gold-sdcs",
)
"""The decoder's rows: over the known map with tagger SDCs, gold SDCs, and the prior weights (nothing learned but
the vocabulary; tagger SDCs), and receding-horizon in the unknown map (:mod:`routekit.follow.stata_receding`) with
tagger and gold SDCs."""
SWAPPED_ROWS = ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior", "receding-horizon")
"""The decoder rows that also follow the swapped-words control (the gold-SDC row with the partner's gold SDCs)."""
PROTOCOLS = ("start-split", "leave-one-route-out", "unseen-regions")
CRITERIA = ("success", "success_centroid", "inside_region", "within_10m", "within_15m")
KOLLAR_2010_WITHIN_15M = 60.0
"""Kollar, Tellex, Roy & Roy (HRI 2010): about 60 % of the Stata directions followed to within 15 m of the
destination with the complete semantic map (the corpus notes; their own split and criterion, not this project's)."""


def criteria(env, goal: str, node: str) -> dict:
    """Every criterion for a final node (module docstring): booleans, and ``error`` in metres to the polygon."""
    x, y = (float(v) for v in env.position(node))
    shape = env.floor.regions[goal].shape
    err = float(shape.distance(Point(x, y)))
    c = shape.centroid
    radius = env.success_radius
    return {
        "success": err <= radius,
        "success_centroid": float(np.hypot(x - c.x, y - c.y)) <= radius,
        "inside_region": bool(shape.covers(Point(x, y))),
        "within_10m": err <= 10.0,
        "within_15m": err <= 15.0,
        "error": err,
    }


def score_ends(env, goals: Sequence[str], nodes: Sequence[str]) -> dict:
    """Shares (%) of the criteria and the mean error over directions with goal regions ``goals`` ending at
    ``nodes``."""
    per = [criteria(env, g, n) for g, n in zip(goals, nodes)]
    out = {k: round(100.0 * float(np.mean([p[k] for p in per])), 2) if per else 0.0 for k in CRITERIA}
    out["mean_error_m"] = round(float(np.mean([p["error"] for p in per])), 2) if per else 0.0
    out["n"] = len(per)
    return out


def random_destination_criteria(env, goals: Sequence[str]) -> dict:
    """The expected :func:`score_ends` of a uniformly random roadmap node as the end of every direction."""
    cache: dict[str, dict] = {}
    acc = {k: [] for k in CRITERIA + ("error",)}
    for g in goals:
        if g not in cache:
            per = [criteria(env, g, n) for n in env.nodes]
            cache[g] = {k: float(np.mean([p[k] for p in per])) for k in CRITERIA + ("error",)}
        for k in acc:
            acc[k].append(cache[g][k])
    out = {k: round(100.0 * float(np.mean(acc[k])), 2) if goals else 0.0 for k in CRITERIA}
    out["mean_error_m"] = round(float(np.mean(acc["error"])), 2) if goals else 0.0
    out["n"] = len(goals)
    return out


def swapped_pairs(floor, indices: Sequence[int]) -> dict[int, int]:
    """``{test direction: the direction whose words it is decoded with}``: another direction that leaves from the
    same start region for a different goal, the same subject's where there is one (module docstring). A direction
    whose start region has a single route has no partner."""
    dirs = floor.directions
    out = {}
    for i in indices:
        d = dirs[i]
        same_start = [
            j for j, e in enumerate(dirs) if e.start_region == d.start_region and e.goal_region != d.goal_region
        ]
        if not same_start:
            continue
        mine = [j for j in same_start if dirs[j].subject == d.subject]
        out[i] = (mine or same_start)[0]
    return out


def protocol_folds(data: dict, protocol: str) -> list[tuple[str, list[int], list[int]]]:
    """``(fold name, training directions, test directions)`` of a protocol over the prepared floor ``data``
    (:func:`routekit.follow.stata_evaluation.stata_folds`)."""
    floor = data["floor"]
    idx = list(data["indices"])
    if protocol == "start-split":
        tr, te, _ = data["split"]
        return [("start-split", list(tr), list(te))]
    if protocol in ("leave-one-route-out", "unseen-regions"):
        dirs = floor.directions
        routes = sorted({route_name(dirs[i]) for i in idx}, key=lambda r: (len(r), r))
        regions = {route_name(dirs[i]): {dirs[i].start_region, dirs[i].goal_region} for i in idx}

        def trains(i, r):
            if protocol == "leave-one-route-out":
                return route_name(dirs[i]) != r
            return not ({dirs[i].start_region, dirs[i].goal_region} & regions[r])

        return [(r, [i for i in idx if trains(i, r)], [i for i in idx if route_name(dirs[i]) == r]) for r in routes]
    raise ValueError(f"unknown protocol {protocol!r} (expected one of {', '.join(PROTOCOLS)})")


def fold_tagger(floor, gold: dict, train: Sequence[int], factory=None):
    """An SDC tagger trained on the gold SDCs of the training directions only."""
    from routekit.segment.sdc_tagger import SdcTagger

    factory = factory or SdcTagger
    return factory().fit([list(floor.directions[i].tokens) for i in train], [gold[i] for i in train])


_SPACES: dict = {}


MAX_MOVE = 30.0
"""Longest move of one SDC, metres (chosen on the start split's training routes: as accurate as unlimited moves
there, in half the time)."""


def decoder_places(env):
    """The place graph the decoder reads (no region shapes a place), built once per environment."""
    pg = getattr(env, "_decoder_places", None)
    if pg is None:
        from routekit.backend.stata_places import place_graph

        pg = place_graph(env.floor, regions=False)
        env._decoder_places = pg
    return pg


def space_of(env):
    """The decoder space of an environment, built once per process (a worker builds it on its first task)."""
    from .stata_decoder import decoder_space

    key = (str(env.floor.path), env.name, env.graph.number_of_nodes(), env.success_radius)
    if key not in _SPACES:
        _SPACES.clear()
        _SPACES[key] = decoder_space(env, max_move=MAX_MOVE, places=decoder_places(env))
    return _SPACES[key]


EPOCH_CANDIDATES = (0, 1, 2)
"""Perceptron passes :func:`select_epochs` chooses among (0: the prior weights, with the lexicon learned)."""


L2_CANDIDATES = (3.0, 30.0)
"""L2 strengths toward the prior that :func:`select_epochs` chooses among for the marginal learner
(``GlobalDecoder(learner="marginal")``); the perceptron has none."""


def select_epochs(
    space,
    floor,
    gold: dict,
    train: Sequence[int],
    *,
    candidates=EPOCH_CANDIDATES,
    params: dict | None = None,
    groups: int = 2,
    inner_decoders: list | None = None,
    l2_candidates: Sequence[float] | None = None,
) -> tuple[int, dict]:
    """Choose the number of passes (and, with ``l2_candidates``, the L2 strength toward the prior) on the
    training directions alone: their routes are dealt into ``groups`` groups (in name order); a decoder trained on
    the other groups decodes each group's directions (gold SDCs) after every candidate number of passes, and the
    candidate with the most successes wins (ties: fewer passes, then the stronger L2).
    Returns ``(chosen passes, {candidate: inner success %})`` (keys ``"passes"``, or ``"passes@l2"`` with several
    L2 strengths, and ``"l2"`` the chosen strength); with fewer than two training routes, the largest number of
    passes. ``inner_decoders``, a list, receives each group's ``(decoder, fitted-on directions, held directions)``
    (of the chosen L2 strength)."""
    from .stata_decoder import GlobalDecoder

    dirs = floor.directions
    routes = sorted({route_name(dirs[i]) for i in train})
    l2s = tuple(l2_candidates) if l2_candidates else ((params or {}).get("l2", 1.0),)
    if len(routes) < 2:
        return max(candidates), ({"l2": max(l2s)} if l2_candidates else {})
    group_of = {r: k % groups for k, r in enumerate(routes)}
    hits = {(c, l2): 0 for c in candidates for l2 in l2s}
    n = 0
    env = space.env
    decoders: dict = {l2: [] for l2 in l2s}
    for g in range(min(groups, len(routes))):
        fit_on = [i for i in train if group_of[route_name(dirs[i])] != g]
        held = [i for i in train if group_of[route_name(dirs[i])] == g]
        for l2 in l2s:
            dec = GlobalDecoder(**{**(params or {}), "epochs": max(candidates), "l2": l2}).fit(
                space, [(gold[i], dirs[i].start_region, dirs[i].goal_region) for i in fit_on]
            )
            decoders[l2].append((dec, fit_on, held))
            for i in held:  # the groundings once per direction, the scores once per candidate
                ends = dec.decode_at_epochs(space, gold[i], dirs[i].start_region, candidates)
                for c, end in zip(candidates, ends):
                    hits[c, l2] += env.region_distance(dirs[i].goal_region, end) <= env.success_radius
        n += len(held)
    chosen, chosen_l2 = max(hits, key=lambda k: (hits[k], -k[0], k[1]))
    if inner_decoders is not None:
        inner_decoders.extend(decoders[chosen_l2])
    if len(l2s) == 1:
        return chosen, {str(c): round(100.0 * hits[c, l2s[0]] / max(n, 1), 2) for c in candidates}
    out = {f"{c}@{l2:g}": round(100.0 * hits[c, l2] / max(n, 1), 2) for c in candidates for l2 in l2s}
    return chosen, {**out, "l2": chosen_l2}


def train_decoder(
    space, floor, gold: dict, train: Sequence[int], decoder_params: dict | None = None, *, receding: bool = False
):
    """``(decoder, chosen passes, inner figures)``: the passes (and, for the marginal learner, the L2 strength)
    chosen by :func:`select_epochs` on ``train``, then the decoder trained on all of ``train`` and taken at that
    many passes. With ``receding`` the inner figures also hold the receding-horizon follower's unknown-SDC price
    chosen on the same inner split (:func:`routekit.follow.stata_receding.select_unknown_cost`) under
    ``"unknown_cost"``."""
    from .stata_decoder import GlobalDecoder

    dirs = floor.directions
    params = dict(decoder_params or {})
    candidates = tuple(params.pop("epoch_candidates", EPOCH_CANDIDATES))
    l2_candidates = params.pop(
        "l2_candidates", L2_CANDIDATES if params.get("learner", "marginal") == "marginal" else None
    )
    params["epochs"] = max(candidates)
    inner_decoders: list = []
    chosen, inner = select_epochs(
        space,
        floor,
        gold,
        train,
        candidates=candidates,
        params=params,
        inner_decoders=inner_decoders,
        l2_candidates=l2_candidates,
    )
    if "l2" in inner:
        params["l2"] = inner["l2"]
    decoder = (
        GlobalDecoder(**params)
        .fit(space, [(gold[i], dirs[i].start_region, dirs[i].goal_region) for i in train])
        .at_epoch(chosen)
    )
    if receding:
        from .stata_receding import select_unknown_cost

        inner = dict(inner)
        inner["unknown_cost"] = select_unknown_cost(
            space, floor, gold, train, decoder, [(d.at_epoch(chosen), f, h) for d, f, h in inner_decoders]
        )
    return decoder, chosen, inner


def decoder_fold(
    name: str,
    env,
    floor,
    gold: dict,
    train: Sequence[int],
    test: Sequence[int],
    *,
    predicted: dict | None = None,
    swapped: dict | None = None,
    tagger_factory=None,
    decoder_params: dict | None = None,
    trained=None,
    receding: bool = True,
) -> dict:
    """Train the decoder on ``train`` (gold SDCs; or take ``trained``, :func:`train_decoder`'s output on the
    same ``train``) and decode every test direction: with predicted SDCs (from ``predicted``, or a tagger trained
    here on ``train``), with gold SDCs, and with the swapped-words partner's predicted SDCs -- over the known map
    and, with ``receding``, receding-horizon in the unknown map. Returns the end nodes, start headings, segments
    and seconds per decode."""
    from .stata_receding import follow_receding

    space = space_of(env)
    dirs = floor.directions
    decoder, chosen, inner = (
        trained if trained is not None else train_decoder(space, floor, gold, train, decoder_params)
    )
    predicted = dict(predicted or {})
    tagger = None

    def sdcs_of(i):
        """The direction's predicted SDCs: given, or from a tagger trained here on ``train`` alone."""
        nonlocal tagger
        if i not in predicted:
            tagger = tagger or fold_tagger(floor, gold, train, tagger_factory)
            predicted[i] = tagger.predict([list(dirs[i].tokens)])[0]
        return predicted[i]

    unknown_cost = None
    if receding:
        if "unknown_cost" not in inner:  # a decoder trained without the receding-horizon selection
            from .stata_receding import select_unknown_cost

            inner = {**inner, "unknown_cost": select_unknown_cost(space, floor, gold, train, decoder, [])}
        unknown_cost = inner["unknown_cost"]["cost"]
    out = {
        "fold": name,
        "train": list(train),
        "test": list(test),
        "ends": {},
        "seconds": [],
        "receding_seconds": [],
        "history": decoder.history_,
        "lexicon_size": len(decoder.lexicon_),
        "inner_selection": {
            "epochs": chosen,
            "inner_success": {k: v for k, v in inner.items() if k not in ("unknown_cost", "l2")},
            **({"l2": inner["l2"]} if "l2" in inner else {}),
            **({"unknown_cost": inner["unknown_cost"]} if receding else {}),
        },
        "unknown_cost": None if unknown_cost is None else round(unknown_cost, 4),
    }
    for row in DECODER_ROWS:
        out["ends"][row] = {}
    for row in SWAPPED_ROWS:
        out["ends"]["swapped:" + row] = {}
    out["detail"] = {}
    prior = decoder.prior_decoder()
    for i in test:
        d = dirs[i]
        t0 = time.perf_counter()
        main = decoder.decode(space, sdcs_of(i), d.start_region)
        out["seconds"].append(time.perf_counter() - t0)
        oracle = decoder.decode(space, gold[i], d.start_region)
        out["ends"]["global-decoder"][i] = main.end
        out["ends"]["global-decoder+gold-sdcs"][i] = oracle.end
        out["ends"]["global-decoder+prior"][i] = prior.decode(space, sdcs_of(i), d.start_region).end
        out["detail"][i] = {"start_heading": round(main.start_heading, 1), "segments": [list(s) for s in main.segments]}
        if swapped and i in swapped:
            j = swapped[i]
            out["ends"]["swapped:global-decoder"][i] = decoder.decode(space, sdcs_of(j), d.start_region).end
            out["ends"]["swapped:global-decoder+gold-sdcs"][i] = decoder.decode(space, gold[j], d.start_region).end
            out["ends"]["swapped:global-decoder+prior"][i] = prior.decode(space, sdcs_of(j), d.start_region).end
        if not receding:
            continue
        t0 = time.perf_counter()
        rh = follow_receding(env, space, decoder, sdcs_of(i), d.start_region, unknown_cost=unknown_cost)
        out["receding_seconds"].append((time.perf_counter() - t0) / max(rh.decodes, 1))
        out["ends"]["receding-horizon"][i] = rh.end
        out["ends"]["receding-horizon+gold-sdcs"][i] = follow_receding(
            env, space, decoder, gold[i], d.start_region, unknown_cost=unknown_cost
        ).end
        out["detail"][i]["receding_horizon"] = {
            "start_heading": round(rh.start_heading, 1),
            "decodes": rh.decodes,
            "segments": [list(s) for s in rh.segments],
        }
        if swapped and i in swapped:
            out["ends"]["swapped:receding-horizon"][i] = follow_receding(
                env, space, decoder, sdcs_of(swapped[i]), d.start_region, unknown_cost=unknown_cost
            ).end
    return out


def fold_predictions(
    floor, gold: dict, folds, partner: dict, *, jobs: int = 1, progress: bool = True, tagger_factory=None
) -> dict:
    """``{fold name: {direction: SDCs}}`` for every fold's test directions and their swapped-words partners, each
    from an SDC tagger trained on that fold's training directions alone."""
    tasks = [
        delayed(_tag_fold)(
            name, floor, gold, tr, sorted(set(te) | {partner[i] for i in te if i in partner}), tagger_factory
        )
        for name, tr, te in folds
    ]
    return dict(
        run_parallel(tasks, jobs=jobs, progress=progress, name="sdc tagger per fold: fold", describe=lambda r: r[0])
    )


def _tag_fold(name, floor, gold, train, targets, factory):
    tagger = fold_tagger(floor, gold, train, factory)
    return name, dict(zip(targets, tagger.predict([list(floor.directions[i].tokens) for i in targets])))


def evaluate_global(
    data: dict,
    *,
    protocol: str = "start-split",
    jobs: int = 1,
    progress: bool = True,
    tagger_factory=None,
    decoder_params: dict | None = None,
    predictions: bool = False,
    fold_sdcs: dict | None = None,
    partner: dict | None = None,
    trained: dict | None = None,
    receding: bool = True,
) -> dict:
    """The decoder rows (and random-destination under every criterion) of a protocol over prepared floor
    ``data`` (:func:`routekit.follow.stata_evaluation.stata_folds`). ``predictions`` keeps every test
    direction's end, start heading and segments."""
    from .stata_environment import follower_ceiling, route_breakdown

    started = time.perf_counter()
    env, floor = data["env"], data["floor"]
    gold = floor.annotations[data["gold"]]
    folds = protocol_folds(data, protocol)
    swapped = partner if partner is not None else swapped_pairs(floor, [i for _, _, te in folds for i in te])
    # start split: the subject-cross-validated tagger SDCs that Table I's rows read; leave-one-route-out: a tagger
    # per fold, trained on the fold's training directions
    if fold_sdcs is None:
        if protocol == "start-split":
            fold_sdcs = {folds[0][0]: {i: list(e.sdcs) for i, e in data["main"].items()}}
        else:
            fold_sdcs = fold_predictions(
                floor, gold, folds, swapped, jobs=jobs, progress=progress, tagger_factory=tagger_factory
            )
    trained = trained or {}
    tasks = [
        delayed(decoder_fold)(
            name,
            env,
            floor,
            gold,
            tr,
            te,
            predicted=fold_sdcs[name],
            swapped=swapped,
            tagger_factory=tagger_factory,
            decoder_params=decoder_params,
            trained=trained.get(name),
            receding=receding,
        )
        for name, tr, te in folds
    ]
    results = run_parallel(
        tasks, jobs=jobs, progress=progress, name=f"global decoder ({protocol}): fold", describe=lambda r: r["fold"]
    )
    test = [i for r in results for i in r["test"]]
    goals = [floor.directions[i].goal_region for i in test]
    rows = []
    for row in DECODER_ROWS:
        ends = {i: e for r in results for i, e in r["ends"][row].items()}
        if not ends:
            continue
        rec = {"config": row, **score_ends(env, goals, [ends[i] for i in test])}
        sw = {i: e for r in results for i, e in r["ends"].get("swapped:" + row, {}).items()}
        sw_test = [i for i in test if i in sw]
        swapped_ok = row in SWAPPED_ROWS and bool(sw_test)
        rec["swapped_words_success"] = (
            score_ends(env, [floor.directions[i].goal_region for i in sw_test], [sw[i] for i in sw_test])["success"]
            if swapped_ok
            else None
        )
        rec["swapped_words_partner_goal"] = (
            score_ends(env, [floor.directions[swapped[i]].goal_region for i in sw_test], [sw[i] for i in sw_test])[
                "success"
            ]
            if swapped_ok
            else None
        )
        per = [criteria(env, floor.directions[i].goal_region, ends[i]) for i in test]
        rec["per_route"] = route_breakdown(floor, test, [p["success"] for p in per], [p["error"] for p in per])
        rows.append(rec)
    rnd = {
        "config": "random-destination",
        **random_destination_criteria(env, goals),
        "swapped_words_success": None,
        "swapped_words_partner_goal": None,
    }
    rows.append(rnd)
    seconds = [s for r in results for s in r["seconds"]]
    rh_seconds = [s for r in results for s in r["receding_seconds"]]
    out = {
        "protocol": protocol,
        "folds": [
            {
                "fold": r["fold"],
                "train": len(r["train"]),
                "test": len(r["test"]),
                "lexicon_size": r["lexicon_size"],
                "inner_selection": r["inner_selection"],
                "unknown_cost": r["unknown_cost"],
                "reached_in_training": r["history"][-1]["reached"] if r["history"] else None,
            }
            for r in results
        ],
        "rows": rows,
        "swapped_pairs": len(swapped),
        "decode_seconds": {
            "median": round(float(np.median(seconds)), 4) if seconds else 0.0,
            "max": round(float(np.max(seconds)), 4) if seconds else 0.0,
        },
        "receding_decode_seconds": {"median": round(float(np.median(rh_seconds)), 4) if rh_seconds else None},
        "seconds": round(time.perf_counter() - started, 1),
    }
    ceiling = follower_ceiling(floor)
    if ceiling:
        judged = [i for i in test if i in ceiling]
        out["followers"] = {
            "success": round(100.0 * float(np.mean([ceiling[i] for i in judged])), 2) if judged else 0.0,
            "n": len(judged),
            "per_route": route_breakdown(floor, judged, [ceiling[i] for i in judged]),
        }
    if predictions:
        out["predictions"] = [
            {
                "id": i,
                "route": route_name(floor.directions[i]),
                "subject": floor.directions[i].subject,
                **{row: r["ends"][row].get(i) for row in DECODER_ROWS},
                **{"swapped:" + row: r["ends"]["swapped:" + row].get(i) for row in SWAPPED_ROWS},
                "partner": swapped.get(i),
                "partner_goal": (floor.directions[swapped[i]].goal_region if i in swapped else None),
                **r["detail"][i],
            }
            for r in results
            for i in r["test"]
        ]
    return out


def decoder_episodes(env, floor, gold: dict, indices: Sequence[int], decoder, space, *, prefix: str = "") -> list:
    """Training episodes whose expert follows the decoder's goal alignment (:func:`goal_alignment`) SDC by SDC:
    SDC ``k``'s sub-goal is the place its aligned segment ends at, the start faces the aligned start heading, and
    every SDC is its own unit. ``decoder`` must have been trained on training directions only (the caller's
    fold); nothing of a test direction is read."""
    from routekit.backend.maps import Pose

    from . import stata_decoder
    from .environments import Episode, SubGoal

    out = []
    for i in indices:
        d = floor.directions[i]
        sdcs = tuple(gold.get(i, ()))
        if not sdcs:
            continue
        al = stata_decoder.goal_alignment(decoder, space, sdcs, d.start_region, d.goal_region)
        subgoals = tuple(SubGoal(space.place_of_state(s)) for s in al.states)
        eid = f"{prefix}{env.name}/{d.index}/{d.subject}/{route_name(d)}"
        out.append(
            Episode(
                eid, env.name, Pose(al.start, al.start_heading), sdcs, subgoals, d.goal_region, d.text, d.subject, ()
            )
        )
    return out
