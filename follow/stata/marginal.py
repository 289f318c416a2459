"""The global decoder's chain summed over alignments: forward-backward and expected features.

The decoder scores a path through its :class:`~routekit.follow.stata.space.DecoderSpace` as the sum over SDCs of
``phi(t_k, k) . u_k`` (:mod:`routekit.follow.stata.decoder`). Read as a conditional random field over the chain of
(SDC, state), with the alignment of SDCs to segments latent (Kollar, Tellex & Roy 2010's discriminative model; the
standard latent-variable CRF), the probability that a direction ends in its goal region sums over every path::

    p(goal | words) = Z_goal / Z,   Z = sum over paths of exp(score),   Z_goal = the same over paths ending in goal

and the gradient of ``log p(goal | words)`` in ``u_k`` is ``E[phi_k | goal] - E[phi_k]``: the expected features of
SDC ``k`` over the paths that end in the goal minus those over all paths (:func:`goal_gradient`). Both come from
one forward pass and two backward passes in log space (:func:`forward_backward`), vectorised over the transitions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .feature_names import LANDMARK

__all__ = ["forward_backward", "expected_features", "goal_gradient", "log_normalise_by_source"]


def _group_lse(
    values: np.ndarray, order: np.ndarray | None, starts: np.ndarray, counts: np.ndarray, n: int
) -> np.ndarray:
    """log-sum-exp of ``values`` within groups (``order`` sorts them by group; ``starts``/``counts`` per group);
    ``-inf`` for an empty group or one of ``-inf`` alone."""
    v = values if order is None else values[order]
    out = np.full(n, -np.inf)
    nz = counts > 0
    if not v.size:
        return out
    m = np.full(n, -np.inf)
    m[nz] = np.maximum.reduceat(v, starts[nz])
    safe = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.exp(v - np.repeat(safe, counts))
        s = np.zeros(n)
        s[nz] = np.add.reduceat(e, starts[nz])
        out = np.where(s > 0, safe + np.log(np.where(s > 0, s, 1.0)), -np.inf)
    return out


def _src_groups(space):
    """Transitions grouped by source state (``src`` is built in state order, so the groups are runs)."""
    cache = getattr(space, "_src_groups", None)
    if cache is None:
        counts = np.bincount(space.src, minlength=space.n_states)
        if np.any(np.diff(space.src) < 0):
            order = np.argsort(space.src, kind="stable")
        else:
            order = None
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        cache = (order, starts, counts)
        object.__setattr__(space, "_src_groups", cache)
    return cache


def forward_backward(
    space, scores: Sequence[np.ndarray], start_states: Sequence[int], final: np.ndarray | None = None
) -> tuple[float, float, list, list]:
    """``(log Z, log Z_goal, marginals, goal marginals)``: per SDC ``k`` the probability of each transition under
    all paths from ``start_states`` and under the paths that end in ``final`` (a mask over states; ``None``: every
    state, and then both halves agree). ``log Z_goal`` is ``-inf`` when no path reaches ``final``."""
    S = space.n_states
    a = np.full(S, -np.inf)
    a[np.asarray(start_states, dtype=np.int64)] = 0.0
    alphas = [a]
    for sc in scores:
        a = _group_lse(a[space.src] + sc, space.order, space.group_start, space.dst_counts, S)
        alphas.append(a)
    logz = _lse(alphas[-1])
    order, starts, counts = _src_groups(space)
    out = []
    for end in (None, final):
        b = np.zeros(S) if end is None else np.where(end, 0.0, -np.inf)
        lz = logz if end is None else _lse(alphas[-1] + b)
        mus = [None] * len(scores)
        if not np.isfinite(lz):
            out.append((lz, [np.zeros(len(space.src)) for _ in scores]))
            continue
        for k in range(len(scores) - 1, -1, -1):
            joint = alphas[k][space.src] + scores[k] + b[space.dst]
            with np.errstate(invalid="ignore"):
                mus[k] = np.exp(joint - lz)
            mus[k][~np.isfinite(joint)] = 0.0
            b = _group_lse(scores[k] + b[space.dst], order, starts, counts, S)
        out.append((lz, mus))
    return logz, out[1][0], out[0][1], out[1][1]


def _lse(v: np.ndarray) -> float:
    m = np.max(v) if v.size else -np.inf
    if not np.isfinite(m):
        return -np.inf
    return float(m + np.log(np.exp(v - m).sum()))


def expected_features(space, gr, mu: np.ndarray) -> np.ndarray:
    """``sum_t mu[t] phi(t)`` over the features of one SDC (the geometry block ``space.G``, then
    :data:`~routekit.follow.stata.feature_names.LANDMARK`, in its order) whose landmark grounds as ``gr``
    (:class:`~routekit.follow.stata.grounding.Grounding` or None), without building phi: the geometry block as
    ``G^T mu``, the landmark block from the marginals gathered per arrival state and per path."""
    n_geometry = space.G.shape[1]
    out = np.zeros(n_geometry + len(LANDMARK))
    gt = getattr(space, "_G_T", None)
    if gt is None:
        gt = np.ascontiguousarray(space.G.T)
        object.__setattr__(space, "_G_T", gt)
    out[:n_geometry] = gt @ mu
    if gr is None:
        return out
    m_dst = np.bincount(space.dst, weights=mu, minlength=space.n_states)
    m_node = np.bincount(space.state_node, weights=m_dst, minlength=len(gr.node_g))
    mv = space.pair >= 0
    m_pair = np.bincount(space.pair[mv], weights=mu[mv], minlength=len(gr.along))
    base = n_geometry
    out[base + 0] = m_node @ gr.node_g
    out[base + 1] = m_node @ gr.node_near
    out[base + 6] = m_node @ gr.node_lex
    out[base + 2] = m_pair @ gr.along
    out[base + 7] = m_pair @ gr.along_lex
    out[base + 3] = m_dst @ gr.front
    out[base + 4] = m_dst @ gr.back
    d = gr.d_near[space.state_node]
    out[base + 5] = mu @ np.clip((d[space.src] - d[space.dst]) / 10.0, -1.5, 1.5)
    return out


def goal_gradient(space, scores, groundings, start_states, final) -> tuple[float, list[np.ndarray]]:
    """``(log p(goal | words), [d log p / d u_k for each SDC])`` (module docstring); the gradient is zero and the
    log-probability ``-inf`` when no path reaches the goal."""
    logz, logz_goal, mu, mu_goal = forward_backward(space, scores, start_states, final)
    if not np.isfinite(logz_goal):
        return -np.inf, [np.zeros(space.G.shape[1] + len(LANDMARK)) for _ in scores]
    # expected features are linear in the marginals: one pass over their difference
    grads = [expected_features(space, gr, mg - m) for gr, m, mg in zip(groundings, mu, mu_goal)]
    return logz_goal - logz, grads


def log_normalise_by_source(space, scores: np.ndarray) -> np.ndarray:
    """``scores`` minus their log-sum-exp over the transitions that leave the same state: a log-probability of
    each transition given where it starts (a locally normalised factor)."""
    order, starts, counts = _src_groups(space)
    lse = _group_lse(scores, order, starts, counts, space.n_states)
    return scores - lse[space.src]
