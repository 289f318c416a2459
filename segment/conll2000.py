"""Train and score the chunker on CoNLL-2000 (``word POS chunk`` files), the standard check of the CRF engine.

A first-order CRF with CRF++'s chunking template (word and POS unigrams in a
+-2 window, and bigrams; :data:`routekit.segment.features.CONLL_CHUNKING_TEMPLATE`)
reaches about 93.5-94 chunk F1 on the test set; conlleval is the scorer,
which :func:`routekit.segment.metrics.exact_match` reproduces. ``holdout`` scores
on the last part of the training file instead, never reading the test file, to
choose a template or setting (``conll-rich`` was chosen so; docs/front-end.md).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from .corpus import read_conll
from .metrics import exact_match
from .plumbing.atomic_write import atomic_output
from .plumbing.errors import ParameterError

__all__ = ["holdout_split", "run_conll2000", "write_conlleval_predictions"]


def __getattr__(name: str):
    """``CrfChunker`` and ``model_size`` on first use (PEP 562): importing them loads scikit-learn, which
    :func:`run_conll2000` needs only after the data files have been read, so a bad file is reported at once."""
    if name in ("CrfChunker", "model_size"):
        from . import crf

        return getattr(crf, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def write_conlleval_predictions(path, sentences, predicted) -> None:
    """Write ``word POS gold predicted`` lines (blank line between sentences) that conlleval reads."""
    with atomic_output(path) as fh:
        for sent, tags in zip(sentences, predicted):
            rows = zip(sent.tokens, *sent.columns, sent.labels, tags)
            fh.write("".join(" ".join(r) + "\n" for r in rows))
            fh.write("\n")


def holdout_split(sentences: Sequence, share: float) -> tuple[list, list]:
    """The first sentences to train on and the last ``share`` of them to score on (at least one of each).

    Examples
    --------
    >>> holdout_split(list(range(10)), 0.1)
    ([0, 1, 2, 3, 4, 5, 6, 7, 8], [9])
    """
    if not 0 < share < 1:
        raise ParameterError(f"--holdout must lie strictly between 0 and 1, got {share:g}")
    n_held = min(max(1, math.ceil(share * len(sentences))), len(sentences) - 1)
    if n_held < 1:
        raise ParameterError(f"--holdout needs at least two training sentences, got {len(sentences)}")
    return list(sentences[:-n_held]), list(sentences[-n_held:])


def run_conll2000(
    train,
    test=None,
    *,
    holdout: float | None = None,
    predictions=None,
    template="conll",
    tag_scheme: str = "bio",
    c1: float = 0.0,
    c2: float = 1.0,
    algorithm: str = "lbfgs",
    max_iterations: int | None = None,
    limit: int | None = None,
) -> dict:
    """Train on ``train``, tag ``test``; ``{"precision", "recall", "f1", "train_s", "tag_tokens_per_s", ...}``.

    With ``holdout`` (a share such as 0.1) the test file is never read: the model trains on the first
    sentences of ``train`` and is scored on its last ``holdout`` share, which is how templates and settings
    are chosen without looking at the test set. ``train_s`` is wall time for feature extraction plus
    CRFsuite training; ``tag_tokens_per_s`` is scored tokens over wall time for feature extraction plus
    Viterbi tagging, on one core, after ``tagging_compile_s``, the one-time compilation of the model against its
    template (:attr:`CrfChunker.tagging_`); ``n_features`` is the trained model's number of features.
    ``tag_scheme`` is :class:`CrfChunker`'s: with ``"bioes"`` the CRF trains on BIOES tags, and its BIO output is
    scored as always.
    """
    if (test is None) == (holdout is None):
        raise ParameterError("give either a test file or --holdout (a share of the training file), not both")
    train_sents = read_conll(Path(train), inventory=None)
    if limit is not None:
        train_sents = train_sents[:limit]
    if holdout is not None:
        train_sents, test_sents = holdout_split(train_sents, holdout)
        scored = f"held-out last {len(test_sents)} sentences of {train}"
    else:
        test_sents = read_conll(Path(test), inventory=None)
        scored = f"{len(test_sents)} test sentences"
    print(f"CoNLL-2000: {len(train_sents)} training sentences, scored on {scored}", file=sys.stderr)
    this = sys.modules[__name__]  # CrfChunker through the module attribute (below), so tests can replace it
    CrfChunker, model_size = this.CrfChunker, this.model_size

    model = CrfChunker(
        template=template,
        tag_scheme=tag_scheme,
        c1=c1,
        c2=c2,
        algorithm=algorithm,
        max_iterations=max_iterations,
        progress=True,
    )
    t0 = time.perf_counter()
    model.fit([s.sequence() for s in train_sents], [list(s.labels) for s in train_sents])
    train_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    _ = model.tagging_  # the one-time compilation of the model against its template, timed apart
    compile_s = time.perf_counter() - t0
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
        "tagging_compile_s": round(compile_s, 2),
        "train_sentences": len(train_sents),
        "scored_on": "holdout" if holdout is not None else "test",
        "scored_sentences": len(test_sents),
        "test_tokens": n_tokens,
        "n_features": model_size(model.model_bytes_)["features"],
        "template": list(model.compiled_template().lines),
        "tag_scheme": tag_scheme,
    }
