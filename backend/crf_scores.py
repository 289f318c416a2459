"""A trained CRF as numpy arrays: per-token state scores (T x L) and the L x L transition matrix.

The CRF paper scores a labelling as the sum of its parts (Section 4.1.1):
``s(x, y) = sum_j s(<y_j, j>) + sum_j s(<y_j, y_j+1, j, j+1>)``. For CRFsuite's
first-order model that is ``sum_j S[j, y_j] + sum_j A[y_j, y_j+1]`` with
``S[j, y]`` the summed weights of token j's attributes for label y and ``A``
the transition weights; there are no start or end weights.

The weights come straight from the model's binary file
(:func:`routekit.segment.crfsuite_model.read_crfsuite_model`: the ``FEAT``
chunk's float64 weights, exactly as the tagger uses them, and the label and
attribute strings from the file's own string tables).

Any CRFsuite model will do: routekit's :class:`~routekit.segment.crf.CrfChunker`,
a fitted ``sklearn_crfsuite.CRF`` (read from the model file it keeps), or a
:class:`~routekit.segment.crf.DictFeatureChunker` wrapping one. Attributes are
either strings (weight 1) or, as sklearn-crfsuite and python-crfsuite take
them, one dict per token (``{"word.lower()": "take", "bias": 1.0}``), which
CRFsuite flattens to ``"word.lower():take"`` with weight 1 and ``"bias"`` with
weight 1.0; a token's state score is then ``sum_a value_a * W[a, y]``.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain, repeat

import numpy as np
import pycrfsuite

from routekit.segment.crfsuite_model import read_crfsuite_model
from routekit.segment.plumbing.errors import ModelError

__all__ = ["CrfArrays", "crf_arrays", "sequence_scores", "viterbi"]

_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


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
        """``S[j, y]`` for one sequence of per-token attributes (unknown attributes weigh nothing, as in CRFsuite).

        Each token's attributes are a list of strings (each of value 1) or anything python-crfsuite takes for
        one item, such as sklearn-crfsuite's feature dict; values multiply the weights.
        """
        n, n_labels = len(attributes), len(self.labels)
        if n == 0:
            return np.zeros((0, n_labels))
        first = attributes[0]
        if not (isinstance(first, (list, tuple)) and all(isinstance(v, str) for v in first)):
            return self._weighted_state_scores(pycrfsuite.ItemSequence(list(attributes)).items())
        unknown = len(self.attribute_index)  # the zero row appended to the weights
        get = self.attribute_index.get
        counts = np.fromiter(map(len, attributes), dtype=np.int64, count=n)
        ids = np.fromiter(
            map(get, chain.from_iterable(attributes), repeat(unknown)), dtype=np.int64, count=int(counts.sum())
        )
        return self._sum_rows(self.state_weights[ids], counts)

    def _weighted_state_scores(self, items: list[dict]) -> np.ndarray:
        unknown = len(self.attribute_index)
        get = self.attribute_index.get
        counts = np.fromiter(map(len, items), dtype=np.int64, count=len(items))
        total = int(counts.sum())
        ids = np.fromiter((get(a, unknown) for item in items for a in item), dtype=np.int64, count=total)
        values = np.fromiter((v for item in items for v in item.values()), dtype=np.float64, count=total)
        return self._sum_rows(self.state_weights[ids] * values[:, None], counts)

    def _sum_rows(self, rows: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """Per token, the sum of its ``counts[j]`` consecutive weight rows."""
        if rows.shape[0] == 0:
            return np.zeros((len(counts), len(self.labels)))
        offsets = np.cumsum(counts) - counts
        out = np.add.reduceat(rows, np.minimum(offsets, rows.shape[0] - 1), axis=0)
        out[counts == 0] = 0.0  # reduceat gives an empty segment its next row
        return out

    def score(self, state: np.ndarray, path) -> float:
        """``s(x, y)`` of label indices ``path`` under ``state`` scores."""
        path = np.asarray(path, dtype=np.int64)
        total = state[np.arange(len(path)), path].sum()
        return float(total + self.transitions[path[:-1], path[1:]].sum())


def _crfsuite_model(model) -> tuple[object, bytes, Callable[[], pycrfsuite.Tagger]]:
    """``(cache token, model bytes, a function opening its tagger)`` of a fitted CRFsuite-backed model."""
    inner = getattr(model, "crf_", None)
    if inner is not None and not hasattr(model, "model_bytes_"):
        return _crfsuite_model(inner)  # a DictFeatureChunker: its fitted sklearn_crfsuite.CRF
    if hasattr(model, "model_bytes_"):  # routekit's CrfChunker
        return model.model_bytes_, model.model_bytes_, lambda: model.tagger_
    modelfile = getattr(model, "modelfile", None)
    if modelfile is not None and hasattr(model, "tagger_"):  # sklearn_crfsuite.CRF keeps its model in a file
        try:
            tagger = model.tagger_
        except (ValueError, OSError) as exc:
            raise ModelError(f"CRFsuite cannot read the CRF's model file: {exc}", path=modelfile.name) from None
        if tagger is None or modelfile.name is None:
            raise ModelError("the sklearn_crfsuite.CRF is not fitted yet: call fit()")
        try:
            with open(modelfile.name, "rb") as fh:
                raw = fh.read()
        except OSError as exc:
            raise ModelError(f"cannot read the CRF's model file: {exc}", path=modelfile.name) from None
        return tagger, raw, lambda: tagger
    if hasattr(model, "fit") and (hasattr(model, "crf") or hasattr(model, "template")):
        raise ModelError(f"this {type(model).__name__} is not fitted yet: call fit()")
    raise TypeError(
        f"not a CRFsuite model: {type(model).__name__} (expected a fitted CrfChunker, "
        "DictFeatureChunker or sklearn_crfsuite.CRF)"
    )


def crf_arrays(model) -> CrfArrays:
    """Read a fitted CRF's weights into arrays.

    ``model`` is a :class:`routekit.segment.crf.CrfChunker`, a fitted ``sklearn_crfsuite.CRF`` or a
    :class:`routekit.segment.crf.DictFeatureChunker`.

    Raises
    ------
    ModelError
        If the model is not fitted, was trained on BIOES tags, or its bytes are not a first-order CRF model
        routekit can read.
    TypeError
        If ``model`` is not a CRFsuite model at all.
    """
    if getattr(model, "tag_scheme", "bio") != "bio":
        raise ModelError(
            f"the map-constrained decoders read BIO models; this one was trained on {model.tag_scheme.upper()} tags"
        )
    token, raw, tagger = _crfsuite_model(model)
    cached = _CACHE.get(model)
    if cached is not None and cached[0] is token:
        return cached[1]
    model_weights = read_crfsuite_model(raw)  # checks every offset it follows first
    try:
        tagger()  # CRFsuite itself must open the bytes too
    except ValueError as exc:
        raise ModelError(f"CRFsuite cannot read the model: {exc}") from None
    arrays = CrfArrays(
        model_weights.labels,
        model_weights.transitions,
        model_weights.dense_state_weights(),
        {a: i for i, a in enumerate(model_weights.attributes)},
    )
    _CACHE[model] = (token, arrays)
    return arrays


def sequence_scores(model, sequence, *, features=None) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``(state, transitions, labels)`` of one sequence: the first three arguments of every decoder.

    ``model`` is anything :func:`crf_arrays` reads. The sequence's attributes come from ``features(sequence)``
    when given (for a bare ``sklearn_crfsuite.CRF``: the user's function from a token sequence to one feature
    dict per token), else from the model's own ``features`` method (``CrfChunker``, ``DictFeatureChunker``).
    Use it as ``constrained_viterbi(*sequence_scores(crf, tokens, features=f), start, go)``.
    """
    arrays = crf_arrays(model)
    if features is None:
        features = getattr(model, "features", None)
        if not callable(features):
            raise TypeError(f"{type(model).__name__} has no feature function: pass features=")
    return arrays.state_scores(features(sequence)), arrays.transitions, arrays.labels


def viterbi(state: np.ndarray, transitions: np.ndarray) -> tuple[np.ndarray, float]:
    """Plain first-order Viterbi: the best label indices and their score (ties go to the lower index, as in
    CRFsuite): :func:`routekit.segment.tagging.batch_viterbi` on one sequence, and the path's score."""
    from routekit.segment.tagging import batch_viterbi

    n = state.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64), 0.0
    path = batch_viterbi(state, transitions, [n])
    return path, float(state[np.arange(n), path].sum() + transitions[path[:-1], path[1:]].sum())
