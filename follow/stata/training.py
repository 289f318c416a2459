"""Training the global decoder on a fold's training directions: the number of passes (and the marginal learner's
L2 strength) chosen on an inner split of the training routes (:func:`select_epochs`), then the decoder fitted on
all of them (:func:`train_decoder`); and the fold's SDC tagger (:func:`fold_tagger`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from .environment import route_name

__all__ = [
    "fold_tagger",
    "EPOCH_CANDIDATES",
    "L2_CANDIDATES",
    "TRAINING_PARAMS",
    "TrainedDecoder",
    "check_decoder_params",
    "select_epochs",
    "train_decoder",
]

TRAINING_PARAMS = ("epoch_candidates", "l2_candidates")
"""What :func:`train_decoder`'s ``decoder_params`` may hold beside :class:`~routekit.follow.stata.decoder
.GlobalDecoder`'s own parameters."""


class TrainedDecoder(NamedTuple):
    """A fold's decoder (:func:`train_decoder`): fitted on the fold's training directions and taken at the number of
    passes chosen inside them, with the inner figures of that choice (``{candidate: success %}``, the chosen ``l2``
    of the marginal learner, and the receding horizon's ``unknown_cost`` when it was chosen too)."""

    decoder: object
    epochs: int
    inner: dict


def check_decoder_params(decoder_params: dict | None) -> None:
    """Raise a one-line :class:`~routekit.segment.plumbing.errors.ParameterError` for ``decoder_params`` that
    :func:`train_decoder` cannot use (:func:`routekit.follow.stata.decoder.check_decoder_params`, beside
    :data:`TRAINING_PARAMS`); before any work."""
    from .decoder import check_decoder_params as check

    check({k: v for k, v in (decoder_params or {}).items() if k not in TRAINING_PARAMS})


def fold_tagger(floor, gold: dict, train: Sequence[int], factory=None):
    """An SDC tagger trained on the gold SDCs of the training directions only."""
    from routekit.segment.sdc_tagger import SdcTagger

    factory = factory or SdcTagger
    return factory().fit([list(floor.directions[i].tokens) for i in train], [gold[i] for i in train])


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
    from .decoder import GlobalDecoder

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
    """The :class:`TrainedDecoder` ``(decoder, chosen passes, inner figures)``: the passes (and, for the marginal
    learner, the L2 strength) chosen by :func:`select_epochs` on ``train``, then the decoder trained on all of ``train``
    and taken at that many passes. With ``receding`` the inner figures also hold the receding-horizon follower's
    unknown-SDC price chosen on the same inner split (:func:`routekit.follow.stata.receding.select_unknown_cost`) under
    ``"unknown_cost"``."""
    from .decoder import GlobalDecoder

    check_decoder_params(decoder_params)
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
        from .receding import select_unknown_cost

        inner = dict(inner)
        inner["unknown_cost"] = select_unknown_cost(
            space, floor, gold, train, decoder, [(d.at_epoch(chosen), f, h) for d, f, h in inner_decoders]
        )
    return TrainedDecoder(decoder, chosen, inner)
