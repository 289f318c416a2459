"""Front-end speed on CoNLL-2000 (a benchmark, not a test).

(a) routekit: feature extraction plus CRFsuite training through ``CrfChunker.fit``;
(b) CRFsuite alone: ``pycrfsuite.Trainer`` on the same attributes, extracted beforehand.
routekit's Python-side overhead is (a - b) / a; target at most 20 %.
Tagging, feature extraction included, on one core; target at least 50,000 tokens/s.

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
from routekit.segment.crf import CrfChunker


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="../shared/data/conll2000", help="folder with train.txt and test.txt")
    ap.add_argument("--max-iterations", type=int, help="cap L-BFGS iterations (default: run to convergence)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    data = Path(args.data)
    train = read_conll(data / "train.txt", inventory=None)
    test = read_conll(data / "test.txt", inventory=None)
    X, y = [s.sequence() for s in train], [list(s.labels) for s in train]
    params = {"template": "conll"}
    if args.max_iterations:
        params["max_iterations"] = args.max_iterations

    print("(a) routekit fit: extraction + training ...", file=sys.stderr)
    t0 = time.perf_counter()
    model = CrfChunker(**params).fit(X, y)
    a = time.perf_counter() - t0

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

    print("tagging test (extraction + Viterbi) ...", file=sys.stderr)
    Xt = [s.sequence() for s in test]
    n_tokens = sum(len(s.tokens) for s in test)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        model.predict(Xt)
        best = min(best, time.perf_counter() - t0)
    result = {
        "train_sentences": len(train),
        "routekit_fit_s": round(a, 2),
        "crfsuite_alone_s": round(b, 2),
        "feature_extraction_s": round(extract_s, 2),
        "python_overhead_share": round((a - b) / a, 4),
        "tag_tokens_per_s": round(n_tokens / best, 1),
        "test_tokens": n_tokens,
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for k, v in result.items():
            print(f"{k:24} {v}")


if __name__ == "__main__":
    main()
