"""Map-constrained decoding: the best BIO labelling that is also a legal path on the map.

The CRF paper's key idea (Section 4.1.2): decode labels and motion together.
Executing a labelling means running ``go(action, pose)`` at the start of every
chunk; a labelling is *legal* when every chunk executes. Three decoders:

* :func:`paper_viterbi` -- Algorithm 4.1 as printed: Viterbi that keeps one
  end position per (token, label) and only accepts moves that execute.
* :func:`constrained_viterbi` -- the exact version: dynamic programming over
  the product of labels and the poses reachable from the start, so the result
  is the highest-scoring legal labelling (and the k best, with ``k``).
* :func:`end_distribution` -- the forward pass over the same product space:
  the probability, among legal labellings, that the robot ends at each place.

Chunks follow BIO as conlleval reads it: a chunk starts at ``B-X``, and at
``I-X`` that follows ``O`` or a tag of another action (so such an ``I-X``
executes ``X``); ``O`` and continuing ``I-X`` tags leave the pose unchanged.

All decoders take per-token state scores ``state`` (T x L), the L x L
``transitions`` and the ``labels`` (from :mod:`routekit.backend.crf_scores`), the
start :class:`~routekit.backend.maps.Pose` and a ``go(action, pose) -> pose | None``
function (:func:`routekit.backend.actions.bind`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from routekit.segment.labels import chunks, split_tag

from .actions import GoFunction
from .maps import Pose

__all__ = [
    "DecodedPath",
    "LabelStructure",
    "PoseTable",
    "paper_viterbi",
    "constrained_viterbi",
    "end_distribution",
    "execute_tags",
]

_NEG = -np.inf


@dataclass(frozen=True)
class DecodedPath:
    """A decoded labelling: its tags, its score ``s(x, y)``, and the pose it ends in (None if it cannot execute)."""

    tags: tuple[str, ...]
    score: float
    end: Pose | None


@dataclass(frozen=True, eq=False)
class LabelStructure:
    """Which tag transitions start a chunk, and the action each tag executes.

    ``action[y]`` is the index (into ``actions``) of tag y's action, -1 for ``O``;
    ``starts[a, b]`` is True when tag b after tag a starts a new chunk;
    ``starts_first[b]`` the same for the first token.
    """

    tags: tuple[str, ...]
    actions: tuple[str, ...]
    action: np.ndarray
    starts: np.ndarray
    starts_first: np.ndarray
    o_index: int = -1

    @classmethod
    def of(cls, tags: Sequence[str]) -> LabelStructure:
        """The structure of a tag inventory (built once per inventory: every decoder call asks for it)."""
        return _label_structure(tuple(tags))

    @classmethod
    def _build(cls, tags: tuple[str, ...]) -> LabelStructure:
        parts = [split_tag(t) for t in tags]
        actions = tuple(sorted({a for _, a in parts if a is not None}))
        index = {a: i for i, a in enumerate(actions)}
        action = np.array([index[a] if a is not None else -1 for _, a in parts], dtype=np.int64)
        is_b = np.array([p == "B" for p, _ in parts])
        is_i = np.array([p == "I" for p, _ in parts])
        # b starts a chunk after a: b is B-X, or b is I-X and a is not a tag of X
        starts = is_b[None, :] | (is_i[None, :] & (action[:, None] != action[None, :]))
        o_index = tags.index("O") if "O" in tags else -1
        return cls(tuple(tags), actions, action, starts, is_b | is_i, o_index)


@lru_cache(maxsize=64)
def _label_structure(tags: tuple[str, ...]) -> LabelStructure:
    return LabelStructure._build(tags)


class PoseTable:
    """Poses met while decoding, with ``rows(p)[a]``: the pose ``go(actions[a], poses[p])`` leads to (-1: cannot).

    Rows are computed lazily, the first time a search reaches a pose, so decoding on a large map touches only
    the poses it needs; one table serves every instruction on a map. :attr:`next` completes the table over
    everything reachable from the poses added so far (breadth-first).
    """

    _UNKNOWN = -2

    def __init__(self, go: GoFunction, actions: Sequence[str]):
        self.go = go
        self.actions = tuple(actions)
        self.poses: list[Pose] = []
        self.index: dict[Pose, int] = {}
        self._rows = np.full((64, len(self.actions)), self._UNKNOWN, dtype=np.int64)
        self._done = np.zeros(64, dtype=bool)

    def add(self, start: Pose) -> int:
        """Index of ``start`` (interned if new)."""
        i = self.index.get(start)
        if i is None:
            i = self.index[start] = len(self.poses)
            self.poses.append(start)
            if i >= len(self._done):
                grow = len(self._done)
                self._rows = np.vstack([self._rows, np.full((grow, len(self.actions)), self._UNKNOWN, dtype=np.int64)])
                self._done = np.concatenate([self._done, np.zeros(grow, dtype=bool)])
        return i

    def rows(self, indices) -> np.ndarray:
        """Successor rows of the poses ``indices`` (computed on first use): shape ``indices.shape + (A,)``."""
        indices = np.asarray(indices, dtype=np.int64)
        rows = self._rows[indices]
        if (rows != self._UNKNOWN).all():  # every row already computed: one gather
            return rows
        if not self._done[indices].all():
            for p in np.unique(indices[~self._done[indices]]).tolist():
                pose = self.poses[p]
                row = []
                for a in self.actions:
                    nxt = self.go(a, pose)
                    row.append(-1 if nxt is None else self.add(nxt))
                self._rows[p] = row
                self._done[p] = True
        return self._rows[indices]

    @property
    def next(self) -> np.ndarray:
        """The complete table over every pose reachable from those added: ``next[p, a]``."""
        while not self._done[: len(self.poses)].all():
            self.rows(np.flatnonzero(~self._done[: len(self.poses)]))
        return self._rows[: len(self.poses)].copy()


def _table(go: GoFunction, structure: LabelStructure, table: PoseTable | None) -> PoseTable:
    if table is None:
        return PoseTable(go, structure.actions)
    if table.actions != structure.actions:
        raise ValueError("pose table was built for other actions than these labels")
    return table


def execute_tags(tags: Sequence[str], start: Pose, go: GoFunction) -> Pose | None:
    """Run ``go`` at every chunk start of ``tags``; the end pose, or None if a chunk cannot execute."""
    pose = start
    for c in chunks(tags):
        pose = go(c.label, pose)
        if pose is None:
            return None
    return pose


def paper_viterbi(
    state: np.ndarray,
    transitions: np.ndarray,
    labels: Sequence[str],
    start: Pose,
    go: GoFunction,
    *,
    table: PoseTable | None = None,
) -> DecodedPath | None:
    """Algorithm 4.1 of the CRF paper (DECODE PATH): Viterbi keeping one end position per (token, label).

    For each token j and label y it keeps the best-scoring predecessor whose
    move executes (``cost > bestc and end != null``) and only that
    predecessor's end pose. This is the paper's greedy approximation: when the
    best prefix into (j, y) ends where later chunks cannot execute, a
    lower-scoring prefix whose end would have let them is already forgotten,
    so the decoder can return a worse legal path than the best, or none at all
    (None) although legal labellings exist. :func:`constrained_viterbi` is exact.

    Two readings of the printed pseudocode: ``go`` is applied wherever a new
    chunk starts (by BIO, including the first token; as printed, ``node[0][y].end``
    is the start pose and the first action would never run), and the end
    stored for (j+1, y) is the winning predecessor's (as printed, ``end`` is
    overwritten by every predecessor tried).
    """
    s = LabelStructure.of(labels)
    table = _table(go, s, table)
    p0 = table.add(start)
    n, n_labels = state.shape
    if n == 0:
        return DecodedPath((), 0.0, start)
    cols = np.arange(n_labels)
    act0 = np.maximum(s.action, 0)
    # token 0: go at every chunk start
    end = np.where(s.starts_first, table.rows(p0)[act0], p0)
    cost = np.where(end >= 0, state[0], _NEG)
    back = np.zeros((n, n_labels), dtype=np.int64)
    for j in range(1, n):
        prev_end = end
        cand_end = np.where(s.starts, table.rows(np.maximum(prev_end, 0))[:, act0], prev_end[:, None])
        cand_end = np.where(prev_end[:, None] >= 0, cand_end, -1)
        cand = np.where(cand_end >= 0, cost[:, None] + transitions, _NEG)
        best = cand.argmax(axis=0)
        cost = cand[best, cols] + state[j]
        end = np.where(np.isfinite(cost), cand_end[best, cols], -1)
        back[j] = best
    if not np.isfinite(cost).any():
        return None
    last = int(cost.argmax())
    path = [last]
    for j in range(n - 1, 0, -1):
        path.append(int(back[j, path[-1]]))
    path.reverse()
    return DecodedPath(tuple(labels[k] for k in path), float(cost[last]), table.poses[int(end[last])])


def _backward_bound(state: np.ndarray, transitions: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    """``bound[t, y]``: best score of tokens t+1.. given tag y at t, ignoring the map (an upper bound); the
    map-free Viterbi labelling, read forward off the backward pointers (Viterbi run right to left); and the
    pointers, ``pointer[t][y]``: the tag at t+1 of that best completion."""
    n, n_labels = state.shape
    bound = np.zeros((n, n_labels))
    pointer = np.zeros((n, n_labels), dtype=np.int64)
    ahead = np.empty(n_labels)
    work = np.empty((n_labels, n_labels))
    rows = np.arange(n_labels)
    for t in range(n - 2, -1, -1):
        np.add(state[t + 1], bound[t + 1], out=ahead)
        np.add(transitions, ahead, out=work)
        best = work.argmax(axis=1)
        pointer[t] = best
        bound[t] = work[rows, best]
    pointer = pointer[:-1].tolist()
    y = int((state[0] + bound[0]).argmax())
    path = [y]
    for row in pointer:
        y = row[y]
        path.append(y)
    return bound, np.array(path, dtype=np.int64), pointer


def _path_score(state: np.ndarray, transitions: np.ndarray, path: np.ndarray) -> float:
    return float(state[np.arange(len(path)), path].sum() + transitions[path[:-1], path[1:]].sum())


def _run(path: np.ndarray, s: LabelStructure, table: PoseTable, p0: int) -> tuple[int, int | None]:
    """Execute tag indices on the pose table: ``(end pose index, None)`` or ``(pose reached, token of the first
    chunk that cannot execute)``."""
    pose = p0
    prev = -1
    for t, y in enumerate(path.tolist()):
        start = s.starts_first[y] if prev < 0 else s.starts[prev, y]
        if start:
            q = int(table.rows(pose)[s.action[y]])
            if q < 0:
                return pose, t
            pose = q
        prev = y
    return pose, None


@lru_cache(maxsize=64)
def _tag_of(s: LabelStructure) -> dict:
    """``(action index, "B" or "I") -> tag index`` of a label structure."""
    return {(s.action[y], s.tags[y][0]): y for y in range(len(s.tags)) if s.action[y] >= 0}


def _repaired_score(path: np.ndarray, failed_at: int, state, transitions, s: LabelStructure, table, p0: int):
    """Score of a legal labelling close to ``path``: each chunk that cannot execute is relabelled with the
    best-scoring action that can (keeping its B/I shape), or with O; None if the labels have neither."""
    path = path.copy()
    tag_of = _tag_of(s)
    positions = np.arange(len(path))
    while failed_at is not None:
        pose, t = _run(path[:failed_at], s, table, p0)[0], failed_at
        end = t + 1
        while end < len(path) and not s.starts[path[end - 1], path[end]] and s.action[path[end]] >= 0:
            end += 1
        row = table.rows(pose)
        trials = []
        for a in range(len(s.actions)):
            if row[a] < 0:
                continue
            trial = path.copy()
            for j in range(t, end):
                y = tag_of.get((a, "B" if j == t else "I"), tag_of.get((a, "I")))
                if y is None:
                    break
                trial[j] = y
            else:
                trials.append(trial)
        if trials:  # all relabellings scored at once; the first best, as a strict > over them would keep
            trials = np.array(trials)
            scores = state[positions, trials].sum(axis=1) + transitions[trials[:, :-1], trials[:, 1:]].sum(axis=1)
            best = trials[int(scores.argmax())]
        else:
            if s.o_index < 0:
                return None
            best = path.copy()
            best[t:end] = s.o_index
        path = best
        _, failed_at = _run(path, s, table, p0)
    return _path_score(state, transitions, path)


def constrained_viterbi(
    state: np.ndarray,
    transitions: np.ndarray,
    labels: Sequence[str],
    start: Pose,
    go: GoFunction,
    *,
    k: int = 1,
    table: PoseTable | None = None,
    prune: bool = True,
) -> list[DecodedPath]:
    """The k highest-scoring legal labellings, best first, each with its end pose (exact).

    Dynamic programming over product states (pose, tag) for the poses
    reachable from ``start``: a tag that starts a chunk moves the pose by
    ``go``; any other tag keeps it. A product state keeps its k best prefixes.
    Every returned labelling executes on the map; scores are sorted and the
    labellings distinct. An empty list means no legal labelling exists.

    With ``k=1`` and ``prune`` two exact shortcuts apply. If the map-free
    Viterbi labelling is legal it is returned at once (no legal labelling can
    score higher). Otherwise the search drops product states that cannot beat
    a legal labelling already known -- the free labelling with each chunk that
    cannot execute relabelled by the best-scoring action that can, or ``O``:
    a state's score plus the best map-free completion (the backward Viterbi
    scores) bounds every legal completion from above, so the pruning never
    loses the optimum. The same bound ends the search early: once the best
    kept state's map-free completion (read off the backward pointers)
    executes from its pose, that prefix and completion are the best legal
    labelling, since no other state's bound exceeds it.

    Examples
    --------
    >>> import numpy as np
    >>> from routekit.backend.maps import Pose
    >>> tags = ["O", "B-GHL1", "B-GHR1"]
    >>> go = lambda a, p: Pose("X", 180) if a == "GHL1" else None   # only left turns exist here
    >>> state = np.array([[0.0, 1.0, 2.0]])                           # the CRF prefers B-GHR1
    >>> [(p.tags, p.end) for p in constrained_viterbi(state, np.zeros((3, 3)), tags, Pose("S", 90), go, k=2)]
    [(('B-GHL1',), Pose(place='X', heading=180.0)), (('O',), Pose(place='S', heading=90.0))]
    """
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    s = LabelStructure.of(labels)
    table = _table(go, s, table)
    p0 = table.add(start)
    n = state.shape[0]
    if n == 0:
        return [DecodedPath((), 0.0, start)]
    bound, pointer, lower, check_at = None, None, _NEG, -1
    if k == 1 and prune:
        bound, free, pointer = _backward_bound(state, transitions)
        end, failed_at = _run(free, s, table, p0)
        if failed_at is None:
            # the best labelling of all is legal, so it is the best legal one
            return [
                DecodedPath(tuple(labels[y] for y in free), _path_score(state, transitions, free), table.poses[end])
            ]
        # a legal labelling to prune against: the free path with every tag from its first failing chunk on set to O
        known = _repaired_score(free, failed_at, state, transitions, s, table, p0)
        if known is not None:
            lower, check_at = known - 1e-7 * max(1.0, abs(known)), failed_at  # first token to try the early exit
        else:
            bound = None
    lattice = _lattice(state, transitions, s, table, bound, lower)
    kept, early = _forward(lattice, p0, k, pointer, check_at)
    if early is not None:
        r, tail, q = early
        path = _backtrack(kept, r) + tail
        return [
            DecodedPath(
                tuple(labels[y] for y in path),
                _path_score(state, transitions, np.array(path, dtype=np.int64)),
                table.poses[q],
            )
        ]
    if len(kept) < n or kept[-1][0].size == 0:
        return []
    return _best_labellings(kept, labels, table, k)


@dataclass(frozen=True, eq=False)
class _Lattice:
    """The product space (pose, tag) :func:`constrained_viterbi` searches, and what a step in it adds to a score.

    ``ahead[t, y]`` is token t's state score plus, when pruning, the best map-free completion of tag y at t (the
    backward bound); a kept state's score includes its tag's completion, so step t adds ``transitions[a, b] +
    ahead[t, b]`` and swaps the completion of a for that of b (``behind``): :meth:`step`, precomputed for all
    steps at once (``steps``) unless that is too large. Without pruning ``lower`` is -inf and nothing is dropped.
    """

    structure: LabelStructure
    table: PoseTable
    act0: np.ndarray
    transitions: np.ndarray
    ahead: np.ndarray
    behind: np.ndarray
    steps: np.ndarray | None
    starts_list: list
    lower: float
    pruned: bool

    def step(self, t: int) -> np.ndarray:
        """``step[a, b]``: what tag b at token t after tag a at t-1 adds to a kept score."""
        return self.steps[t - 1] if self.steps is not None else self.transitions - self.behind[t - 1] + self.ahead[t]


def _lattice(
    state, transitions, s: LabelStructure, table: PoseTable, bound: np.ndarray | None, lower: float
) -> _Lattice:
    """Build the lattice of :func:`constrained_viterbi` (``bound``: the backward bound, or None: no pruning)."""
    n, n_labels = state.shape
    act0 = np.maximum(s.action, 0)
    ahead = state + bound if bound is not None else state  # score plus best free completion
    behind = bound[:-1, :, None] if bound is not None else np.zeros((n - 1, 1, 1))
    steps = transitions - behind + ahead[1:, None, :] if n * n_labels * n_labels <= 1 << 22 else None
    starts_list = s.starts.tolist()
    return _Lattice(s, table, act0, transitions, ahead, behind, steps, starts_list, lower, bound is not None)


def _forward(lattice: _Lattice, p0: int, k: int, pointer: list | None, check_at: int) -> tuple[list, tuple | None]:
    """The forward pass: per token, the kept product states as parallel arrays ``(pose, tag, score, predecessor
    row)`` (-1 at t=0), each state keeping its k best prefixes; returns them and, if the exact early exit fired,
    ``(row in the last kept step, tags of the free completion, end pose)``."""
    n = lattice.ahead.shape[0]
    kept = [_first_states(lattice, p0)]
    for t in range(1, n):
        if kept[-1][0].size == 0:
            break
        dst, tags, total, src = _extend(lattice, kept[-1], t, k)
        kept.append((dst, tags, total, src))
        if t == check_at and tags.size:
            # the best kept state's score plus its free completion bounds every legal labelling: if that
            # completion executes, the state's prefix and it are the best legal labelling (exact early exit)
            r = int(total.argmax())
            tail, q, failed_at = _free_completion(lattice, pointer, int(dst[r]), int(tags[r]), t)
            if failed_at is None:
                return kept, (r, tail, q)
            check_at = failed_at
    return kept, None


def _first_states(lattice: _Lattice, p0: int) -> tuple:
    """Token 0's kept states: every tag whose chunk (if it starts one) executes from the start pose."""
    s = lattice.structure
    pose = np.where(s.starts_first, lattice.table.rows(p0)[lattice.act0], p0)
    ok = pose >= 0
    if lattice.pruned:
        ok &= lattice.ahead[0] >= lattice.lower
    tag = np.flatnonzero(ok)
    return pose[tag], tag, lattice.ahead[0][tag], np.full(tag.size, -1, dtype=np.int64)


def _extend(lattice: _Lattice, last: tuple, t: int, k: int) -> tuple:
    """Token t's kept states from token t-1's (``last``): every legal successor that can still beat the known
    legal labelling, then the k best of each product state (pose, tag)."""
    ppose, ptag, pscore, _ = last
    n_labels = lattice.ahead.shape[1]
    # candidate c = (kept state c // L, tag c % L): its pose, and its score plus the best free completion
    dst = np.where(lattice.structure.starts[ptag], lattice.table.rows(ppose)[:, lattice.act0], ppose[:, None]).ravel()
    total = (pscore[:, None] + lattice.step(t)[ptag]).ravel()
    ok = dst >= 0
    if lattice.pruned:
        ok &= total >= lattice.lower
    idx = ok.nonzero()[0]
    src, tags = np.divmod(idx, n_labels)
    dst = dst[idx]
    total = total[idx]
    if idx.size > 1 and ptag.size > 1:  # keep the k best candidates of each product state (pose, tag);
        # from a single kept state every candidate has its own tag, so each product state has one
        keep = _k_best_per_state(dst * n_labels + tags, total, k)
        src, tags, dst, total = src[keep], tags[keep], dst[keep], total[keep]
    return dst, tags, total, src


def _k_best_per_state(key: np.ndarray, total: np.ndarray, k: int) -> np.ndarray:
    """Indices of the k highest ``total`` of each ``key`` (a product state), ties to the earlier candidate."""
    order = np.lexsort((-total, key))
    key_sorted = key[order]
    first = np.empty(key_sorted.size, dtype=bool)
    first[0] = True
    np.not_equal(key_sorted[1:], key_sorted[:-1], out=first[1:])
    if k == 1:
        return order[first]
    group_start = np.maximum.accumulate(np.where(first, np.arange(key_sorted.size), 0))
    return order[(np.arange(key_sorted.size) - group_start) < k]


def _free_completion(lattice: _Lattice, pointer: list, q: int, y: int, t: int) -> tuple[list[int], int, int | None]:
    """The map-free best completion of tag ``y`` at token ``t`` (read off the backward pointers), executed from
    pose ``q``: ``(its tags, end pose, None)``, or ``(tags up to there, -1, token of the first chunk that cannot
    execute)``."""
    tail = []
    for j in range(t + 1, lattice.ahead.shape[0]):
        nxt = pointer[j - 1][y]
        if lattice.starts_list[y][nxt]:
            q = int(lattice.table.rows(q)[lattice.act0[nxt]])
            if q < 0:
                return tail, q, j
        y = nxt
        tail.append(y)
    return tail, q, None


def _best_labellings(kept: list, labels: Sequence[str], table: PoseTable, k: int) -> list[DecodedPath]:
    """The k best-scoring prefixes kept at the last token, best first (ties: the earlier kept row), read back."""
    fpose, _, fscore, _ = kept[-1]
    out = []
    for row in np.argsort(-fscore, kind="stable")[:k]:
        path = _backtrack(kept, int(row))
        out.append(DecodedPath(tuple(labels[y] for y in path), float(fscore[row]), table.poses[int(fpose[row])]))
    return out


def _backtrack(kept: list, r: int) -> list[int]:
    """Tag indices of the prefix ending in row ``r`` of the last kept step, read back through the predecessors."""
    path = []
    for t in range(len(kept) - 1, -1, -1):
        path.append(int(kept[t][1][r]))
        r = int(kept[t][3][r])
    path.reverse()
    return path


def end_distribution(
    state: np.ndarray,
    transitions: np.ndarray,
    labels: Sequence[str],
    start: Pose,
    go: GoFunction,
    *,
    table: PoseTable | None = None,
) -> tuple[dict[str, float], float]:
    """Where the robot is likely to end: ``({place: P(end there | x, legal)}, P(legal | x))``.

    The forward algorithm over the same product space as
    :func:`constrained_viterbi`, in log space: the mass of legal labellings
    ending at each pose, normalised by the mass of all legal labellings;
    ``P(legal | x)`` divides that by the CRF's partition function over every
    labelling. Places with zero probability are left out.
    """
    s = LabelStructure.of(labels)
    table = _table(go, s, table)
    p0 = table.add(start)
    nxt = table.next  # the forward pass spans every reachable pose
    n, n_labels = state.shape
    n_poses = len(table.poses)
    act0 = np.maximum(s.action, 0)
    alpha = np.full((n_poses, n_labels), _NEG)
    pose0 = np.where(s.starts_first, nxt[p0, act0], p0)
    ok = pose0 >= 0
    alpha[pose0[ok], np.flatnonzero(ok)] = state[0][ok]
    # moves[q, a, b]: pose after tag b follows tag a at pose q
    for t in range(1, n):
        new = np.full((n_poses, n_labels), _NEG)
        live = np.flatnonzero(np.isfinite(alpha).any(axis=1))
        for q in live:
            dst = np.where(s.starts, nxt[q, act0][None, :], q)  # (L, L): [prev tag, tag]
            val = alpha[q][:, None] + transitions + state[t][None, :]
            good = (dst >= 0) & np.isfinite(val)
            d, b = dst[good], np.broadcast_to(np.arange(n_labels)[None, :], dst.shape)[good]
            np.logaddexp.at(new, (d, b), val[good])
        alpha = new
    per_pose = np.logaddexp.reduce(alpha, axis=1)
    log_legal = np.logaddexp.reduce(per_pose)
    # the CRF's partition function over all labellings (map-free forward pass)
    free = state[0].copy()
    for t in range(1, n):
        free = np.logaddexp.reduce(free[:, None] + transitions, axis=0) + state[t]
    log_z = np.logaddexp.reduce(free)
    if not np.isfinite(log_legal):
        return {}, 0.0
    places: dict[str, float] = {}
    for p in np.flatnonzero(np.isfinite(per_pose)):
        place = table.poses[p].place
        places[place] = places.get(place, 0.0) + float(np.exp(per_pose[p] - log_legal))
    ordered = dict(sorted(places.items(), key=lambda kv: -kv[1]))
    return ordered, float(np.exp(log_legal - log_z))
