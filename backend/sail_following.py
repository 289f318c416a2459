"""How each row of the SAIL evaluation follows one test item, sentence by sentence.

Every sentence is tagged on its own (the front end was trained on single sentences) and executed from the pose
the previous sentence ended in. ``stand-still`` takes no action; the front end's map-free labels are executed as
they are; a CRF's two map-constrained decoders (:mod:`routekit.backend.decoding`) and the grounded row, which
re-ranks each sentence's candidates (:mod:`routekit.backend.sail_candidates`) by a search over poses, keep the
best-scoring result over the start poses.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pycrfsuite

from routekit.segment.crf import CrfChunker
from routekit.segment.labels import chunk_labels

from .decoding import PoseTable, constrained_viterbi, paper_viterbi
from .maps import Map, Pose
from .sail import execute_labels, go
from .sail_candidates import candidates
from .sail_grounded import GroundedReranker
from .sail_lexicon import Lexicon
from .sail_protocol import SailItem

__all__ = ["BEAM", "follow_item", "follow_grounded"]

BEAM = None
"""Poses the grounded row keeps between the sentences of a paragraph (:func:`follow_grounded`); None keeps every
pose reached, which makes the search exact (see there). Was 8 before issue 14's paragraph work."""


def _tag(model, sentences: Sequence[Sequence[str]]):
    """The front end's tags for each sentence, and (for a CRF) each sentence's CRFsuite attributes."""
    if isinstance(model, CrfChunker):
        feats = [model.features(list(s)) for s in sentences]
        return [model.tagger_.tag(pycrfsuite.ItemSequence(f)) if f else [] for f in feats], feats
    predicted = model.predict([list(s) for s in sentences])
    return [list(t) if s else [] for s, t in zip(sentences, predicted)], None


def follow_item(
    item: SailItem, model, name: str, arrays, floor: Map, table: PoseTable, starts: Sequence[Pose]
) -> dict[str, tuple[list[str], Pose | None, Pose]]:
    """Each row's labels, end pose and chosen start pose for one item, decoding sentence by sentence.

    Each sentence is tagged on its own (the chunker was trained on single sentences) and decoded from the pose
    the previous sentence ended in; with several start poses each decoder keeps its best, ties and the rows that
    have no score (standing still, plain labels) taking the first in ``starts``
    (:func:`~routekit.backend.sail_protocol.start_order`).
    """
    tag_lists, feats = _tag(model, item.sentences)
    labels = [lab for tags in tag_lists for lab in chunk_labels(tags)]
    out = {"stand-still": ([], starts[0], starts[0])}
    end, chosen = None, starts[0]
    for start in starts:
        end = execute_labels(labels, start, floor)
        if end is not None:
            chosen = start
            break
    out[name] = (labels, end, chosen)
    if arrays is None:
        return out
    bound = lambda label, pose: go(label, pose, floor)  # noqa: E731
    states = [arrays.state_scores(f) for f in feats]
    for row, decoder in ((f"{name}+paper-viterbi", paper_viterbi), (f"{name}+constrained", constrained_viterbi)):
        best = None
        for start in starts:
            pose, total, got_labels = start, 0.0, []
            for state in states:
                got = decoder(state, arrays.transitions, arrays.labels, pose, bound, table=table)
                got = (got[0] if got else None) if isinstance(got, list) else got
                if got is None or got.end is None:
                    pose = None
                    break
                pose, total = got.end, total + got.score
                got_labels.extend(chunk_labels(got.tags))
            if pose is not None and (best is None or total > best[0]):
                best = (total, got_labels, pose, start)
        out[row] = (best[1], best[2], best[3]) if best is not None else (labels, None, starts[0])
    return out


def follow_grounded(
    item: SailItem,
    feats,
    arrays,
    floor: Map,
    table: PoseTable,
    starts: Sequence[Pose],
    lexicon: Lexicon,
    reranker: GroundedReranker,
) -> tuple[list[str], Pose | None, Pose]:
    """The grounded row: the item's labels, end pose and start pose of highest total re-ranker score.

    A search over the sentences keeping one entry per pose reached (at most :data:`BEAM` of them; ``None``, the
    default, keeps them all): each entry is extended by every legal candidate of the next sentence from its pose;
    the start poses are the first entries, so a later sentence's grounding can still decide an unknown start
    heading. A sentence's candidates and their scores depend only on the pose it starts from, so keeping the best
    entry per pose loses nothing: with every pose kept this is Viterbi over poses, and the result is the exact
    maximiser of the paragraph's total score over the candidates of its sentences. Ties keep the earlier start
    and candidate.
    """
    beam = [(0.0, [], start, start) for start in starts]
    for tokens, f in zip(item.sentences, feats):
        grown = []
        state = arrays.state_scores(f) if tokens else None
        for total, labels, pose, first in beam:
            cands = candidates(tokens, f, arrays, floor, table, pose, lexicon, state)
            if not cands:
                continue
            scores = reranker.score(np.array([x for _, _, x in cands]))
            grown.extend(
                (total + float(sc), labels + chunk_labels(tags), end, first)
                for (tags, end, _), sc in zip(cands, scores)
            )
        if not grown:
            return [], None, starts[0]
        grown.sort(key=lambda entry: -entry[0])
        beam, seen = [], set()
        for entry in grown:
            if entry[2] not in seen and (BEAM is None or len(beam) < BEAM):
                seen.add(entry[2])
                beam.append(entry)
    return beam[0][1], beam[0][2], beam[0][3]
