"""The design record of the Stata global decoder (docs/stata-decoder.md, "What was tried"), as a command.

Only the start split's *training* routes are read: each of them in turn is held out, a
:class:`~routekit.follow.stata.decoder.GlobalDecoder` trained on the other training routes' directions (gold SDCs)
decodes its directions (gold SDCs), and the share ending within 5 m of the goal region is printed, overall and per
held-out route. The start split's test directions are never decoded. ``--params`` are the decoder's keyword
arguments, ``--space`` those of :func:`~routekit.follow.stata.space.decoder_space`, both as JSON:

    python tests/benchmarks/stata_decoder_design.py --params '{"epochs": 0, "lexicon": false}'   # the prior alone
    python tests/benchmarks/stata_decoder_design.py --params '{"epochs": 3}' --space '{"max_move": 30}'
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def _fold(space, floor, gold, train, held_route, params):
    from routekit.follow.stata.decoder import GlobalDecoder
    from routekit.follow.stata.environment import route_name

    dirs = floor.directions
    fit_on = [i for i in train if route_name(dirs[i]) != held_route]
    dec = GlobalDecoder(**params).fit(space, [(gold[i], dirs[i].start_region, dirs[i].goal_region) for i in fit_on])
    return [
        space.env.region_distance(dirs[i].goal_region, dec.decode(space, gold[i], dirs[i].start_region).end)
        for i in train
        if route_name(dirs[i]) == held_route
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/stata8")
    ap.add_argument("--params", default="{}", help="GlobalDecoder keyword arguments (JSON)")
    ap.add_argument("--space", default="{}", help="decoder_space keyword arguments (JSON)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from joblib import Parallel, delayed

    from routekit.follow.stata.environment import route_name, stata_environment
    from routekit.follow.stata.protocol import floor_start_split
    from routekit.follow.stata.space import decoder_space
    from routekit.segment.stata import gold_annotator, load_stata_floor

    t0 = time.perf_counter()
    params, space_params = json.loads(args.params), json.loads(args.space)
    env = stata_environment(args.data)
    floor = load_stata_floor(args.data)
    gold = floor.annotations[gold_annotator(floor)]
    train, _, _ = floor_start_split(env, floor, sorted(gold))
    routes = sorted({route_name(floor.directions[i]) for i in train})
    space = decoder_space(env, **space_params)
    errors = Parallel(n_jobs=args.jobs)(delayed(_fold)(space, floor, gold, train, r, params) for r in routes)
    e = np.concatenate(errors)
    out = {
        "params": params,
        "space": space_params,
        "directions": len(e),
        "within_5m": round(100.0 * float((e <= 5).mean()), 1),
        "within_10m": round(100.0 * float((e <= 10).mean()), 1),
        "within_15m": round(100.0 * float((e <= 15).mean()), 1),
        "mean_error_m": round(float(e.mean()), 1),
        "per_route_within_5m": {r: round(100.0 * float((np.array(x) <= 5).mean()), 1) for r, x in zip(routes, errors)},
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print(
        json.dumps(out, indent=1)
        if args.json
        else f"{params} {space_params}: within 5 m {out['within_5m']} %, 10 m {out['within_10m']} %, 15 m "
        f"{out['within_15m']} % over {len(e)} training directions ({out['seconds']} s)"
    )


if __name__ == "__main__":
    main()
