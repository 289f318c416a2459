"""Train and score the chunker on CoNLL-2000 (``word POS chunk`` files), the standard check of the CRF engine.

A first-order CRF with CRF++'s chunking template (word and POS unigrams in a
+-2 window, and bigrams; :data:`routekit.segment.features.CONLL_CHUNKING_TEMPLATE`)
reaches about 93.5-94 chunk F1 on the test set; conlleval is the scorer,
which :func:`routekit.segment.metrics.exact_match` reproduces.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from .atomic_write import atomic_output
from .corpus import read_conll
from .crf import CrfChunker
from .metrics import exact_match

__all__ = ["run_conll2000", "write_conlleval_predictions"]


def write_conlleval_predictions(path, sentences, predicted) -> None:
    """Write ``word POS gold predicted`` lines (blank line between sentences) that conlleval reads."""
    with atomic_output(path) as fh:
        for sent, tags in zip(sentences, predicted):
            rows = zip(sent.tokens, *sent.columns, sent.labels, tags)
            fh.write("".join(" ".join(r) + "\n" for r in rows))
            fh.write("\n")


def run_conll2000(train, test, *, predictions=None, template="conll", c1: float = 0.0, c2: float = 1.0,
                  algorithm: str = "lbfgs", max_iterations: int | None = None, limit: int | None = None) -> dict:
    """Train on ``train``, tag ``test``; ``{"precision", "recall", "f1", "train_s", "tag_tokens_per_s"}``.

    ``train_s`` is wall time for feature extraction plus CRFsuite training;
    ``tag_tokens_per_s`` is test tokens over wall time for feature extraction
    plus Viterbi tagging, on one core.
    """
    train_sents = read_conll(Path(train), inventory=None)
    test_sents = read_conll(Path(test), inventory=None)
    if limit is not None:
        train_sents = train_sents[:limit]
    print(f"CoNLL-2000: {len(train_sents)} training and {len(test_sents)} test sentences", file=sys.stderr)
    model = CrfChunker(template=template, c1=c1, c2=c2, algorithm=algorithm, max_iterations=max_iterations,
                       progress=True)
    t0 = time.perf_counter()
    model.fit([s.sequence() for s in train_sents], [list(s.labels) for s in train_sents])
    train_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    predicted = model.predict([s.sequence() for s in test_sents])
    tag_s = time.perf_counter() - t0
    score = exact_match([list(s.labels) for s in test_sents], predicted)
    if predictions:
        write_conlleval_predictions(predictions, test_sents, predicted)
    n_tokens = sum(len(s.tokens) for s in test_sents)
    return {
        **score.to_json(),
        "train_s": round(train_s, 2),
        "tag_tokens_per_s": round(n_tokens / tag_s, 1),
        "train_sentences": len(train_sents),
        "test_tokens": n_tokens,
    }
