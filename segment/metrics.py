"""Exact and overlap match over action chunks (the CRF paper's Section 6, Table 4).

* **Exact match**: conlleval's chunk precision, recall and F1 -- a predicted
  chunk is correct when its span and its label both equal a gold chunk's.
  Chunks are read with conlleval's rules (:func:`routekit.segment.labels.chunks`), and
  the figures are pooled over all sequences, as conlleval pools a file.
* **Overlap match**: the paper's lenient measure -- a predicted chunk is
  correct when it shares at least one token with a gold chunk of the same
  label (precision); a gold chunk is found when a predicted chunk of the same
  label overlaps it (recall).

Only action chunks count (``O`` tokens are never chunks). Figures are
percentages, as conlleval and the paper print them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .labels import chunks

__all__ = ["ChunkScore", "exact_match", "overlap_match", "score_chunks"]


@dataclass(frozen=True)
class ChunkScore:
    """Counts and percentages of one chunk-matching measure."""

    correct_predicted: int
    predicted: int
    correct_gold: int
    gold: int

    @property
    def precision(self) -> float:
        return 100.0 * self.correct_predicted / self.predicted if self.predicted else 0.0

    @property
    def recall(self) -> float:
        return 100.0 * self.correct_gold / self.gold if self.gold else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def to_json(self, digits: int = 2) -> dict:
        """``{"precision", "recall", "f1"}`` rounded to ``digits`` decimals."""
        return {
            "precision": round(self.precision, digits),
            "recall": round(self.recall, digits),
            "f1": round(self.f1, digits),
        }


def _check(gold: Sequence[Sequence[str]], predicted: Sequence[Sequence[str]]) -> None:
    if len(gold) != len(predicted):
        raise ValueError(f"{len(gold)} gold sequences but {len(predicted)} predicted")
    for k, (g, p) in enumerate(zip(gold, predicted)):
        if len(g) != len(p):
            raise ValueError(f"sequence {k}: {len(g)} gold tags but {len(p)} predicted")


def exact_match(gold: Sequence[Sequence[str]], predicted: Sequence[Sequence[str]]) -> ChunkScore:
    """conlleval's chunk-level score: span and label must both match.

    Examples
    --------
    >>> exact_match([["B-GHL1", "I-GHL1", "B-EDR1"]], [["B-GHL1", "I-GHL1", "I-EDR1"]]).f1
    100.0
    """
    _check(gold, predicted)
    correct = n_pred = n_gold = 0
    for g, p in zip(gold, predicted):
        gc, pc = set(chunks(g)), chunks(p)
        n_gold += len(gc)
        n_pred += len(pc)
        correct += sum(c in gc for c in pc)
    return ChunkScore(correct, n_pred, correct, n_gold)


def overlap_match(gold: Sequence[Sequence[str]], predicted: Sequence[Sequence[str]]) -> ChunkScore:
    """The paper's lenient score: a chunk counts when it overlaps a chunk of the same label on the other side.

    Examples
    --------
    >>> s = overlap_match([["B-GHL1", "I-GHL1", "I-GHL1", "O"]], [["O", "O", "I-GHL1", "I-EDR1"]])
    >>> (s.precision, s.recall)
    (50.0, 100.0)
    """
    _check(gold, predicted)
    cp = n_pred = cg = n_gold = 0
    for g, p in zip(gold, predicted):
        gc, pc = chunks(g), chunks(p)
        n_gold += len(gc)
        n_pred += len(pc)
        cp += sum(any(q.label == c.label and q.overlaps(c) for c in gc) for q in pc)
        cg += sum(any(q.label == c.label and q.overlaps(c) for q in pc) for c in gc)
    return ChunkScore(cp, n_pred, cg, n_gold)


def score_chunks(gold, predicted, *, exact: bool = True) -> dict:
    """``{"exact": {...} or None, "overlap": {...}}`` as the ``--json`` outputs print them."""
    return {
        "exact": exact_match(gold, predicted).to_json() if exact else None,
        "overlap": overlap_match(gold, predicted).to_json(),
    }
