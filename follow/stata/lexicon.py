"""The global decoder's learned word -> object-tag lexicon (normalised PMI over the aligned segments' ends)."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["learn_lexicon"]


def learn_lexicon(pairs: Sequence[tuple[Sequence[str], Sequence[str]]], *, min_count: int = 2) -> dict:
    """Word -> object-tag association from ``(landmark words, tags seen at the aligned segment's end)`` pairs:
    normalised PMI (``log p(w, t) / (p(w) p(t)) / -log p(w, t)``, clipped at 0) over co-occurrences seen at least
    ``min_count`` times; keys ``(word, tag)``.

    >>> lex = learn_lexicon([(["elevators"], ["elevator", "door"]), (["elevators"], ["elevator"]),
    ...                      (["kitchen"], ["door", "sink"]), (["kitchen"], ["sink", "door"])])
    >>> round(lex[("elevators", "elevator")], 2), ("elevators", "door") in lex
    (1.0, False)
    """
    from collections import Counter

    cw, ct, cwt = Counter(), Counter(), Counter()
    n = 0
    for words, tags in pairs:
        words, tags = set(words), set(t.lower() for t in tags)
        if not words or not tags:
            continue
        n += 1
        cw.update(words)
        ct.update(tags)
        cwt.update((w, t) for w in words for t in tags)
    out = {}
    for (w, t), c in cwt.items():
        if c < min_count:
            continue
        pwt, pw, pt = c / n, cw[w] / n, ct[t] / n
        if pwt >= 1.0:
            continue
        npmi = math.log(pwt / (pw * pt)) / -math.log(pwt)
        if npmi > 0:
            out[(w, t)] = round(min(1.0, npmi), 6)
    return out
