"""What the global decoder reads of one direction's SDCs, and how each SDC's landmark grounds on the floor: the
:data:`~routekit.follow.stata.feature_names.LANDMARK` columns of every transition, and the transition scores
``phi . u`` (:func:`transition_scores`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .feature_names import GEOMETRY, LANDMARK
from .space import DecoderSpace

__all__ = [
    "SdcInput",
    "sdc_inputs",
    "Grounding",
    "object_scores",
    "grounding",
    "landmark_columns",
    "transition_features",
    "transition_scores",
]


@dataclass(frozen=True)
class SdcInput:
    """What the decoder reads of one SDC: its indicator keys and its landmark's content words."""

    indicators: tuple[str, ...]
    landmark: tuple[str, ...]


def sdc_inputs(sdcs) -> list[SdcInput]:
    """:class:`SdcInput` of each SDC (indicators of :meth:`~routekit.follow.features.SdcWords.indicators`, plus
    ``first``, ``last`` and ``nolm``)."""
    from ..features import sdc_words
    from ..lexical import content_words

    out = []
    for k, s in enumerate(sdcs):
        w = sdc_words(s)
        lm = tuple(content_words(list(w.landmark)))
        keys = list(w.indicators())
        if k == 0:
            keys.append("first")
        if k == len(sdcs) - 1:
            keys.append("last")
        if not lm:
            keys.append("nolm")
        out.append(SdcInput(tuple(sorted(set(keys))), lm))
    return out


def _object_grounding(space: DecoderSpace, words: Sequence[str], similarity) -> np.ndarray:
    """Per object: how well the landmark words name it, in [0, 1]: 1 for a shared lemma, else Wu-Palmer
    similarity rescaled from [0.6, 1] to [0, 1] (unrelated nouns score about 0.3-0.6)."""
    if not words:
        return np.zeros(len(space.object_names))
    out = np.zeros(len(space.object_names))
    for k, name in enumerate(space.object_names):
        s = similarity(tuple(words), name)
        out[k] = max(s[1], min(1.0, max(0.0, (s[3] - 0.6) / 0.4)))
    return out


def _lexicon_grounding(space: DecoderSpace, words: Sequence[str], lexicon: dict | None) -> np.ndarray:
    out = np.zeros(len(space.object_names))
    if not words or not lexicon:
        return out
    for k, name in enumerate(space.object_names):
        out[k] = max((lexicon.get((w, name.lower()), 0.0) for w in words), default=0.0)
    return out


@dataclass(frozen=True, eq=False)
class Grounding:
    """One SDC's landmark against the floor, compactly: per roadmap node the best grounding seen (WordNet, near,
    lexicon), the metres to the nearest strongly grounding object; per state the best in front and behind; per
    pair the best along the path. :func:`landmark_columns` spreads it over the transitions."""

    node_g: np.ndarray
    node_near: np.ndarray
    node_lex: np.ndarray
    d_near: np.ndarray
    front: np.ndarray
    back: np.ndarray
    along: np.ndarray
    along_lex: np.ndarray


def object_scores(space: DecoderSpace, inp: SdcInput, *, similarity, lexicon: dict | None = None):
    """Per object of the floor, how well the SDC's landmark words name it: ``(WordNet grounding, lexicon
    association)``, each in [0, 1] (:func:`grounding` spreads them over the floor)."""
    return _object_grounding(space, inp.landmark, similarity), _lexicon_grounding(space, inp.landmark, lexicon)


def grounding(
    space: DecoderSpace,
    inp: SdcInput,
    *,
    similarity,
    lexicon: dict | None = None,
    objects: np.ndarray | None = None,
    scores: tuple | None = None,
) -> Grounding | None:
    """The :class:`Grounding` of one SDC's landmark words (None without landmark words); with ``objects`` (a
    boolean mask over the floor's objects) only those objects ground -- the ones perceived so far, in an unknown
    map. ``scores`` passes :func:`object_scores`' result when the caller has it."""
    if not inp.landmark:
        return None
    ground, lex = scores if scores is not None else object_scores(space, inp, similarity=similarity, lexicon=lexicon)
    if objects is not None:
        ground, lex = ground * objects, lex * objects
    N = space.vis.shape[0]
    if not ground.size:
        z = np.zeros(N)
        return Grounding(
            z,
            z,
            z,
            np.full(N, 30.0),
            np.zeros(space.n_states),
            np.zeros(space.n_states),
            np.zeros(len(space.pair_nodes)),
            np.zeros(len(space.pair_nodes)),
        )
    node_g = (space.vis * ground[None, :]).max(axis=1)
    node_near = (space.near * ground[None, :]).max(axis=1)
    node_lex = (space.vis * lex[None, :]).max(axis=1)
    strong = ground >= 0.5
    d_near = np.where(strong[None, :], space.dist, np.inf).min(axis=1) if strong.any() else np.full(N, np.inf)
    if space.interior_idx.size:
        along = np.maximum.reduceat(node_g[space.interior_idx], space.interior_ptr[:-1])
        along_lex = np.maximum.reduceat(node_lex[space.interior_idx], space.interior_ptr[:-1])
    else:
        along = along_lex = np.zeros(len(space.pair_nodes))
    return Grounding(
        node_g,
        node_near,
        node_lex,
        np.minimum(d_near, 30.0),
        (space.front * ground[None, :]).max(axis=1),
        (space.back * ground[None, :]).max(axis=1),
        along,
        along_lex,
    )


def landmark_columns(space: DecoderSpace, gr: Grounding | None, t: np.ndarray | None = None) -> np.ndarray:
    """The :data:`LANDMARK` columns of transitions ``t`` (default all): ``(len(t), len(LANDMARK))``."""
    t = np.arange(len(space.src)) if t is None else np.asarray(t, dtype=np.int64)
    L = np.zeros((len(t), len(LANDMARK)))
    if gr is None:
        return L
    src_node = space.state_node[space.src[t]]
    dst_node = space.state_node[space.dst[t]]
    L[:, 0] = gr.node_g[dst_node]
    L[:, 1] = gr.node_near[dst_node]
    L[:, 6] = gr.node_lex[dst_node]
    pair = space.pair[t]
    mv = pair >= 0
    L[mv, 2] = gr.along[pair[mv]]
    L[mv, 7] = gr.along_lex[pair[mv]]
    L[:, 3] = gr.front[space.dst[t]]
    L[:, 4] = gr.back[space.dst[t]]
    L[:, 5] = np.clip((gr.d_near[src_node] - gr.d_near[dst_node]) / 10.0, -1.5, 1.5)
    return L


def transition_features(space: DecoderSpace, inp: SdcInput, *, similarity, lexicon: dict | None = None) -> np.ndarray:
    """``phi`` of every transition for one SDC: ``(T, len(FEATURES))`` (module docstring)."""
    gr = grounding(space, inp, similarity=similarity, lexicon=lexicon)
    return np.hstack([space.G, landmark_columns(space, gr)])


def transition_scores(space: DecoderSpace, gr: Grounding | None, u: np.ndarray) -> np.ndarray:
    """``phi . u`` for every transition without building phi (the same sums as
    ``transition_features(...) @ u``, gathered per state and per pair)."""
    out = space.G @ u[: len(GEOMETRY)]
    if gr is None:
        return out
    lu = u[len(GEOMETRY) :]
    state = (
        (lu[0] * gr.node_g + lu[1] * gr.node_near + lu[6] * gr.node_lex)[space.state_node]
        + lu[3] * gr.front
        + lu[4] * gr.back
    )
    pair = np.append(lu[2] * gr.along + lu[7] * gr.along_lex, 0.0)  # index -1: a stay
    d = gr.d_near[space.state_node]
    return out + state[space.dst] + pair[space.pair] + lu[5] * np.clip((d[space.src] - d[space.dst]) / 10.0, -1.5, 1.5)
