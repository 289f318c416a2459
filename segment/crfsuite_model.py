"""The weights of a CRFsuite first-order model, read straight from its binary file.

CRFsuite's model (``crf1d_model.c``) holds every feature as (type, source id, destination id, float64 weight) in
its ``FEAT`` chunk, exactly as the tagger uses them (the text dump rounds weights to six decimals, which can flip
near-ties), and its label and attribute strings in two CQDB tables whose backward links map each id to its
string. :func:`read_crfsuite_model` checks the bytes first (:func:`routekit.segment.crf.check_crfsuite_model`:
every offset and id the reader follows lies inside the file) and returns them as arrays.

The CRF paper scores a labelling as the sum of its parts (Section 4.1.1): for CRFsuite's first-order model,
``s(x, y) = sum_j S[j, y_j] + sum_j A[y_j, y_j+1]``, ``S[j, y]`` the summed weights of token ``j``'s attributes
for label ``y`` and ``A`` the transition weights (no start or end weights).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

__all__ = ["CrfsuiteModel", "read_crfsuite_model"]

_FEATURE = np.dtype([("type", "<u4"), ("src", "<u4"), ("dst", "<u4"), ("weight", "<f8")])


@dataclass(frozen=True, eq=False)
class CrfsuiteModel:
    """A first-order CRF's labels, attributes and weights.

    Attributes
    ----------
    labels : tuple of str
        Label of each label id.
    attributes : tuple of str
        Attribute string of each attribute id.
    transitions : ndarray of shape (L, L)
        ``transitions[a, b]``: weight of label ``a`` followed by label ``b``.
    state_indptr, state_labels, state_weights : ndarray
        The state features by attribute, as a CSR matrix: attribute ``a``'s features give label
        ``state_labels[k]`` weight ``state_weights[k]`` for ``k`` in ``state_indptr[a]:state_indptr[a + 1]``.
    n_transition_features : int
        How many (label, label) pairs have a transition feature.
    """

    labels: tuple[str, ...]
    attributes: tuple[str, ...]
    transitions: np.ndarray
    state_indptr: np.ndarray
    state_labels: np.ndarray
    state_weights: np.ndarray
    n_transition_features: int = 0

    @property
    def n_features(self) -> int:
        """State plus transition features the model holds."""
        return int(self.state_weights.size) + self.n_transition_features

    def dense_state_weights(self) -> np.ndarray:
        """``(A + 1, L)`` weights of each (attribute, label) pair; the last row, all zeros, is for unknown attributes."""
        out = np.zeros((len(self.attributes) + 1, len(self.labels)))
        rows = np.repeat(np.arange(len(self.attributes)), np.diff(self.state_indptr))
        out[rows, self.state_labels] = self.state_weights
        return out


def _strings(raw: bytes, offset: int, count: int) -> tuple[str, ...]:
    """The ``count`` strings of the CQDB table at ``offset``, by id (its backward links; ``cqdb.c``)."""
    _chunk_id, _size, _flag, _byteorder, _bwd_size, bwd_offset = struct.unpack_from("<4sIIIII", raw, offset)
    if count == 0:
        return ()
    back = np.frombuffer(raw, dtype="<u4", count=count, offset=offset + bwd_offset).astype(np.int64) + offset
    sizes = np.frombuffer(raw, dtype=np.uint8)[(back + 4)[:, None] + np.arange(4)].astype(np.int64)
    sizes = sizes[:, 0] | (sizes[:, 1] << 8) | (sizes[:, 2] << 16) | (sizes[:, 3] << 24)
    return tuple(raw[s : s + n].decode("utf-8", "surrogateescape") for s, n in zip((back + 8).tolist(), (sizes - 1).tolist()))


def read_crfsuite_model(data: bytes) -> CrfsuiteModel:
    """Read a CRFsuite first-order model's bytes into a :class:`CrfsuiteModel`.

    Raises
    ------
    ModelError
        If the bytes are not a well-formed CRFsuite first-order model.
    """
    from .crf import _CRF_HEADER, check_crfsuite_model  # crf imports this module's reader for its tagger

    check_crfsuite_model(data)
    fields = _CRF_HEADER.unpack_from(data, 0)
    n_labels, n_attrs, off_features, off_labels, off_attrs = fields[5], fields[6], fields[7], fields[8], fields[9]
    n_features = struct.unpack_from("<I", data, off_features + 8)[0]
    feats = np.frombuffer(data, dtype=_FEATURE, count=n_features, offset=off_features + 12)
    state = feats[feats["type"] == 0]
    trans = feats[feats["type"] == 1]
    order = np.argsort(state["src"], kind="stable")
    src = state["src"][order].astype(np.int64)
    indptr = np.zeros(n_attrs + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n_attrs), out=indptr[1:])
    transitions = np.zeros((n_labels, n_labels))
    transitions[trans["src"], trans["dst"]] = trans["weight"]
    return CrfsuiteModel(
        labels=_strings(data, off_labels, n_labels),
        attributes=_strings(data, off_attrs, n_attrs),
        transitions=transitions,
        state_indptr=indptr,
        state_labels=state["dst"][order].astype(np.int64),
        state_weights=state["weight"][order].astype(np.float64),
        n_transition_features=int(trans.size),
    )
