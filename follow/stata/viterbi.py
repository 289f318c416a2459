"""Exact inference over the global decoder's chain of (SDC, state): Viterbi (:func:`viterbi`, one SDC at a time by
:func:`viterbi_step`) and the k best paths by list Viterbi (:func:`kbest`); ``final`` restricts the last state (the
goal region, in training).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .space import DecoderSpace

__all__ = ["Decoded", "forward", "viterbi_step", "backtrack", "best_end", "best_state", "viterbi", "kbest"]


@dataclass(frozen=True)
class Decoded:
    """One decoded path: the transitions chosen (one per SDC), their states, the score, and per SDC its segment
    of roadmap nodes."""

    score: float
    start_state: int
    transitions: tuple[int, ...]
    states: tuple[int, ...]
    segments: tuple[tuple[str, ...], ...]
    start: str
    start_heading: float
    end: str


def _decoded(space: DecoderSpace, score: float, transitions: Sequence[int]) -> Decoded:
    transitions = tuple(int(t) for t in transitions)
    states = tuple(int(space.dst[t]) for t in transitions)
    s0 = int(space.src[transitions[0]])
    return Decoded(
        float(score),
        s0,
        transitions,
        states,
        tuple(space.path_of(t) for t in transitions),
        space.place_of_state(s0),
        float(space.state_heading[s0]),
        space.place_of_state(states[-1]),
    )


def forward(space: DecoderSpace, scores: Sequence[np.ndarray], start_states: Sequence[int]):
    """Viterbi's forward pass: the best score into every state after the last SDC and each step's back-pointers
    (the transition that reached each state; ties to the lower transition index)."""
    V = np.full(space.n_states, -np.inf)
    V[np.asarray(start_states, dtype=np.int64)] = 0.0
    backs = []
    for sc in scores:
        V, arg = viterbi_step(space, V, sc)
        backs.append(arg)
    return V, backs


def viterbi_step(space: DecoderSpace, V: np.ndarray, sc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One SDC of Viterbi's forward pass: from the best score ``V`` into every state, the best score into every
    state after a transition scored ``sc`` and the transition that reached it (-1 for none; ties to the lower
    transition index)."""
    S = space.n_states
    order, starts, counts = space.order, space.group_start, space.dst_counts
    nonempty = counts > 0
    cand = (V[space.src] + sc)[order]
    best = np.full(S, -np.inf)
    best[nonempty] = np.maximum.reduceat(cand, starts[nonempty])
    arg = np.full(S, -1, dtype=np.int64)
    hit = np.flatnonzero(np.isfinite(cand) & (cand == np.repeat(best, counts)))
    grp, first = np.unique(space.dst[order[hit]], return_index=True)
    arg[grp] = order[hit[first]]
    return best, arg


def backtrack(space: DecoderSpace, V, backs, s: int) -> Decoded:
    path = []
    end = s
    for arg in reversed(backs):
        t = int(arg[s])
        path.append(t)
        s = int(space.src[t])
    path.reverse()
    return _decoded(space, float(V[end]), path)


def best_end(space: DecoderSpace, scores: Sequence[np.ndarray], start_states) -> int:
    """The end state of the best path (Viterbi's forward pass only)."""
    V = np.full(space.n_states, -np.inf)
    V[np.asarray(start_states, dtype=np.int64)] = 0.0
    for sc in scores:
        V, _ = viterbi_step(space, V, sc)
    return int(np.argmax(V))


def best_state(V, final=None, final_bonus=None) -> int:
    total = V if final_bonus is None else V + final_bonus
    if final is not None:
        total = np.where(final, total, -np.inf)
    s = int(np.argmax(total))
    if not np.isfinite(total[s]):
        raise ValueError("no path reaches the final states")
    return s


def viterbi(
    space: DecoderSpace,
    scores: Sequence[np.ndarray],
    start_states: Sequence[int],
    *,
    final: np.ndarray | None = None,
    final_bonus: np.ndarray | None = None,
) -> Decoded:
    """The best path: ``scores[k][t]`` is transition ``t``'s score for SDC ``k``; the path starts in one of
    ``start_states`` (each at no cost) and, with ``final`` (a boolean mask over states), ends in one of those;
    ``final_bonus`` (per state) is added at the end (loss-augmented decoding; the returned score leaves it out).
    Ties go to the lower index."""
    V, backs = forward(space, scores, start_states)
    return backtrack(space, V, backs, best_state(V, final, final_bonus))


def kbest(
    space: DecoderSpace,
    scores: Sequence[np.ndarray],
    start_states: Sequence[int],
    k: int,
    *,
    final: np.ndarray | None = None,
) -> list[Decoded]:
    """The ``k`` best paths (list Viterbi: the ``k`` best partial paths into every state after every SDC), best
    first; ties go to the lower transition indices."""
    S = space.n_states
    V = np.full((S, k), -np.inf)
    V[np.asarray(start_states, dtype=np.int64), 0] = 0.0
    backs = []
    for sc in scores:
        cand = V[space.src] + sc[:, None]  # (T, k)
        t_idx = np.repeat(np.arange(len(space.src)), k)
        r_idx = np.tile(np.arange(k), len(space.src))
        c = cand.ravel()
        d = space.dst[t_idx]
        keep = np.isfinite(c)
        c, d, t_idx, r_idx = c[keep], d[keep], t_idx[keep], r_idx[keep]
        o = np.lexsort((r_idx, t_idx, -c, d))
        c, d, t_idx, r_idx = c[o], d[o], t_idx[o], r_idx[o]
        first = np.searchsorted(d, np.arange(S))
        rank = np.arange(len(d)) - first[d]
        sel = rank < k
        newV = np.full((S, k), -np.inf)
        bt = np.full((S, k), -1, dtype=np.int64)
        br = np.full((S, k), -1, dtype=np.int64)
        newV[d[sel], rank[sel]] = c[sel]
        bt[d[sel], rank[sel]] = t_idx[sel]
        br[d[sel], rank[sel]] = r_idx[sel]
        backs.append((bt, br))
        V = newV
    flat = V.copy()
    if final is not None:
        flat[~final] = -np.inf
    cells = [(float(flat[s, r]), s, r) for s in range(S) for r in range(k) if np.isfinite(flat[s, r])]
    cells.sort(key=lambda x: (-x[0], x[1], x[2]))
    out = []
    for score, s, r in cells[:k]:
        path = []
        for bt, br in reversed(backs):
            t = int(bt[s, r])
            path.append(t)
            s, r = int(space.src[t]), int(br[s, r])
        path.reverse()
        out.append(_decoded(space, score, path))
    return out
