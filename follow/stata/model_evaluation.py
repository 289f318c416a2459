"""Scoring a decoder model file on a floor (:func:`evaluate_model`, ``policy eval --env stata --model FILE``): every
annotated direction of the floor is a test item and nothing is trained. Rows ``global-decoder`` (the model's tagger's
SDCs), ``global-decoder+gold-sdcs`` (the floor's gold SDCs), ``global-decoder+prior`` (the model's tagger's SDCs, the
prior weights over the model's vocabulary and lexicon: nothing learned,
:meth:`~routekit.follow.stata.decoder.GlobalDecoder.prior_decoder`) and ``random-destination``; each decoder row has
every criterion of :func:`~routekit.follow.stata.criteria.score_ends` and the swapped-words control
(:func:`~routekit.follow.stata.swapped_words.swapped_pairs`: decoded from the direction's own start with its partner's
words, the partner's SDCs of the row's kind) scored two ways: ``swapped_words_success`` against the direction's *own*
goal (a follower that grounds the words falls to the random-destination level) and ``swapped_words_partner_goal``
against the *partner's* goal (the positive half: do the partner's words lead where they say?).
"""

from __future__ import annotations

import sys
from pathlib import Path

from .model_file import DecoderModel, file_sha256
from .space_cache import cached_space

__all__ = ["MODEL_ROWS", "evaluate_model", "format_model_table"]


MODEL_ROWS = ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior")
"""The decoder rows of :func:`evaluate_model` (then ``random-destination``)."""


def evaluate_model(model: DecoderModel, env, floor, *, progress: bool = True, predictions: bool = False) -> dict:
    """The model's rows on a floor with directions (module docstring): nothing is trained.

    Parameters
    ----------
    model : DecoderModel
    env : StataEnvironment
        The floor's environment (:func:`routekit.follow.stata.environment.stata_environment`).
    floor : StataFloor
        The same floor's directions (:func:`routekit.segment.stata.load_stata_floor`).
    progress : bool, default True
        A line on stderr every tenth of the test directions.
    predictions : bool, default False
        Keep, per test direction, the end of every row, the swapped-words ends, the partner and its goal
        (``result["predictions"]``).

    Returns
    -------
    dict
        ``rows`` (one per :data:`MODEL_ROWS`, then ``random-destination``), ``swapped_pairs``, ``test``
        (directions), ``gold_annotator`` (None when the floor has no human annotations: then every direction is
        a test item and the gold-SDC row is left out) and ``trained_on_this_floor`` (the floor's
        ``directions.csv`` is among the model's training files: the figures are not held out).
    """
    from routekit.segment.plumbing.errors import DataDirError
    from routekit.segment.stata import gold_annotator

    from .criteria import random_destination_criteria
    from .swapped_words import swapped_pairs

    space = cached_space(env)
    dirs = floor.directions
    try:
        annotator = gold_annotator(floor)
        gold = floor.annotations[annotator]
    except DataDirError:
        annotator, gold = None, {}
    test = sorted(gold) if gold else [d.index for d in dirs if d.tokens]
    partner = swapped_pairs(floor, test)
    needed = sorted(set(test) | set(partner.values()))
    tagged = dict(zip(needed, model.tagger.predict([list(dirs[i].tokens) for i in needed])))
    prior = model.decoder.prior_decoder()
    rows_of = {"global-decoder": (model.decoder, tagged), "global-decoder+prior": (prior, tagged)}
    if gold:
        rows_of["global-decoder+gold-sdcs"] = (model.decoder, gold)
    ends, swapped = _decode(space, floor, rows_of, test, partner, progress)
    kept = [row for row in MODEL_ROWS if row in rows_of]
    rows = [_model_row(env, floor, row, test, ends[row], swapped[row], partner) for row in kept]
    rows.append(
        {
            "config": "random-destination",
            **random_destination_criteria(env, [dirs[i].goal_region for i in test]),
            "swapped_words_success": None,
            "swapped_words_partner_goal": None,
        }
    )
    out = {
        "test": len(test),
        "gold_annotator": annotator,
        "swapped_pairs": len(partner),
        "trained_on_this_floor": _trained_here(model, floor),
        "rows": rows,
    }
    if predictions:
        out["predictions"] = _predictions(floor, test, kept, ends, swapped, partner)
    return out


def _decode(space, floor, rows_of: dict, test: list, partner: dict, progress: bool) -> tuple[dict, dict]:
    """``(ends, swapped)``: per row, each test direction's end, and its end with the partner's SDCs of the row's
    kind (when the partner has them)."""
    dirs = floor.directions
    ends = {row: {} for row in rows_of}
    swapped = {row: {} for row in rows_of}
    step = max(1, len(test) // 10)
    for k, i in enumerate(test, start=1):
        start = dirs[i].start_region
        for row, (decoder, sdcs_of) in rows_of.items():
            ends[row][i] = decoder.decode(space, sdcs_of[i], start).end
            j = partner.get(i)
            if j is not None and j in sdcs_of:
                swapped[row][i] = decoder.decode(space, sdcs_of[j], start).end
        if progress and (k % step == 0 or k == len(test)):
            print(f"  model eval: {k}/{len(test)} directions decoded", file=sys.stderr, flush=True)
    return ends, swapped


def _model_row(env, floor, row: str, test: list, ends: dict, swapped: dict, partner: dict) -> dict:
    """One row: every criterion, the swapped-words control both ways, and the figures per route."""
    from .criteria import criteria, score_ends
    from .environment import route_breakdown

    dirs = floor.directions
    rec = {"config": row, **score_ends(env, [dirs[i].goal_region for i in test], [ends[i] for i in test])}
    sw = [i for i in test if i in swapped]
    if sw:
        rec["swapped_words_success"] = score_ends(env, [dirs[i].goal_region for i in sw], [swapped[i] for i in sw])[
            "success"
        ]
        rec["swapped_words_partner_goal"] = score_ends(
            env, [dirs[partner[i]].goal_region for i in sw], [swapped[i] for i in sw]
        )["success"]
    else:
        rec["swapped_words_success"] = rec["swapped_words_partner_goal"] = None
    rec["swapped_n"] = len(sw)
    per = [criteria(env, dirs[i].goal_region, ends[i]) for i in test]
    rec["per_route"] = route_breakdown(floor, test, [p["success"] for p in per], [p["error"] for p in per])
    return rec


def _trained_here(model: DecoderModel, floor) -> bool:
    """The floor's ``directions.csv`` is among the model's training files: its figures are not held out."""
    csv_path = Path(floor.path) / "directions.csv"
    digest = file_sha256(csv_path) if csv_path.is_file() else None
    return any(f.get("path") == "directions.csv" and f.get("sha256") == digest for f in model.training_data)


def _predictions(floor, test: list, rows: list, ends: dict, swapped: dict, partner: dict) -> list:
    """One line per test direction: every row's end, the swapped-words ends, the partner and its goal."""
    from .environment import route_name

    dirs = floor.directions
    return [
        {
            "id": i,
            "route": route_name(dirs[i]),
            "subject": dirs[i].subject,
            "goal": dirs[i].goal_region,
            **{row: ends[row].get(i) for row in rows},
            **{"swapped:" + row: swapped[row].get(i) for row in rows},
            "partner": partner.get(i),
            "partner_goal": dirs[partner[i]].goal_region if i in partner else None,
        }
        for i in test
    ]


def format_model_table(result: dict) -> str:
    """:func:`evaluate_model`'s rows as a text table (``--json`` has everything)."""
    head = (
        f"{'row':26} {'5 m %':>7} {'10 m %':>7} {'15 m %':>7} {'centroid':>8} {'inside':>7} {'error m':>8} "
        f"{'n':>4} {'swapped':>8} {'partner':>8}"
    )
    lines = [head]
    for r in result["rows"]:
        sw = "" if r.get("swapped_words_success") is None else f"{r['swapped_words_success']:.2f}"
        pg = "" if r.get("swapped_words_partner_goal") is None else f"{r['swapped_words_partner_goal']:.2f}"
        lines.append(
            f"{r['config']:26} {r['success']:7.2f} {r['within_10m']:7.2f} {r['within_15m']:7.2f} "
            f"{r['success_centroid']:8.2f} {r['inside_region']:7.2f} {r['mean_error_m']:8.2f} {r['n']:4d} "
            f"{sw:>8} {pg:>8}"
        )
    lines.append(
        "swapped: the partner's words scored against the direction's own goal (success within 5 m); "
        "partner: the same ends against the partner's goal"
    )
    return "\n".join(lines)
