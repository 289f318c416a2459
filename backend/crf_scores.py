"""A trained CRF as numpy arrays: per-token state scores (T x L) and the L x L transition matrix.

The CRF paper scores a labelling as the sum of its parts (Section 4.1.1):
``s(x, y) = sum_j s(<y_j, j>) + sum_j s(<y_j, y_j+1, j, j+1>)``. For CRFsuite's
first-order model that is ``sum_j S[j, y_j] + sum_j A[y_j, y_j+1]`` with
``S[j, y]`` the summed weights of token j's attributes for label y and ``A``
the transition weights; there are no start or end weights.

The weights come straight from the model: the ``FEAT`` chunk of CRFsuite's
binary model file holds every feature as (type, source id, destination id,
float64 weight), exactly as the tagger uses them (the text dump rounds to six
decimals, which can flip near-ties). Attribute and label ids are mapped to
strings through the dump.
"""

from __future__ import annotations

import struct
import weakref
from dataclasses import dataclass

import numpy as np

from routekit.segment.errors import ModelError

__all__ = ["CrfArrays", "crf_arrays", "viterbi"]

_CACHE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_FEATURE = np.dtype([("type", "<u4"), ("src", "<u4"), ("dst", "<u4"), ("weight", "<f8")])


@dataclass(frozen=True, eq=False)
class CrfArrays:
    """The weights of a first-order CRF.

    Attributes
    ----------
    labels : tuple of str
        Label of each index (CRFsuite's label ids).
    transitions : ndarray of shape (L, L)
        ``transitions[a, b]``: weight of label ``a`` followed by label ``b``.
    state_weights : ndarray of shape (A + 1, L)
        Weight of each (attribute, label) pair; the last row, all zeros, stands for unknown attributes.
    attribute_index : dict
        Attribute string to row of ``state_weights``.
    """

    labels: tuple[str, ...]
    transitions: np.ndarray
    state_weights: np.ndarray
    attribute_index: dict

    def state_scores(self, attributes) -> np.ndarray:
        """``S[j, y]`` for one sequence of attribute lists (unknown attributes weigh nothing, as in CRFsuite)."""
        n, n_labels = len(attributes), len(self.labels)
        if n == 0:
            return np.zeros((0, n_labels))
        unknown = len(self.attribute_index)  # the zero row appended to the weights
        get = self.attribute_index.get
        counts = np.fromiter(map(len, attributes), dtype=np.int64, count=n)
        ids = np.fromiter((get(a, unknown) for attrs in attributes for a in attrs), dtype=np.int64,
                          count=int(counts.sum()))
        if ids.size == 0:
            return np.zeros((n, n_labels))
        offsets = np.cumsum(counts) - counts
        out = np.add.reduceat(self.state_weights[ids], np.minimum(offsets, ids.size - 1), axis=0)
        out[counts == 0] = 0.0  # reduceat gives an empty segment its next row
        return out

    def score(self, state: np.ndarray, path) -> float:
        """``s(x, y)`` of label indices ``path`` under ``state`` scores."""
        path = np.asarray(path, dtype=np.int64)
        total = state[np.arange(len(path)), path].sum()
        return float(total + self.transitions[path[:-1], path[1:]].sum())


def crf_arrays(model) -> CrfArrays:
    """Read a fitted :class:`routekit.segment.crf.CrfChunker`'s weights into arrays.

    Raises
    ------
    ModelError
        If the CRFsuite model bytes are not a first-order CRF model routekit can read.
    """
    cached = _CACHE.get(model)
    if cached is not None and cached[0] is model.model_bytes_:
        return cached[1]
    raw = model.model_bytes_
    try:
        magic, _size, kind, _version, _nf, n_labels, n_attrs, off_features = struct.unpack_from("<4sI4sIIIII", raw, 0)
        chunk, _chunk_size, n_features = struct.unpack_from("<4sII", raw, off_features)
    except struct.error:
        raise ModelError("CRFsuite model too short to hold a header") from None
    if magic != b"lCRF" or kind != b"FOMC" or chunk != b"FEAT":
        raise ModelError("not a CRFsuite first-order CRF model")
    feats = np.frombuffer(raw, dtype=_FEATURE, count=n_features, offset=off_features + 12)
    info = model.tagger_.info()
    label_of = {int(i): lab for lab, i in info.labels.items()}
    labels = tuple(label_of[i] for i in range(n_labels))
    attr_of = {int(i): a for a, i in info.attributes.items()}
    state = feats[feats["type"] == 0]
    trans = feats[feats["type"] == 1]
    weights = np.zeros((n_attrs + 1, n_labels))  # the last row weighs attributes the model has never seen
    weights[state["src"], state["dst"]] = state["weight"]
    transitions = np.zeros((n_labels, n_labels))
    transitions[trans["src"], trans["dst"]] = trans["weight"]
    arrays = CrfArrays(labels, transitions, weights, {attr_of[i]: i for i in range(n_attrs)})
    _CACHE[model] = (raw, arrays)
    return arrays


def viterbi(state: np.ndarray, transitions: np.ndarray) -> tuple[np.ndarray, float]:
    """Plain first-order Viterbi: the best label indices and their score (ties go to the lower index)."""
    n, n_labels = state.shape
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0.0
    delta = state[0].copy()
    back = np.zeros((n, n_labels), dtype=np.int64)
    for t in range(1, n):
        cand = delta[:, None] + transitions
        back[t] = cand.argmax(axis=0)
        delta = cand[back[t], np.arange(n_labels)] + state[t]
    path = np.zeros(n, dtype=np.int64)
    path[-1] = int(delta.argmax())
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return path, float(delta.max())
