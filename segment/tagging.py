"""CRFsuite's Viterbi tagging over a template's attributes, without building the attribute strings.

CRFsuite's tagger takes each token's attribute strings, looks each one up in the model's attribute table and
sums the weights of its features (``crf1dt_state_score``), then runs Viterbi (``crf1dc_viterbi``). Building those
strings and handing them over costs routekit more than CRFsuite's own work. :class:`TemplateTagger` gives the
same labels from the column values instead:

* at construction, every model attribute is parsed back into the template feature and the column values that
  produce it (all parses when a value may contain the template's literal text: each tuple of values whose join is
  a model attribute must find it), and each column's values are numbered;
* at tagging, each token's value in each column the template reads is looked up once (one ``dict`` lookup per
  token and column, not per attribute), and each template line becomes integer operations over the whole batch:
  a gather per offset and a ``searchsorted`` per further macro give the attribute id of every token at once;
* the state scores ``S[j, y]`` add the attributes' weights in CRFsuite's order (template order, unknown
  attributes skipped), so every float is the one CRFsuite computes;
* Viterbi runs over a batch of sentences at once, sorted by length, one ``(n, L, L)`` step per position, ties
  going to the lowest label id as in ``crf1dc_viterbi``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import repeat

import numpy as np

from .crfsuite_model import CrfsuiteModel
from .features import Template, _padded_columns

__all__ = ["TemplateTagger", "batch_viterbi"]

_DENSE_LEVEL = 1 << 20
"""A line's (prefix, next value) pairs are looked up in a table when there are at most this many, else searched."""


def _parses(rest: str, literals: Sequence[str]) -> list[tuple[str, ...]]:
    """Every tuple ``(v1, ..., vk)`` with ``v1 + literals[0] + v2 + ... + vk + literals[-1] == rest``.

    Examples
    --------
    >>> _parses("a/b/c", ["/", ""])
    [('a', 'b/c'), ('a/b', 'c')]
    >>> _parses("x!", ["!"])
    [('x',)]
    """
    if len(literals) == 1:
        lit = literals[0]
        return [(rest[: len(rest) - len(lit)],)] if rest.endswith(lit) else []
    lit, out = literals[0], []
    if lit:
        p = rest.find(lit)
        while p >= 0:
            out += [(rest[:p],) + tail for tail in _parses(rest[p + len(lit) :], literals[1:])]
            p = rest.find(lit, p + 1)
    else:
        for p in range(len(rest) + 1):
            out += [(rest[:p],) + tail for tail in _parses(rest[p:], literals[1:])]
    return out


def _parse_all(aids: list[int], rests: list[str], literals: Sequence[str]) -> list[tuple[int, tuple[str, ...]]]:
    """``(attribute id, values)`` for every parse of each attribute's text after its line's prefix.

    When the literals between the macros are one single-character separator (``/``) that a text holds as often,
    its one parse is a ``split``; any other text goes through :func:`_parses`.

    Examples
    --------
    >>> _parse_all([7, 8], ["NN/DT", "1/2/VB"], ["/", ""])
    [(7, ('NN', 'DT')), (8, ('1', '2/VB')), (8, ('1/2', 'VB'))]
    """
    inner, last = literals[:-1], literals[-1]
    sep = inner[0]
    if len(sep) != 1 or any(lit != sep for lit in inner):  # a longer one could overlap itself
        return [(a, v) for a, r in zip(aids, rests) for v in _parses(r, literals)]
    out = []
    k = len(inner)
    for a, r in zip(aids, rests):
        if last:
            if not r.endswith(last):
                continue
            body = r[: len(r) - len(last)]
        else:
            body = r
        if body.count(sep) == k:
            out.append((a, tuple(body.split(sep))))
        else:
            out += [(a, v) for v in _parses(r, literals)]
    return out


@dataclass(frozen=True, eq=False)
class _Line:
    """One template line compiled against a model: how to turn its columns' value ids into attribute ids."""

    macros: tuple[tuple[int, object], ...]  # (offset, column)
    first: np.ndarray  # value id of the first macro's column -> prefix index (or attribute id), -1 if none
    levels: tuple[tuple[np.ndarray, int, bool], ...]  # (sorted keys of the next prefix or a table of them,
    # size of its column's numbering, whether a table)
    attribute: np.ndarray  # index of the full tuple -> attribute id (identity for a one-macro line)
    constant: int = -1  # attribute id of a line without macros (-1: not in the model)


class TemplateTagger:
    """Viterbi labels of a template's attributes under a CRFsuite model, equal to CRFsuite's own.

    Parameters
    ----------
    template : Template
        The compiled template the model was trained with.
    model : CrfsuiteModel
        The model's weights (:func:`routekit.segment.crfsuite_model.read_crfsuite_model`).
    max_dense : int, default 2**25
        Keep the state weights as a dense ``(A + 1) x L`` array (faster) when it has at most this many cells
        (256 MB); else sum them from the model's sparse rows.

    Examples
    --------
    >>> from routekit.segment.crf import CrfChunker
    >>> crf = CrfChunker(max_iterations=20).fit([["go", "left"], ["enter"]], [["B-GHL1", "I-GHL1"], ["B-EDSZ"]])
    >>> crf.tagging_.tag([(["go", "left"], ()), (["enter"], ())])
    [['B-GHL1', 'I-GHL1'], ['B-EDSZ']]
    """

    def __init__(self, template: Template, model: CrfsuiteModel, *, max_dense: int = 1 << 25):
        self.template = template
        self.model = model
        self.labels = np.array(model.labels, dtype=object)
        plan = template._plan
        numbering: dict = {col: {} for col in template.columns}
        by_name: dict = {}
        for index, (prefix, _parts) in enumerate(plan[0]):
            by_name.setdefault(prefix.partition("=")[0], []).append(index)
        named: dict = {}  # the attribute ids under each feature name (the text before the first "=")
        for aid, attr in enumerate(model.attributes):
            named.setdefault(attr.partition("=")[0], []).append(aid)
        found: list = []  # per line: (value ids of each macro, attribute ids)
        for prefix, parts in plan[0]:
            aids = [a for a in named.get(prefix.partition("=")[0], ()) if model.attributes[a].startswith(prefix)]
            rests = [model.attributes[a][len(prefix) :] for a in aids]
            literals = [lit for _, _, lit in parts]
            if len(parts) == 1:  # one value per attribute: no parsing
                lit = literals[0]
                keep = [k for k, r in enumerate(rests) if r.endswith(lit)]
                values = [[rests[k][: len(rests[k]) - len(lit)] for k in keep]]
                aids = [aids[k] for k in keep]
            elif parts:
                parsed = _parse_all(aids, rests, literals)
                aids = [a for a, _ in parsed]
                values = [list(col) for col in zip(*(v for _, v in parsed))] or [[] for _ in parts]
            else:
                values = []
            ids = []
            for (_, col, _), vals in zip(parts, values):
                number = numbering[col]
                ids.append(np.array([number.setdefault(v, len(number)) for v in vals], dtype=np.int64))
            found.append((ids, np.array(aids, dtype=np.int64)))
        self.numbering = numbering
        self.lines = tuple(self._compile(parts, found[i]) for i, (_, parts) in enumerate(plan[0]))
        dense = (len(model.attributes) + 1) * len(model.labels) <= max_dense
        self._dense = model.dense_state_weights() if dense else None

    def _compile(self, parts, found) -> _Line:
        macros = tuple((off, col) for off, col, _ in parts)
        columns, aids = found
        if not macros:
            return _Line(macros, np.zeros(0, np.int64), (), np.zeros(0, np.int64), int(aids[0]) if aids.size else -1)
        sizes = [len(self.numbering[col]) for _, col in macros]
        first = np.full(sizes[0] + 1, -1, dtype=np.int64)  # the extra last slot is for values the model never saw
        if not aids.size:
            return _Line(macros, first, (), np.zeros(0, np.int64))
        tuples = np.stack(columns, axis=1)
        uniq, index = np.unique(tuples[:, 0], return_inverse=True)
        first[uniq] = np.arange(uniq.size)
        levels = []
        for k in range(1, len(macros)):
            keys = index * sizes[k] + tuples[:, k]
            n_keys = (int(index.max()) + 1) * sizes[k]
            uniq, index = np.unique(keys, return_inverse=True)
            if n_keys <= _DENSE_LEVEL:  # few prefixes times few values (POS n-grams): a table, not a search
                table = np.full(n_keys, -1, dtype=np.int64)
                table[uniq] = np.arange(uniq.size)
                levels.append((table, sizes[k], True))
            else:
                levels.append((uniq, sizes[k], False))
        attribute = np.full(uniq.size, -1, dtype=np.int64)
        attribute[index] = aids  # one attribute per value tuple: the string their join makes
        return _Line(macros, first, tuple(levels), attribute)

    def attribute_ids(self, sequences) -> tuple[np.ndarray, list[int]]:
        """``(ids, lengths)``: the model attribute id of each token (rows) and template line (columns), -1 if unknown."""
        columns, real, lengths = _padded_columns(self.template, sequences)
        total = real.size
        ids = np.full((total, len(self.lines)), -1, dtype=np.int64)
        if total == 0:
            return ids, lengths
        value_ids = {}
        for col, values in columns.items():
            numbering = self.numbering[col]
            unknown = len(numbering)
            value_ids[col] = np.fromiter(map(numbering.get, values, repeat(unknown)), dtype=np.int64, count=len(values))
        for f, line in enumerate(self.lines):
            if not line.macros:
                ids[:, f] = line.constant
                continue
            (off, col), rest = line.macros[0], line.macros[1:]
            q = line.first[value_ids[col][real + off]]
            for (off, col), (keys, size, dense) in zip(rest, line.levels):
                v = value_ids[col][real + off]
                ok = (q >= 0) & (v < size)
                key = np.where(ok, q * size + v, 0)
                if dense:
                    q = np.where(ok, keys[key], -1)
                else:
                    pos = np.minimum(np.searchsorted(keys, key), keys.size - 1)
                    q = np.where(ok & (keys[pos] == key), pos, -1)
            ids[:, f] = np.where(q >= 0, line.attribute[q], -1)
        return ids, lengths

    def state_scores(self, ids: np.ndarray) -> np.ndarray:
        """``S[j, y]``: for each token (row of ``ids``), its known attributes' weights added in template order, from 0.

        That is CRFsuite's order, so every float is the one its tagger computes (adding a label's zero weight
        changes nothing). With the dense ``(A + 1, L)`` weights (unknown attributes read the zero last row): one
        row gather and one addition per template line; for a model too large for them, one ``bincount`` over every
        (token, label, weight) triple, token by token and attribute by attribute.
        """
        n_tokens, n_labels = ids.shape[0], len(self.model.labels)
        if self._dense is not None:
            rows = np.where(ids >= 0, ids, self._dense.shape[0] - 1).T.copy()
            state = np.zeros((n_tokens, n_labels))
            gathered = np.empty_like(state)
            for f in range(rows.shape[0]):
                np.take(self._dense, rows[f], axis=0, out=gathered)
                state += gathered
            return state
        flat = ids.ravel()
        known = np.flatnonzero(flat >= 0)
        a = flat[known]
        indptr = self.model.state_indptr
        starts, counts = indptr[a], indptr[a + 1] - indptr[a]
        n = int(counts.sum())
        if n == 0:
            return np.zeros((n_tokens, n_labels))
        k = np.repeat(starts - (np.cumsum(counts) - counts), counts) + np.arange(n)
        cell = np.repeat(known // ids.shape[1] * n_labels, counts) + self.model.state_labels[k]
        return np.bincount(cell, weights=self.model.state_weights[k], minlength=n_tokens * n_labels).reshape(
            n_tokens, n_labels
        )

    def tag(self, sequences, *, batch: int = 4096) -> list[list[str]]:
        """Viterbi labels of each ``(tokens, extra_columns)``, ``batch`` sequences at a time."""
        sequences = list(sequences)
        out: list[list[str]] = []
        for b in range(0, len(sequences), batch):
            ids, lengths = self.attribute_ids(sequences[b : b + batch])
            paths = batch_viterbi(self.state_scores(ids), self.model.transitions, lengths)
            names = self.labels[paths].tolist()
            pos = 0
            for n in lengths:
                out.append(names[pos : pos + n])
                pos += n
        return out


def batch_viterbi(state: np.ndarray, transitions: np.ndarray, lengths: Sequence[int]) -> np.ndarray:
    """Best label ids of many sequences at once; ``state`` holds their rows end to end (``lengths`` each).

    The recursion of ``crf1dc_viterbi``: ``delta[t, j] = max_i (delta[t-1, i] + A[i, j]) + S[t, j]``, the first
    ``i`` reaching the maximum kept, the last label the first maximum of ``delta[T-1]``; sequences are sorted by
    length so that step ``t`` works on one prefix of them. The forward pass keeps only the maxima; the
    backward pass recomputes, for the one label chosen at ``t``, the same sums and takes their first maximum,
    which is the back-pointer CRFsuite stores.

    Examples
    --------
    >>> batch_viterbi(np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.array([[0.0, -5.0], [0.0, 0.0]]), [2, 1])
    array([0, 0, 0])
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    n_labels = transitions.shape[0]
    path = np.zeros(state.shape[0], dtype=np.int64)
    if state.shape[0] == 0:
        return path
    starts = np.cumsum(lengths) - lengths
    order = np.argsort(-lengths, kind="stable")
    order = order[lengths[order] > 0]
    lens, first = lengths[order], starts[order]
    active = np.searchsorted(-lens, -np.arange(int(lens[0])), side="left")  # sequences longer than t: a prefix
    deltas = [state[first].T.copy()]  # delta[t] of the sequences longer than t, as (L, n): label by label
    for t in range(1, int(lens[0])):
        n = int(active[t])
        prev = deltas[-1]
        best = np.add.outer(transitions[0], prev[0, :n])  # [j, b]: from label 0 to j
        step = np.empty_like(best)
        for i in range(1, n_labels):  # max over i, one (L, n) pass each: no (n, L, L) temporary
            np.add.outer(transitions[i], prev[i, :n], out=step)
            np.maximum(best, step, out=best)
        best += state[first[:n] + t].T
        deltas.append(best)
    cur = np.zeros(order.size, dtype=np.int64)
    for t in range(int(lens[0]) - 1, -1, -1):
        n = int(active[t])
        ending = np.flatnonzero(lens[:n] == t + 1)
        cur[ending] = deltas[t][:, ending].argmax(axis=0)
        path[first[:n] + t] = cur[:n]
        if t:  # the first i reaching max_i (delta[t-1, i] + A[i, y_t]), as crf1dc_viterbi's strict > keeps it
            cur[:n] = (deltas[t - 1][:, :n] + transitions[:, cur[:n]]).argmax(axis=0)
    return path
