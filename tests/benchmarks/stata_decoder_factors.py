"""Which parts of the Stata global decoder's score carry its figures (issue 33, item 1), as a command.

For every fold of a protocol (``leave-one-route-out`` by default) the decoder is trained as ``policy eval`` trains
it (passes chosen inside the fold on its training directions), and every test direction is decoded with the fold's
tagger SDCs and with gold SDCs under variants of the *same* fitted weights:

- ``learned``: the fitted weights (the ``global-decoder`` row);
- ``prior``: the prior weights with the learned lexicon; ``prior-no-lexicon``: the prior without the lexicon columns;
- ``learned-no-lexicon``, ``learned-no-to-region``: the fitted weights with those columns zeroed (the latter only
  on code that still has the ``to_region`` feature, before issue 33);
- ``geometry-only``, ``wordnet-only``, ``lexicon-only``: the prior with every other factor's columns zeroed (the
  bias and length columns kept, so a path still has a cost); ``learned-geometry-only`` likewise on the fitted
  weights.

No variant is chosen from these figures: they describe the decoder. ``--decoder JSON`` passes
:class:`~routekit.follow.stata.decoder.GlobalDecoder` keyword arguments (the design under test)::

    python tests/benchmarks/stata_decoder_factors.py --json > factors.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

KEEP = ("bias", "length", "len_lt5", "len_5_15", "len_15_30", "len_ge30")


def _variants(decoder):
    from routekit.follow.stata.feature_names import FEATURES, GEOMETRY, LANDMARK

    col = {n: k for k, n in enumerate(FEATURES)}
    lex = [col[c] for c in LANDMARK if c.startswith("lex_")]
    wn = [col[c] for c in LANDMARK if c.startswith("lm_")]
    geo = [col[c] for c in GEOMETRY if c not in KEEP]

    def zero(dec, cols):
        import copy

        out = copy.copy(dec)
        out.weights_ = out.weights_.copy()
        out.weights_[:, cols] = 0.0
        return out

    import copy

    prior = copy.copy(decoder.prior_decoder())
    prior.lexicon_ = decoder.lexicon_  # the prior weights with the learned lexicon
    out = {
        "learned": decoder,
        "prior": prior,
        "prior-no-lexicon": zero(prior, lex),
        "learned-no-lexicon": zero(decoder, lex),
        "geometry-only": zero(prior, lex + wn),
        "wordnet-only": zero(prior, lex + geo),
        "lexicon-only": zero(prior, wn + geo),
        "learned-geometry-only": zero(decoder, lex + wn),
    }
    if "to_region" in col:  # the feature issue 33 removed
        out["learned-no-to-region"] = zero(decoder, [col["to_region"]])
    return out


def _fold(name, env, floor, gold, train, test, sdcs, params):
    from routekit.follow.stata.space_cache import space_of
    from routekit.follow.stata.training import train_decoder

    space = space_of(env)
    decoder, chosen, _ = train_decoder(space, floor, gold, train, params)
    dirs = floor.directions
    ends = {}
    for v, dec in _variants(decoder).items():
        ends[v] = {
            "tagger": {i: dec.decode(space, sdcs[i], dirs[i].start_region).end for i in test},
            "gold": {i: dec.decode(space, gold[i], dirs[i].start_region).end for i in test},
        }
    return name, chosen, ends


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/stata8")
    ap.add_argument("--protocol", default="leave-one-route-out")
    ap.add_argument("--decoder", default="{}", help="GlobalDecoder keyword arguments (JSON)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from joblib import delayed

    from routekit.follow.stata.criteria import score_ends
    from routekit.follow.stata.decoder_evaluation import fold_predictions
    from routekit.follow.stata.environment import stata_environment
    from routekit.follow.stata.protocol import StataProtocol
    from routekit.segment.plumbing.parallel import run_parallel
    from routekit.segment.stata import gold_annotator, load_stata_floor

    t0 = time.perf_counter()
    env = stata_environment(args.data)
    floor = load_stata_floor(args.data)
    gold = floor.annotations[gold_annotator(floor)]
    idx = sorted(gold)
    folds = StataProtocol(args.protocol).folds(floor, idx)
    sdcs = fold_predictions(floor, gold, folds, {}, jobs=args.jobs)
    params = json.loads(args.decoder)
    results = run_parallel(
        [delayed(_fold)(n, env, floor, gold, tr, te, sdcs[n], params) for n, tr, te in folds],
        jobs=args.jobs,
        name="decoder factors: fold",
        describe=lambda r: r[0],
    )
    test = [i for _, _, te in folds for i in te]
    goals = [floor.directions[i].goal_region for i in test]
    rows = {}
    for v in results[0][2]:
        for kind in ("tagger", "gold"):
            ends = {i: e for _, _, r in results for i, e in r[v][kind].items()}
            s = score_ends(env, goals, [ends[i] for i in test])
            rows[f"{v}/{kind}"] = {k: s[k] for k in ("success", "within_10m", "within_15m", "mean_error_m", "n")}
    out = {
        "protocol": args.protocol,
        "decoder": params,
        "chosen_passes": {n: c for n, c, _ in results},
        "rows": rows,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for k, r in rows.items():
            print(f"{k:34s} {r['success']:6.2f} {r['within_10m']:6.2f} {r['within_15m']:6.2f}")
    print(f"{out['seconds']} s", file=sys.stderr)


if __name__ == "__main__":
    main()
