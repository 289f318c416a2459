"""SAIL's test protocol as the published systems score it (the corpus notes' "Standard protocol"): what counts as
success, the sentences an item is executed on and the poses a follower starts from.

**Success** (``criterion``):

* ``pose`` (the default for single sentences, as align-comp's ``score()``, NeuralWalker's ``check_pos_end`` and
  ozanarkancan/navigation's ``test()`` score them): the final place *and* heading equal the path's last pose. Three
  Grid sentences have a path of one pose whose heading is -1 (not recorded); for them there is no heading to compare
  and the place alone decides.
* ``place`` (the default for paragraphs, as navi's ``SetFinalCoordinatesTestStatistics`` scores them): the final
  place equals the path's last place, heading ignored. For single sentences this is an easier, different metric.

**Segmentation** (``segmentation``): ``data`` (default) executes an item on the data's own sentences -- a single
sentence is one sentence; paragraph ``P``'s sentences are the single-sentence examples ``P-1``, ``P-2``, ... in
order, each decoded from the pose where the previous one ended. A paragraph with gaps in that numbering runs the
sentences it has; a paragraph with none runs nothing (the follower stays at its start). Both stay in the
denominator, scored like every other paragraph (:func:`data_segmentation` lists them). ``spacy`` instead cuts the
item's own text with spaCy's sentencizer.

**Start heading** (``start_heading``): a path's first heading is -1 at every paragraph start (the data collection
randomised it). ``unknown`` (default): the follower gets the path's first place, and its first heading only where
the data records one; at -1 each decoder is run from the four headings and keeps its best-scoring legal result
(ties, and plain Viterbi, whose labels do not depend on the heading, take the first heading that works in SAIL's
order 0, 90, 180, 270). ``given``: the heading of the path's first pose or, where that is -1, the first heading the
path records -- this tells the system which way the follower faced, so such rows are labelled. A path that records
no heading at all (the three one-pose Grid sentences) falls back to the four headings.

:mod:`routekit.backend.sail_eval` runs the folds on these items.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.tokenize import sentence_index

from .maps import Pose
from .sail import SailExample, sail_pose

__all__ = [
    "CRITERIA",
    "SEGMENTATIONS",
    "START_HEADINGS",
    "SailItem",
    "succeeds",
    "start_poses",
    "start_order",
    "single_items",
    "data_segmentation",
    "spacy_segmentation",
]

CRITERIA = ("pose", "place")
SEGMENTATIONS = ("data", "spacy")
START_HEADINGS = ("unknown", "given")
_SAIL_HEADINGS = (0, 90, 180, 270)


@dataclass(frozen=True)
class SailItem:
    """One test item: a path to reproduce and the token lists of the sentences it is executed on, in order."""

    id: str
    map: str
    text: str
    path: tuple[tuple[int, int, int], ...]
    sentences: tuple[tuple[str, ...], ...]
    gold: tuple[str, ...] = ()


def succeeds(end: Pose | None, path: Sequence[tuple[int, int, int]], criterion: str = "pose") -> bool:
    """Did a follower that stopped at ``end`` do what the path did (see the module docstring)?

    >>> path = [(1, 1, -1), (1, 1, 90), (2, 1, 90)]
    >>> here, wrong_way = sail_pose(2, 1, 90), sail_pose(2, 1, 0)
    >>> succeeds(here, path), succeeds(wrong_way, path), succeeds(wrong_way, path, "place")
    (True, False, True)
    >>> succeeds(sail_pose(1, 1, 90), path, "place"), succeeds(None, path, "place")
    (False, False)
    """
    if criterion not in CRITERIA:
        raise ParameterError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if end is None:
        return False
    x, y, h = path[-1]
    if end.place != f"{x},{y}":
        return False
    return criterion == "place" or h == -1 or end.heading == sail_pose(x, y, h).heading


def start_poses(path: Sequence[tuple[int, int, int]], start_heading: str = "unknown") -> list[Pose]:
    """The start poses a follower is run from, best-scoring kept (see the module docstring).

    >>> from routekit.backend.sail import sail_triple
    >>> [sail_triple(p) for p in start_poses([(3, 5, -1), (3, 5, 180)])]
    [(3, 5, 0), (3, 5, 90), (3, 5, 180), (3, 5, 270)]
    >>> [sail_triple(p) for p in start_poses([(3, 5, -1), (3, 5, 180)], "given")]
    [(3, 5, 180)]
    >>> [sail_triple(p) for p in start_poses([(3, 5, 90), (3, 5, 180)])]
    [(3, 5, 90)]
    """
    if start_heading not in START_HEADINGS:
        raise ParameterError(f"start heading must be one of {', '.join(START_HEADINGS)}, got {start_heading!r}")
    x, y, h = path[0]
    if h == -1 and start_heading == "given":
        h = next((hh for _, _, hh in path if hh != -1), -1)
    if h != -1:
        return [sail_pose(x, y, h)]
    return [sail_pose(x, y, hh) for hh in _SAIL_HEADINGS]


def start_order(starts: Sequence[Pose], item_id: str, seed: int = 0) -> list[Pose]:
    """The order in which an item's start poses are tried: drawn per item from ``seed`` (and the item's id), so
    that a tie between start headings goes to each of them equally often, never to the first in SAIL's list.

    >>> from routekit.backend.sail import sail_triple
    >>> hs = [sail_triple(p)[2] for p in start_order(start_poses([(3, 5, -1)]), "2-1", seed=0)]
    >>> sorted(hs), hs == [0, 90, 180, 270] or hs != [0, 90, 180, 270]
    ([0, 90, 180, 270], True)
    >>> start_order(start_poses([(3, 5, 90)]), "2-1") == start_poses([(3, 5, 90)])
    True
    """
    if len(starts) < 2:
        return list(starts)
    rng = np.random.default_rng([seed, zlib.crc32(item_id.encode())])
    return [starts[i] for i in rng.permutation(len(starts))]


def _spacy_sentences(tokens: Sequence[str]) -> tuple[tuple[str, ...], ...]:
    """Tokens cut into sentences by spaCy's sentencizer."""
    if not tokens:
        return ((),)
    index = sentence_index(list(tokens))
    return tuple(tuple(t for t, i in zip(tokens, index) if i == k) for k in range(int(index[-1]) + 1))


def single_items(sentences: Sequence[SailExample], segmentation: str = "data") -> list[SailItem]:
    """Single-sentence test items: each sentence whole (``data``) or cut by spaCy (``spacy``)."""
    cut = (lambda e: (e.tokens,)) if segmentation == "data" else (lambda e: _spacy_sentences(e.tokens))
    return [SailItem(e.id, e.map, e.text, e.path, cut(e), e.labels) for e in sentences]


def spacy_segmentation(paragraphs: Sequence[SailExample]) -> list[SailItem]:
    """Paragraph test items cut into sentences by spaCy's sentencizer."""
    return [SailItem(p.id, p.map, p.text, p.path, _spacy_sentences(p.tokens), p.labels) for p in paragraphs]


def data_segmentation(
    paragraphs: Sequence[SailExample], sentences: Sequence[SailExample]
) -> tuple[list[SailItem], dict]:
    """Paragraph test items on the data's own sentences ``P-1``, ``P-2``, ..., and what was irregular.

    The report lists the paragraphs whose sentence numbers are not ``1..n`` (``with_gaps``: they run the
    sentences they have, in order) and those with no sentence at all (``without_sentences``: they run nothing);
    every paragraph stays an item.
    """
    by_paragraph: dict[str, list[tuple[int, SailExample]]] = {}
    for e in sentences:
        p, _, s = e.id.partition("-")
        if s.isdigit():
            by_paragraph.setdefault(p, []).append((int(s), e))
    items, gaps, empty = [], [], []
    for p in paragraphs:
        own = sorted(by_paragraph.get(p.id, []), key=lambda se: se[0])
        numbers = [s for s, _ in own]
        if not own:
            empty.append(p.id)
        elif numbers != list(range(1, len(own) + 1)):
            gaps.append(p.id)
        items.append(SailItem(p.id, p.map, p.text, p.path, tuple(e.tokens for _, e in own), p.labels))
    report = {
        "paragraphs": len(paragraphs),
        "with_gaps": len(gaps),
        "without_sentences": len(empty),
        "with_gaps_ids": gaps,
        "without_sentences_ids": empty,
        "handling": "kept in the denominator: gaps run the sentences present in order, "
        "no sentences run no action (the follower stays at the start)",
    }
    return items, report
