"""The global decoder's rows on a Stata-style floor: the start split and leave-one-route-out, every criterion side by
side, and the swapped-words control.

**Rows.** ``global-decoder`` decodes each test direction's tagger SDCs over the full, known map
(:class:`routekit.follow.stata.decoder.GlobalDecoder`); ``global-decoder+gold-sdcs`` decodes its gold SDCs with the
same weights. Both learn from the training directions' gold SDCs only.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from joblib import delayed

from routekit.segment.plumbing.parallel import run_parallel

from .criteria import criteria, random_destination_criteria, score_ends
from .environment import route_name
from .prepared import PreparedFloor
from .protocol import Fold, StataProtocol
from .space_cache import space_of
from .swapped_words import swapped_pairs
from .training import check_decoder_params, fold_tagger, train_decoder

__all__ = [
    "DECODER_ROWS",
    "SWAPPED_ROWS",
    "DecoderFold",
    "decoder_fold",
    "fold_predictions",
    "fold_test_sdcs",
    "evaluate_global",
]


DECODER_ROWS = (
    "global-decoder",
    "global-decoder+gold-sdcs",
    "global-decoder+prior",
    "receding-horizon",
    "receding-horizon+gold-sdcs",
)
"""The decoder's rows: over the known map with tagger SDCs, gold SDCs, and the prior weights (nothing learned but
the vocabulary; tagger SDCs), and receding-horizon in the unknown map (:mod:`routekit.follow.stata.receding`) with
tagger and gold SDCs."""


SWAPPED_ROWS = ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior", "receding-horizon")
"""The decoder rows that also follow the swapped-words control (the gold-SDC row with the partner's gold SDCs)."""


@dataclass(frozen=True)
class DecoderFold:
    """One fold's decodes (:func:`decoder_fold`).

    Attributes
    ----------
    fold : str
    train, test : list of int
        The fold's direction indices.
    ends : dict
        Per row of :data:`DECODER_ROWS` (and ``"swapped:" + row`` of :data:`SWAPPED_ROWS`), ``{direction: end place}``.
    detail : dict
        Per test direction: the decoded start heading and segments (and the receding horizon's, under
        ``receding_horizon``).
    seconds, receding_seconds : list of float
        Seconds per known-map decode and per receding-horizon decode.
    history : list
        The decoder's training history (:attr:`GlobalDecoder.history_`).
    lexicon_size : int
    inner_selection : dict
        The passes (and L2 strength, and unknown-SDC price) chosen inside the fold, with their inner figures.
    unknown_cost : float or None
        The receding horizon's price of an SDC beyond the frontier (None without it).
    """

    fold: str
    train: list
    test: list
    ends: dict
    detail: dict
    seconds: list
    receding_seconds: list
    history: list
    lexicon_size: int
    inner_selection: dict
    unknown_cost: float | None


def _sdcs_source(floor, gold: dict, train: Sequence[int], predicted: dict | None, tagger_factory):
    """A direction's predicted SDCs: given, or from a tagger trained (once, on first need) on ``train`` alone."""
    predicted = dict(predicted or {})
    tagger = None

    def sdcs_of(i):
        nonlocal tagger
        if i not in predicted:
            tagger = tagger or fold_tagger(floor, gold, train, tagger_factory)
            predicted[i] = tagger.predict([list(floor.directions[i].tokens)])[0]
        return predicted[i]

    return sdcs_of


def _inner_selection(chosen, inner: dict, receding: bool) -> dict:
    return {
        "epochs": chosen,
        "inner_success": {k: v for k, v in inner.items() if k not in ("unknown_cost", "l2")},
        **({"l2": inner["l2"]} if "l2" in inner else {}),
        **({"unknown_cost": inner["unknown_cost"]} if receding else {}),
    }


def _known_map(space, decoder, prior, sdcs_of, gold: dict, d, swapped, ends: dict, detail: dict) -> float:
    """Direction ``d``'s known-map rows (and their swapped-words control) into ``ends`` and ``detail``; the seconds
    of the main decode."""
    i = d.index
    t0 = time.perf_counter()
    main = decoder.decode(space, sdcs_of(i), d.start_region)
    seconds = time.perf_counter() - t0
    oracle = decoder.decode(space, gold[i], d.start_region)
    ends["global-decoder"][i] = main.end
    ends["global-decoder+gold-sdcs"][i] = oracle.end
    ends["global-decoder+prior"][i] = prior.decode(space, sdcs_of(i), d.start_region).end
    detail[i] = {"start_heading": round(main.start_heading, 1), "segments": [list(s) for s in main.segments]}
    if swapped and i in swapped:
        j = swapped[i]
        ends["swapped:global-decoder"][i] = decoder.decode(space, sdcs_of(j), d.start_region).end
        ends["swapped:global-decoder+gold-sdcs"][i] = decoder.decode(space, gold[j], d.start_region).end
        ends["swapped:global-decoder+prior"][i] = prior.decode(space, sdcs_of(j), d.start_region).end
    return seconds


def _receding(env, space, decoder, sdcs_of, gold: dict, d, swapped, cost: float, ends: dict, detail: dict) -> float:
    """Direction ``d``'s receding-horizon rows (and their swapped-words control) into ``ends`` and ``detail``; the
    seconds per decode of the main rollout."""
    from .receding import follow_receding

    i = d.index
    t0 = time.perf_counter()
    rh = follow_receding(env, space, decoder, sdcs_of(i), d.start_region, unknown_cost=cost)
    seconds = (time.perf_counter() - t0) / max(rh.decodes, 1)
    ends["receding-horizon"][i] = rh.end
    ends["receding-horizon+gold-sdcs"][i] = follow_receding(
        env, space, decoder, gold[i], d.start_region, unknown_cost=cost
    ).end
    detail[i]["receding_horizon"] = {
        "start_heading": round(rh.start_heading, 1),
        "decodes": rh.decodes,
        "segments": [list(s) for s in rh.segments],
    }
    if swapped and i in swapped:
        ends["swapped:receding-horizon"][i] = follow_receding(
            env, space, decoder, sdcs_of(swapped[i]), d.start_region, unknown_cost=cost
        ).end
    return seconds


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
) -> DecoderFold:
    """Train the decoder on ``train`` (gold SDCs; or take ``trained``, :func:`train_decoder`'s output on the
    same ``train``) and decode every test direction: with predicted SDCs (from ``predicted``, or a tagger trained
    here on ``train``), with gold SDCs, and with the swapped-words partner's predicted SDCs -- over the known map
    and, with ``receding``, receding-horizon in the unknown map. Returns the end nodes, start headings, segments
    and seconds per decode."""
    space = space_of(env)
    decoder, chosen, inner = (
        trained if trained is not None else train_decoder(space, floor, gold, train, decoder_params)
    )
    sdcs_of = _sdcs_source(floor, gold, train, predicted, tagger_factory)
    unknown_cost = None
    if receding:
        if "unknown_cost" not in inner:  # a decoder trained without the receding-horizon selection
            from .receding import select_unknown_cost

            inner = {**inner, "unknown_cost": select_unknown_cost(space, floor, gold, train, decoder, [])}
        unknown_cost = inner["unknown_cost"]["cost"]
    ends = {row: {} for row in DECODER_ROWS}
    ends.update({"swapped:" + row: {} for row in SWAPPED_ROWS})
    detail, seconds, receding_seconds = {}, [], []
    prior = decoder.prior_decoder()
    for i in test:
        d = floor.directions[i]
        seconds.append(_known_map(space, decoder, prior, sdcs_of, gold, d, swapped, ends, detail))
        if receding:
            receding_seconds.append(
                _receding(env, space, decoder, sdcs_of, gold, d, swapped, unknown_cost, ends, detail)
            )
    return DecoderFold(
        fold=name,
        train=list(train),
        test=list(test),
        ends=ends,
        detail=detail,
        seconds=seconds,
        receding_seconds=receding_seconds,
        history=decoder.history_,
        lexicon_size=len(decoder.lexicon_),
        inner_selection=_inner_selection(chosen, inner, receding),
        unknown_cost=None if unknown_cost is None else round(unknown_cost, 4),
    )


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


def fold_test_sdcs(
    data: PreparedFloor,
    protocol: StataProtocol,
    folds: Sequence[Fold],
    partner: dict,
    *,
    jobs: int = 1,
    progress: bool = True,
    tagger_factory=None,
) -> dict:
    """``{fold name: {direction: SDCs}}``, the SDCs each fold's test directions are followed with: on the start split
    the subject-cross-validated tagger SDCs that Table I's rows read; per route, a tagger per fold trained on the
    fold's training directions (:func:`fold_predictions`)."""
    if not protocol.per_route:
        return {folds[0].name: {i: list(e.sdcs) for i, e in data.main.items()}}
    return fold_predictions(
        data.floor, data.gold_sdcs, folds, partner, jobs=jobs, progress=progress, tagger_factory=tagger_factory
    )


def _decoder_row(env, floor, results: Sequence[DecoderFold], row: str, test: list, swapped: dict) -> dict | None:
    """One decoder row over the pooled test directions (None when no fold decoded it): every criterion, the
    swapped-words control against the original and the partner's goal, and the figures per route."""
    from .environment import route_breakdown

    ends = {i: e for r in results for i, e in r.ends[row].items()}
    if not ends:
        return None
    goals = [floor.directions[i].goal_region for i in test]
    rec = {"config": row, **score_ends(env, goals, [ends[i] for i in test])}
    sw = {i: e for r in results for i, e in r.ends.get("swapped:" + row, {}).items()}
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
    return rec


def _rows(env, floor, results: Sequence[DecoderFold], test: list, swapped: dict) -> list:
    """Every decoder row that a fold decoded (:func:`_decoder_row`), then random-destination's."""
    rows = [rec for row in DECODER_ROWS if (rec := _decoder_row(env, floor, results, row, test, swapped)) is not None]
    rows.append(
        {
            "config": "random-destination",
            **random_destination_criteria(env, [floor.directions[i].goal_region for i in test]),
            "swapped_words_success": None,
            "swapped_words_partner_goal": None,
        }
    )
    return rows


def _receding_seconds(seconds: list) -> dict:
    return {"median": round(float(np.median(seconds)), 4) if seconds else None}


def _fold_summary(r: DecoderFold) -> dict:
    return {
        "fold": r.fold,
        "train": len(r.train),
        "test": len(r.test),
        "lexicon_size": r.lexicon_size,
        "inner_selection": r.inner_selection,
        "unknown_cost": r.unknown_cost,
        "reached_in_training": r.history[-1]["reached"] if r.history else None,
    }


def _seconds(seconds: list) -> dict:
    return {
        "median": round(float(np.median(seconds)), 4) if seconds else 0.0,
        "max": round(float(np.max(seconds)), 4) if seconds else 0.0,
    }


def _followers(floor, test: list) -> dict | None:
    """The human followers' success over the test directions they were judged on (None without a follower
    check)."""
    from .environment import follower_ceiling, route_breakdown

    ceiling = follower_ceiling(floor)
    if not ceiling:
        return None
    judged = [i for i in test if i in ceiling]
    return {
        "success": round(100.0 * float(np.mean([ceiling[i] for i in judged])), 2) if judged else 0.0,
        "n": len(judged),
        "per_route": route_breakdown(floor, judged, [ceiling[i] for i in judged]),
    }


def _predictions(floor, results: Sequence[DecoderFold], swapped: dict) -> list:
    """One line per test direction: every row's end, the swapped-words ends and partner, the decoded segments."""
    return [
        {
            "id": i,
            "route": route_name(floor.directions[i]),
            "subject": floor.directions[i].subject,
            **{row: r.ends[row].get(i) for row in DECODER_ROWS},
            **{"swapped:" + row: r.ends["swapped:" + row].get(i) for row in SWAPPED_ROWS},
            "partner": swapped.get(i),
            "partner_goal": (floor.directions[swapped[i]].goal_region if i in swapped else None),
            **r.detail[i],
        }
        for r in results
        for i in r.test
    ]


def evaluate_global(
    data: PreparedFloor,
    *,
    protocol: StataProtocol = StataProtocol.START_SPLIT,
    folds: Sequence[Fold] | None = None,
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
    ``data`` (:func:`routekit.follow.stata.prepared.stata_folds`), over ``folds`` (default the protocol's own).
    ``predictions`` keeps every test direction's end, start heading and segments.

    Raises
    ------
    ParameterError
        Before any work, for an unknown protocol or decoder parameter (:func:`~routekit.follow.stata.training
        .check_decoder_params`).
    """
    protocol = StataProtocol(protocol)
    check_decoder_params(decoder_params)
    started = time.perf_counter()
    env, floor = data.env, data.floor
    gold = data.gold_sdcs
    folds = data.folds(protocol) if folds is None else folds
    swapped = partner if partner is not None else swapped_pairs(floor, [i for _, _, te in folds for i in te])
    if fold_sdcs is None:
        fold_sdcs = fold_test_sdcs(
            data, protocol, folds, swapped, jobs=jobs, progress=progress, tagger_factory=tagger_factory
        )
    trained = trained or {}
    fold_params = {"swapped": swapped, "tagger_factory": tagger_factory, "decoder_params": decoder_params}
    tasks = [
        delayed(decoder_fold)(
            name,
            env,
            floor,
            gold,
            tr,
            te,
            predicted=fold_sdcs[name],
            trained=trained.get(name),
            receding=receding,
            **fold_params,
        )
        for name, tr, te in folds
    ]
    results = run_parallel(
        tasks, jobs=jobs, progress=progress, name=f"global decoder ({protocol.value}): fold", describe=lambda r: r.fold
    )
    test = [i for r in results for i in r.test]
    out = {
        "protocol": protocol.value,
        "folds": [_fold_summary(r) for r in results],
        "rows": _rows(env, floor, results, test, swapped),
        "swapped_pairs": len(swapped),
        "decode_seconds": _seconds([s for r in results for s in r.seconds]),
        "receding_decode_seconds": _receding_seconds([s for r in results for s in r.receding_seconds]),
        "seconds": round(time.perf_counter() - started, 1),
    }
    followers = _followers(floor, test)
    if followers:
        out["followers"] = followers
    if predictions:
        out["predictions"] = _predictions(floor, results, swapped)
    return out
