"""routekit's tokenizer: spaCy's rule-based English tokenizer, no model download.

Every corpus routekit writes stores exactly these tokens, and ``segment tag``
tokenizes new text the same way, so training and tagging agree.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

__all__ = ["tokenize", "tokenize_with_offsets", "sentence_index"]


@lru_cache(maxsize=1)
def _pipeline():
    import spacy  # deferred: importing spaCy costs about a second

    nlp = spacy.blank("en")
    nlp.add_pipe("sentencizer")
    return nlp


def tokenize(text: str) -> list[str]:
    """Tokens of ``text`` as spaCy's English tokenizer splits them (whitespace dropped).

    Examples
    --------
    >>> tokenize("Take the 2nd door on the right.")
    ['Take', 'the', '2nd', 'door', 'on', 'the', 'right', '.']
    """
    return [t for t, _ in tokenize_with_offsets(text)]


def tokenize_with_offsets(text: str) -> list[tuple[str, int]]:
    """``(token, character offset)`` pairs, whitespace tokens dropped."""
    doc = _pipeline().tokenizer(text)
    return [(t.text, t.idx) for t in doc if not t.is_space]


def sentence_index(tokens: Sequence[str]) -> np.ndarray:
    """Sentence number of each token (0-based), by spaCy's rule-based sentencizer.

    Works from tokens alone, so it applies equally to JSONL and CoNLL corpora.
    """
    if not tokens:
        return np.zeros(0, dtype=np.int64)
    from spacy.tokens import Doc

    nlp = _pipeline()
    doc = nlp.get_pipe("sentencizer")(Doc(nlp.vocab, words=list(tokens)))
    starts = np.fromiter((t.is_sent_start is True for t in doc), dtype=bool, count=len(doc))
    starts[0] = False
    return np.cumsum(starts)
