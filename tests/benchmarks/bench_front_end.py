"""Front-end speed on CoNLL-2000 (a benchmark, not a test).

(a) routekit: feature extraction plus CRFsuite training through ``CrfChunker.fit``;
(b) CRFsuite alone: ``pycrfsuite.Trainer`` on the same attributes, extracted beforehand.
routekit's Python-side overhead is (a - b) / a; target at most 20 %.
Tagging, feature extraction included, on one core; target at least 50,000 tokens/s, and at least 0.5x CRFsuite's
own tagging speed on the same attributes (``Tagger.tag`` on ``ItemSequence``s built beforehand), timed in the same
run, alternating the two, best of 3 each. ``CrfChunker.predict`` compiles the model against its template once
(``tagging_``: every attribute parsed back into column values); that one-time cost is reported apart
(``tagging_compile_s``), and the check that both give the same tags runs before the timing.

``--save-model FILE`` keeps the trained model; ``--model FILE`` times the tagging of a model saved so (trained on
the same train.txt with the ``conll`` template) and skips the two trainings.

    python tests/benchmarks/bench_front_end.py --data ../shared/data/conll2000 [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import pycrfsuite

from routekit.segment.corpus import read_conll
from routekit.segment.crf import CrfChunker, as_columns


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/conll2000", help="folder with train.txt and test.txt")
    ap.add_argument("--max-iterations", type=int, help="cap L-BFGS iterations (default: run to convergence)")
    ap.add_argument("--model", help="a saved model to time the tagging of (skips both trainings)")
    ap.add_argument("--save-model", help="save the model trained in (a) here")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    data = Path(args.data)
    train = read_conll(data / "train.txt", inventory=None)
    test = read_conll(data / "test.txt", inventory=None)
    X, y = [s.sequence() for s in train], [list(s.labels) for s in train]
    params = {"template": "conll"}
    if args.max_iterations:
        params["max_iterations"] = args.max_iterations

    result = {"train_sentences": len(train)}
    if args.model:
        model = CrfChunker.load(args.model)
    else:
        print("(a) routekit fit: extraction + training ...", file=sys.stderr)
        t0 = time.perf_counter()
        model = CrfChunker(**params).fit(X, y)
        a = time.perf_counter() - t0
        if args.save_model:
            model.save(args.save_model)

        print("(b) CRFsuite alone on pre-extracted attributes ...", file=sys.stderr)
        t0 = time.perf_counter()
        feats = [model.features(x) for x in X]
        extract_s = time.perf_counter() - t0
        trainer = pycrfsuite.Trainer(verbose=False)
        trainer.select("lbfgs", "crf1d")
        trainer.set_params(model._trainer_params())
        fd, tmp = tempfile.mkstemp(suffix=".crfsuite")
        os.close(fd)
        t0 = time.perf_counter()
        for xf, yy in zip(feats, y):
            trainer.append(pycrfsuite.ItemSequence(xf), yy)
        trainer.train(tmp)
        b = time.perf_counter() - t0
        os.unlink(tmp)
        result.update(
            routekit_fit_s=round(a, 2),
            crfsuite_alone_s=round(b, 2),
            feature_extraction_s=round(extract_s, 2),
            python_overhead_share=round((a - b) / a, 4),
        )

    print(
        "tagging test: routekit (extraction + Viterbi) against CRFsuite on pre-built ItemSequences ...", file=sys.stderr
    )
    Xt = [s.sequence() for s in test]
    n_tokens = sum(len(s.tokens) for s in test)
    items = [pycrfsuite.ItemSequence(model.features(x)) for x in Xt]
    tagger = model.tagger_
    t0 = time.perf_counter()
    _ = model.tagging_
    compile_s = time.perf_counter() - t0
    assert [tagger.tag(i) for i in items] == model.predict(Xt)  # same attributes, same tags
    best_routekit = best_crfsuite = best_extract = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        model.predict(Xt)
        best_routekit = min(best_routekit, time.perf_counter() - t0)
        t0 = time.perf_counter()
        for i in items:
            tagger.tag(i)
        best_crfsuite = min(best_crfsuite, time.perf_counter() - t0)
        t0 = time.perf_counter()
        list(model.compiled_template().extract_many((as_columns(x) for x in Xt), encoded=True))  # what predict runs
        best_extract = min(best_extract, time.perf_counter() - t0)
    result.update(
        {
            "tag_tokens_per_s": round(n_tokens / best_routekit, 1),
            "crfsuite_tag_tokens_per_s": round(n_tokens / best_crfsuite, 1),
            "tag_speed_over_crfsuite": round(best_crfsuite / best_routekit, 3),
            "feature_extraction_tokens_per_s": round(n_tokens / best_extract, 1),
            "tagging_compile_s": round(compile_s, 2),
            "model_attributes": len(model.tagging_.model.attributes),
            "test_tokens": n_tokens,
        }
    )
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in result.items():
            print(f"{k:24} {v}")


if __name__ == "__main__":
    main()
