"""Choose a CoNLL-2000 template on the training set only: train on the first 90 % of train.txt's sentences, score
the last 10 % (a selection script, not a test; test.txt is never read).

Each candidate is what ``routekit segment conll TRAIN --holdout 0.1 --template T --c2 C --json`` runs:

* ``conll``: CRF++'s chunking template (the default of ``segment conll``);
* ``conll-rich``: that plus the current word's lower case, shape, prefixes and suffixes of 1-4 characters and
  word x POS pairs (:data:`routekit.segment.features.CONLL_WORD_FORM_LINES`), the ``conll-rich`` preset;
* ``conll-rich+wide``: that plus POS at +-3, the outer word bigrams and the neighbours' lower case, shape and
  suffix (:data:`routekit.segment.features.CONLL_WIDE_LINES`).

each with c2 = 1 (``segment conll``'s default) and 0.3 (``--c2 1 0.3 0.1`` adds docs/front-end.md's 0.1); c1 = 0, run to
convergence; trained on BIO tags, or with ``--tag-scheme bio bioes`` also on BIOES tags (``segment conll
--tag-scheme bioes``: the CRF learns on :func:`routekit.segment.labels.to_bioes` of the tags and its output is read
back as BIO). The best held-out F1 chooses.

Every CoNLL model takes minutes to train on one core, so ``--only`` runs some of them.

    python tests/benchmarks/conll_template_selection.py --train ../shared/data/conll2000/train.txt [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

from routekit.segment.conll2000 import run_conll2000
from routekit.segment.features import CONLL_CHUNKING_TEMPLATE, CONLL_RICH_TEMPLATE, CONLL_WIDE_LINES

CANDIDATES = {
    "conll": CONLL_CHUNKING_TEMPLATE,
    "conll-rich": CONLL_RICH_TEMPLATE,
    "conll-rich+wide": CONLL_RICH_TEMPLATE[:-1] + CONLL_WIDE_LINES + ("B",),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", default="../shared/data/conll2000/train.txt")
    ap.add_argument("--holdout", type=float, default=0.1, help="share of train.txt's last sentences to score on")
    ap.add_argument("--c2", type=float, nargs="+", default=[1.0, 0.3], help="L2 settings to try (default 1 0.3)")
    ap.add_argument("--only", nargs="+", choices=sorted(CANDIDATES), help="run only these candidates")
    ap.add_argument(
        "--tag-scheme", nargs="+", choices=("bio", "bioes"), default=["bio"], help="training tags to try (default bio)"
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    for name in args.only or CANDIDATES:
        for scheme in args.tag_scheme:
            for c2 in args.c2:
                print(f"{name}, {scheme}, c2 {c2:g} ...", file=sys.stderr)
                r = run_conll2000(
                    args.train, holdout=args.holdout, template=CANDIDATES[name], tag_scheme=scheme, c1=0.0, c2=c2
                )
                rows.append(
                    {
                        "template": name,
                        "tag_scheme": scheme,
                        "c2": c2,
                        **{k: r[k] for k in ("precision", "recall", "f1", "train_s", "n_features", "scored_sentences")},
                    }
                )
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(
                f"{r['template']:18} {r['tag_scheme']:5} c2 {r['c2']:<5g} F1 {r['f1']:.2f}  {r['n_features']:,} features  "
                f"{r['train_s']:.0f} s"
            )


if __name__ == "__main__":
    main()
