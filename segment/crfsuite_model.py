"""The weights of a CRFsuite first-order model, read straight from its binary file.

CRFsuite's model (``crf1d_model.c``) holds every feature as (type, source id, destination id, float64 weight) in
its ``FEAT`` chunk, exactly as the tagger uses them (the text dump rounds weights to six decimals, which can flip
near-ties), and its label and attribute strings in two CQDB tables whose backward links map each id to its
string. :func:`read_crfsuite_model` checks the bytes first (:func:`check_crfsuite_model`:
every offset and id the reader follows lies inside the file) and returns them as arrays.

The CRF paper scores a labelling as the sum of its parts (Section 4.1.1): for CRFsuite's first-order model,
``s(x, y) = sum_j S[j, y_j] + sum_j A[y_j, y_j+1]``, ``S[j, y]`` the summed weights of token ``j``'s attributes
for label ``y`` and ``A`` the transition weights (no start or end weights).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .plumbing.errors import ModelError

__all__ = ["CrfsuiteModel", "check_crfsuite_model", "read_crfsuite_model"]

_FEATURE = np.dtype([("type", "<u4"), ("src", "<u4"), ("dst", "<u4"), ("weight", "<f8")])


# -- CRFsuite model bytes -------------------------------------------------
# CRFsuite's C code trusts its model file: a count, offset or string it reads is used unchecked, so a 0-label,
# truncated or forged model makes the tagger divide by zero, loop forever or read outside the buffer and kill the
# process. routekit therefore checks every structure the tagger reads (the layout of crf1d_model.c and cqdb.c:
# file header, FEAT, LFRF, AFRF and the two CQDB string tables) before CRFsuite sees the bytes.
_CRF_HEADER = struct.Struct("<4sI4sIIIIIIIII")
_CQDB_HEADER = struct.Struct("<4sIIIII")
_CQDB_DATA = _CQDB_HEADER.size + 256 * 8  # first key/value record, after the header and the 256 table refs
_CQDB_BYTEORDER = 0x62445371


def _u32_at(buf: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Little-endian uint32 at each (possibly unaligned) byte offset of ``buf`` (offsets already bounds-checked)."""
    b = buf[offsets[:, None] + np.arange(4)].astype(np.uint64)
    return b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16) | (b[:, 3] << 24)


def _check_records(chunk: np.ndarray, offsets: np.ndarray, n_items: int, what: str) -> None:
    """CQDB key/value records (int32 id, uint32 size, NUL-terminated string) at ``offsets`` inside ``chunk``."""
    offsets = offsets.astype(np.int64)
    if offsets.size == 0:
        return
    if offsets.min() < _CQDB_DATA or offsets.max() + 8 > chunk.size:
        raise ModelError(f"corrupt CRFsuite model: a {what} record lies outside its table")
    ids = _u32_at(chunk, offsets)
    sizes = _u32_at(chunk, offsets + 4).astype(np.int64)
    if (ids >= n_items).any():
        raise ModelError(f"corrupt CRFsuite model: a {what} id is out of range")
    ends = offsets + 8 + sizes
    if (sizes < 1).any() or ends.max() > chunk.size or (chunk[ends - 1] != 0).any():
        raise ModelError(f"corrupt CRFsuite model: a {what} string is not terminated inside its table")


def _check_cqdb(raw: np.ndarray, offset: int, n_items: int, what: str) -> None:
    """A CQDB string table (cqdb.c): header, 256 open-addressing hash tables, the id-to-string back links."""
    if not _CRF_HEADER.size <= offset <= raw.size - _CQDB_DATA:
        raise ModelError(f"corrupt CRFsuite model: the {what} table lies outside the file")
    chunk_id, size, _flag, byteorder, bwd_size, bwd_offset = _CQDB_HEADER.unpack_from(raw, offset)
    if chunk_id != b"CQDB" or byteorder != _CQDB_BYTEORDER or not _CQDB_DATA <= size <= raw.size - offset:
        raise ModelError(f"corrupt CRFsuite model: bad {what} table header")
    chunk = raw[offset : offset + size]
    refs = np.frombuffer(chunk, dtype="<u4", count=512, offset=_CQDB_HEADER.size).reshape(256, 2).astype(np.int64)
    used = refs[:, 0] != 0
    start, n = refs[used, 0], refs[used, 1]
    if (refs[~used, 1] != 0).any() or (n < 1).any() or (start < _CQDB_DATA).any() or (start + 8 * n > size).any():
        raise ModelError(f"corrupt CRFsuite model: a {what} hash table lies outside its table")
    for table_start, table_size in refs[used]:
        buckets = np.frombuffer(chunk, dtype="<u4", count=2 * int(table_size), offset=int(table_start))[1::2]
        if buckets.all():  # a lookup of an absent string would probe forever
            raise ModelError(f"corrupt CRFsuite model: a {what} hash table has no free bucket")
        _check_records(chunk, buckets[buckets != 0], n_items, what)
    if n_items:
        if bwd_offset == 0 or bwd_size < n_items or not _CQDB_DATA <= bwd_offset <= size - 4 * n_items:
            raise ModelError(f"corrupt CRFsuite model: the {what} table cannot map ids back to strings")
        back = np.frombuffer(chunk, dtype="<u4", count=n_items, offset=int(bwd_offset))
        _check_records(chunk, back, n_items, what)


def _check_refs(raw: np.ndarray, offset: int, chunk_id: bytes, n_items: int, n_features: int, what: str) -> None:
    """A feature-reference chunk (LFRF or AFRF): for each label or attribute, a count and that many feature ids."""
    if not _CRF_HEADER.size <= offset <= raw.size - 12 or offset % 4:
        raise ModelError(f"corrupt CRFsuite model: the {what} references lie outside the file")
    cid, _size, num = struct.unpack_from("<4sII", raw, offset)
    if cid != chunk_id or num < n_items or offset + 12 + 4 * n_items > raw.size:
        raise ModelError(f"corrupt CRFsuite model: bad {what} reference chunk")
    words = np.frombuffer(raw, dtype="<u4", count=raw.size // 4).astype(np.int64)
    starts = np.frombuffer(raw, dtype="<u4", count=n_items, offset=offset + 12).astype(np.int64)
    if n_items == 0:
        return
    if (starts % 4).any() or starts.min() < _CRF_HEADER.size or starts.max() + 4 > words.size * 4:
        raise ModelError(f"corrupt CRFsuite model: a {what} reference lies outside the file")
    counts = words[starts // 4]
    if (starts // 4 + 1 + counts > words.size).any():
        raise ModelError(f"corrupt CRFsuite model: a {what} reference runs past the end of the file")
    total = int(counts.sum())
    if total:
        first = np.repeat(starts // 4 + 1 - (np.cumsum(counts) - counts), counts)
        fids = words[first + np.arange(total)]
        if fids.max() >= n_features:
            raise ModelError(f"corrupt CRFsuite model: a {what} reference names a feature that does not exist")


def check_crfsuite_model(data: bytes) -> None:
    """Check that CRFsuite bytes are a first-order CRF model the tagger can read without leaving its buffer.

    Raises
    ------
    ModelError
        Saying what is wrong (no labels, an offset outside the file, an unterminated string...).

    Examples
    --------
    >>> check_crfsuite_model(b"lCRF")
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ModelError: not a CRFsuite model: 4 bytes, shorter than its 48-byte header
    """
    raw = np.frombuffer(data, dtype=np.uint8)
    if raw.size < _CRF_HEADER.size:
        raise ModelError(f"not a CRFsuite model: {raw.size} bytes, shorter than its {_CRF_HEADER.size}-byte header")
    (
        magic,
        size,
        kind,
        version,
        _nf,
        n_labels,
        n_attrs,
        off_features,
        off_labels,
        off_attrs,
        off_labelrefs,
        off_attrrefs,
    ) = _CRF_HEADER.unpack_from(data, 0)
    if magic != b"lCRF" or kind != b"FOMC" or version != 100:
        raise ModelError("not a CRFsuite first-order CRF model (wrong magic, type or version)")
    if size != raw.size:
        raise ModelError(f"corrupt CRFsuite model: the header says {size} bytes, the model has {raw.size}")
    if n_labels == 0:
        raise ModelError("the model has no labels (was it trained on an empty corpus?)")
    if not _CRF_HEADER.size <= off_features <= raw.size - 12:
        raise ModelError("corrupt CRFsuite model: the feature table lies outside the file")
    chunk_id, _chunk_size, n_features = struct.unpack_from("<4sII", data, off_features)
    if chunk_id != b"FEAT" or off_features + 12 + 20 * n_features > raw.size:
        raise ModelError("corrupt CRFsuite model: bad feature table")
    feats = np.frombuffer(
        data,
        dtype=[("type", "<u4"), ("src", "<u4"), ("dst", "<u4"), ("weight", "<f8")],
        count=n_features,
        offset=off_features + 12,
    )
    state = feats["type"] == 0
    if (
        (feats["type"] > 1)
        | (feats["dst"] >= n_labels)
        | (state & (feats["src"] >= n_attrs))
        | (~state & (feats["src"] >= n_labels))
    ).any() or not np.isfinite(feats["weight"]).all():
        raise ModelError("corrupt CRFsuite model: a feature names an attribute or label that does not exist")
    _check_refs(raw, off_labelrefs, b"LFRF", n_labels, n_features, "label")
    _check_refs(raw, off_attrrefs, b"AFRF", n_attrs, n_features, "attribute")
    _check_cqdb(raw, off_labels, n_labels, "label")
    _check_cqdb(raw, off_attrs, n_attrs, "attribute")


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
    return tuple(
        raw[s : s + n].decode("utf-8", "surrogateescape") for s, n in zip((back + 8).tolist(), (sizes - 1).tolist())
    )


def read_crfsuite_model(data: bytes) -> CrfsuiteModel:
    """Read a CRFsuite first-order model's bytes into a :class:`CrfsuiteModel`.

    Raises
    ------
    ModelError
        If the bytes are not a well-formed CRFsuite first-order model.
    """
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
