"""A linear-chain CRF chunker: CRFsuite (python-crfsuite) behind a scikit-learn estimator.

The CRF paper (Section 4.1.3) trains its chunker as a CRF, maximising
``sum_i log P(y_i | x_i)`` with ``P(y|x) = exp(s(x,y)) / sum_y' exp(s(x,y'))``,
where ``s`` sums the weights of node and transition parts (its Table 1). The
paper used CRF++; routekit uses CRFsuite, which fits the same model (L-BFGS
with L1/L2 regularisation by default; ``l2sgd``, ``ap``, ``pa`` and ``arow``
are also selectable) and is far faster.

Like sklearn-crfsuite's ``CRF``: the constructor only stores its arguments,
:meth:`CrfChunker.fit` returns ``self``, fitted attributes end in ``_``, and
the estimator pickles (as the CRFsuite model's bytes, never the C handle).
:meth:`save` / :meth:`load` use routekit's own model file instead of pickle.

:class:`DictFeatureChunker` brings your own CRF instead: an ``sklearn_crfsuite.CRF``
over your own dict-feature function, usable wherever routekit takes a front end
(cross-validation, ``compare``, the map-constrained decoders).
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import sys
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import pycrfsuite
from sklearn.base import BaseEstimator, clone

from .crfsuite_model import _CRF_HEADER, check_crfsuite_model, read_crfsuite_model
from .features import PRESETS, Template, compile_template
from .labels import from_bioes, to_bioes
from .model_file import MODEL_FORMAT_VERSION, MODEL_MAGIC, read_model_file
from .plumbing.atomic_write import atomic_output
from .plumbing.errors import ModelError, ParameterError
from .tagging import TemplateTagger

__all__ = [
    "CrfChunker",
    "DictFeatureChunker",
    "as_columns",
    "check_crfsuite_model",
    "model_size",
    "MODEL_MAGIC",
    "MODEL_FORMAT_VERSION",
]

ALGORITHMS = ("lbfgs", "l2sgd", "ap", "pa", "arow")
TAG_SCHEMES = ("bio", "bioes")


def as_columns(sequence) -> tuple[list[str], list[list[str]]]:
    """Split one input sequence into its tokens and its extra columns.

    A sequence is a list of tokens (``["take", "the", "first", "right"]``) or a
    list of per-token tuples whose first item is the token and the rest are
    further columns (``[("He", "PRP"), ("ran", "VBD")]``).
    """
    if not sequence:
        return [], []
    first = sequence[0]
    if isinstance(first, str):
        return list(sequence), []
    cols = list(zip(*sequence))
    return list(cols[0]), [list(c) for c in cols[1:]]


def model_size(data: bytes) -> dict[str, int]:
    """``{"features", "labels", "attributes"}``: how many of each a CRFsuite model holds (its header and FEAT chunk).

    ``features`` counts the (attribute, label) state features and the transition features that training kept.
    """
    check_crfsuite_model(data)
    fields = _CRF_HEADER.unpack_from(data, 0)
    n_features = struct.unpack_from("<I", data, fields[7] + 8)[0]
    return {"features": int(n_features), "labels": int(fields[5]), "attributes": int(fields[6])}


class _ProgressTrainer(pycrfsuite.Trainer):
    """A CRFsuite trainer that reports every tenth iteration's loss on stderr (never stdout)."""

    every = 10
    _iteration = 0

    def message(self, s):
        if s.startswith("***** Iteration #"):
            self._iteration = int(s.split("#")[1].split()[0])
        elif s.startswith("Loss: ") and (self._iteration == 1 or self._iteration % self.every == 0):
            print(f"  crf: iteration {self._iteration} loss {float(s[6:]):.2f}", file=sys.stderr, flush=True)
        elif s.startswith("Total seconds required for training"):
            print(f"  crf: done after {self._iteration} iterations", file=sys.stderr, flush=True)


class CrfChunker(BaseEstimator):
    """BIO chunker: a first-order linear-chain CRF over CRF++-style feature templates.

    Parameters
    ----------
    template : str or sequence of str, default "paper"
        A preset name (``"paper"``: the CRF paper's Table 2; ``"rich"``;
        ``"conll"``; ``"conll-rich"``) or template lines (see :mod:`routekit.segment.features`).
    algorithm : {"lbfgs", "l2sgd", "ap", "pa", "arow"}, default "lbfgs"
        CRFsuite's training algorithm.
    c1, c2 : float, default 0.1 and 0.1
        L1 and L2 regularisation (``lbfgs``; ``l2sgd`` uses ``c2``). The
        defaults won a small 6-fold sweep on the office corpus (docs/front-end.md); for
        CoNLL-2000 ``routekit segment conll`` uses c1=0, c2=1.
    max_iterations : int or None, default 200
        Stop after this many iterations; None runs to CRFsuite's convergence
        test (with ``c1 > 0``, OWL-QN then takes thousands of iterations).
    min_freq : float, default 0
        Drop features seen fewer times than this.
    all_possible_transitions, all_possible_states : bool, default False
        CRFsuite's ``feature.possible_*`` switches.
    tag_scheme : {"bio", "bioes"}, default "bio"
        The tags CRFsuite is trained on. ``"bioes"`` trains on :func:`~routekit.segment.labels.to_bioes` of the
        BIO tags, so that a transition sees a chunk's last token; :meth:`predict` and :meth:`predict_marginals`
        still speak BIO (marginals of ``S-X`` and ``B-X`` add up to ``B-X``'s). The map-constrained decoders read
        BIO models only.
    progress : bool, default False
        Report training iterations on stderr.

    Attributes
    ----------
    classes_ : list of str
        The BIO labels the model can output.
    model_bytes_ : bytes
        The trained CRFsuite model.

    Examples
    --------
    >>> X = [["take", "the", "first", "right"], ["enter", "the", "door", "ahead"]]
    >>> y = [["B-GHR1", "I-GHR1", "I-GHR1", "I-GHR1"], ["B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ"]]
    >>> crf = CrfChunker(max_iterations=50).fit(X, y)
    >>> crf.predict([["take", "the", "first", "right"]])
    [['B-GHR1', 'I-GHR1', 'I-GHR1', 'I-GHR1']]
    """

    COMPILE_AFTER_TOKENS = 2000
    """A :meth:`predict` call of at least this many tokens builds :attr:`tagging_` (see there)."""

    def __init__(
        self,
        *,
        template="paper",
        algorithm: str = "lbfgs",
        c1: float = 0.1,
        c2: float = 0.1,
        max_iterations: int | None = 200,
        min_freq: float = 0,
        all_possible_transitions: bool = False,
        all_possible_states: bool = False,
        tag_scheme: str = "bio",
        progress: bool = False,
    ):
        self.template = template
        self.algorithm = algorithm
        self.c1 = c1
        self.c2 = c2
        self.max_iterations = max_iterations
        self.min_freq = min_freq
        self.all_possible_transitions = all_possible_transitions
        self.all_possible_states = all_possible_states
        self.tag_scheme = tag_scheme
        self.progress = progress

    # -- features ---------------------------------------------------------
    def compiled_template(self) -> Template:
        """The template, compiled (cached per template value)."""
        key = self.template if isinstance(self.template, str) else tuple(self.template)
        cached = getattr(self, "_compiled", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        lines = PRESETS.get(self.template) if isinstance(self.template, str) else self.template
        if lines is None:
            lines = self.template  # a template given as one multi-line string
            if "\n" not in lines and ":" not in lines:
                raise ParameterError(f"unknown template preset {self.template!r} (presets: {', '.join(PRESETS)})")
        compiled = compile_template(lines)
        self._compiled = (key, compiled)
        return compiled

    def features(self, sequence) -> list[list[str]]:
        """CRFsuite attributes of one sequence (tokens, or per-token tuples)."""
        tokens, extra = as_columns(sequence)
        return self.compiled_template().extract(tokens, extra)

    def _encoded_features(self, X: Iterable) -> Iterator[list[tuple[bytes, ...]]]:
        """:meth:`features` of each sequence as UTF-8 bytes, what CRFsuite's trainer and tagger take as they are."""
        return self.compiled_template().extract_many((as_columns(x) for x in X), encoded=True)

    def _check_params(self) -> None:
        """Refuse an unknown ``algorithm``, ``tag_scheme`` or ``template`` preset before any work.

        Raises
        ------
        ParameterError
            Naming the bad value and the valid ones.
        """
        if self.algorithm not in ALGORITHMS:
            raise ParameterError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got {self.algorithm!r}")
        if self.tag_scheme not in TAG_SCHEMES:
            raise ParameterError(f"tag_scheme must be one of {', '.join(TAG_SCHEMES)}, got {self.tag_scheme!r}")
        self.compiled_template()

    def _trainer_params(self) -> dict:
        """CRFsuite's trainer parameters (the parameters checked by :meth:`_check_params`)."""
        params = {
            "feature.minfreq": self.min_freq,
            "feature.possible_transitions": self.all_possible_transitions,
            "feature.possible_states": self.all_possible_states,
        }
        if self.algorithm == "lbfgs":
            params.update(c1=self.c1, c2=self.c2)
        elif self.algorithm == "l2sgd":
            params.update(c2=self.c2)
        if self.max_iterations is not None:
            params["max_iterations"] = self.max_iterations
        return params

    # -- fitting ----------------------------------------------------------
    def fit(self, X: Sequence, y: Sequence[Sequence[str]], *, X_features: Iterable | None = None) -> CrfChunker:
        """Train on sequences ``X`` with BIO tag sequences ``y``; returns ``self``.

        ``X_features``, if given, are pre-extracted attribute lists (from
        :meth:`features`) used instead of extracting them again.
        """
        self._check_params()
        if len(X) != len(y):
            raise ValueError(f"{len(X)} sequences but {len(y)} label sequences")
        if not any(len(labels) for labels in y):
            raise ValueError("nothing to train on: no labelled tokens")
        if self.tag_scheme == "bioes":
            y = [to_bioes(labels) for labels in y]
        trainer = _ProgressTrainer(verbose=False) if self.progress else pycrfsuite.Trainer(verbose=False)
        trainer.select(self.algorithm, "crf1d")
        trainer.set_params(self._trainer_params())
        feats = X_features if X_features is not None else self._encoded_features(X)
        for k, (xf, yseq) in enumerate(zip(feats, y)):
            if len(xf) != len(yseq):
                raise ValueError(f"sequence {k}: {len(xf)} tokens but {len(yseq)} labels")
            trainer.append(xf, list(yseq))
        fd, tmp = tempfile.mkstemp(suffix=".crfsuite")
        os.close(fd)
        try:
            trainer.train(tmp)
            self.model_bytes_ = Path(tmp).read_bytes()
        finally:
            os.unlink(tmp)
        self._tagger = self._tagging = None
        self.classes_ = self._bio_classes()
        return self

    def _bio_classes(self) -> list[str]:
        """The BIO labels of the model's tags, in the model's order (BIOES ``S-X`` and ``E-X`` fold into ``B-X``
        and ``I-X``)."""
        labels = list(self.tagger_.labels())
        if getattr(self, "tag_scheme", "bio") != "bioes":
            return labels
        return list(dict.fromkeys(from_bioes(labels)))

    def _to_bio(self, tagged: list[list[str]]) -> list[list[str]]:
        return [from_bioes(t) for t in tagged] if getattr(self, "tag_scheme", "bio") == "bioes" else tagged

    @property
    def tagger_(self) -> pycrfsuite.Tagger:
        """CRFsuite's tagger over the fitted model (opened lazily, not pickled)."""
        tagger = getattr(self, "_tagger", None)
        if tagger is None:
            if not hasattr(self, "model_bytes_"):
                raise AttributeError("CrfChunker is not fitted yet: call fit() or load()")
            check_crfsuite_model(self.model_bytes_)  # CRFsuite itself would crash the process on a bad model
            tagger = pycrfsuite.Tagger()
            tagger.open_inmemory(self.model_bytes_)
            self._tagger = tagger
        return tagger

    @property
    def tagging_(self) -> TemplateTagger:
        """The model's weights, compiled against its template: CRFsuite's labels without attribute strings.

        Built at the first use after :meth:`fit` or :meth:`load` (parsing every model attribute once), not pickled.
        """
        tagging = getattr(self, "_tagging", None)
        if tagging is None:
            if not hasattr(self, "model_bytes_"):
                raise AttributeError("CrfChunker is not fitted yet: call fit() or load()")
            tagging = TemplateTagger(self.compiled_template(), read_crfsuite_model(self.model_bytes_))
            self._tagging = tagging
        return tagging

    # -- inference --------------------------------------------------------
    def predict_one(self, sequence) -> list[str]:
        """BIO tags of one sequence (Viterbi)."""
        return self.predict([sequence])[0]

    def predict(self, X: Sequence) -> list[list[str]]:
        """BIO tags of each sequence: CRFsuite's Viterbi labels.

        :attr:`tagging_` computes them from the column values (the same floats in the same order, so the same
        labels) once it is built; it is built for the first call of at least ``COMPILE_AFTER_TOKENS`` tokens, and
        smaller calls before that go to CRFsuite's own tagger, so that tagging a few sentences never waits for
        every model attribute to be parsed.
        """
        sequences = [as_columns(x) for x in X]
        if getattr(self, "_tagging", None) is None and sum(len(t) for t, _ in sequences) < self.COMPILE_AFTER_TOKENS:
            tagger = self.tagger_
            # lists of bytes, not ItemSequences: CRFsuite converts each once, in C++, with no UTF-8 encoding
            return self._to_bio(
                [
                    tagger.tag(feats) if feats else []
                    for feats in self.compiled_template().extract_many(sequences, encoded=True)
                ]
            )
        return self._to_bio(self.tagging_.tag(sequences))

    def predict_marginals(self, X: Sequence) -> list[list[dict[str, float]]]:
        """For each sequence and token, ``{label: P(label at this token | x)}``."""
        tagger = self.tagger_
        labels = list(tagger.labels())
        bio = self._to_bio([labels])[0]
        out = []
        for feats in self._encoded_features(X):
            tagger.set(feats)
            rows = []
            for i in range(len(feats)):
                row = dict.fromkeys(self.classes_, 0.0)
                for lab, b in zip(labels, bio):
                    row[b] += tagger.marginal(lab, i)
                rows.append(row)
            out.append(rows)
        return out

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("_tagger", None)
        state.pop("_tagging", None)
        state.pop("_compiled", None)
        return state

    # -- model files ------------------------------------------------------
    def save(self, path) -> None:
        """Write the model atomically: a header, JSON metadata with a SHA-256, then CRFsuite's own model bytes.

        Nothing in the file is ever unpickled: :meth:`load` reads the JSON and hands the bytes to CRFsuite.
        """
        if not hasattr(self, "model_bytes_"):
            raise ModelError("cannot save an unfitted model", path=path)
        params = self.get_params()
        params["template"] = list(self.compiled_template().lines)
        meta = {
            "format": "routekit-crf",
            "format_version": MODEL_FORMAT_VERSION,
            "params": params,
            "classes": self.classes_,
            "crfsuite_bytes": len(self.model_bytes_),
            "crfsuite_sha256": hashlib.sha256(self.model_bytes_).hexdigest(),
        }
        with atomic_output(path, "wb", encoding=None) as fh:
            fh.write(MODEL_MAGIC)
            fh.write(json.dumps(meta, sort_keys=True).encode("utf-8") + b"\n")
            fh.write(self.model_bytes_)

    @classmethod
    def load(cls, path) -> CrfChunker:
        """Read a model written by :meth:`save`; reject a missing, truncated, foreign or tampered file.

        Raises
        ------
        ModelError
            Naming the file and what is wrong with it.
        """
        path = Path(path)
        meta, body = read_model_file(path)
        try:
            params = dict(meta["params"])
            model = cls(**params)
        except (KeyError, TypeError) as exc:
            raise ModelError(f"corrupt model file: bad parameters ({exc})", path=path) from None
        model.model_bytes_ = body
        model._tagger = model._tagging = None
        try:
            model.compiled_template()
            if model.tag_scheme not in TAG_SCHEMES:
                raise ModelError(f"unknown tag scheme {model.tag_scheme!r}")
            model.classes_ = model._bio_classes()
            model.tagger_.set(pycrfsuite.ItemSequence([[]]))
            for label in model.tagger_.labels():  # every label's string must look up its own id (marginals need it)
                model.tagger_.marginal(label, 0)
        except ModelError as exc:
            raise ModelError(f"corrupt model file: {exc.problem}", path=path) from None
        except (ValueError, OSError, RuntimeError) as exc:
            raise ModelError(f"corrupt model file: {exc}", path=path) from None
        return model


class DictFeatureChunker(BaseEstimator):
    """Bring your own CRF: an ``sklearn_crfsuite.CRF`` over your own dict-feature function, as a front end.

    It fits and predicts over token sequences like :class:`CrfChunker`, so cross-validation and
    ``compare`` take it as ``front_end=``, and :func:`routekit.backend.crf_scores.crf_arrays` reads its
    weights for the map-constrained decoders.

    Parameters
    ----------
    features : callable
        ``features(sequence) -> list of dict``: one python-crfsuite feature dict per token (what
        sklearn-crfsuite's tutorials call ``sent2features``).
    crf : sklearn_crfsuite.CRF, optional
        The CRF's settings; :meth:`fit` trains a clone of it (so a fitted CRF passed here is left as it is).
        Default: ``sklearn_crfsuite.CRF(algorithm="lbfgs", c1=0.1, c2=0.1, max_iterations=200)``, routekit's
        defaults.

    Attributes
    ----------
    crf_ : sklearn_crfsuite.CRF
        The trained CRF.
    classes_ : list of str
        The labels it knows.

    Examples
    --------
    >>> def features(tokens):
    ...     return [{"word": t.lower(), "prev": tokens[i - 1].lower() if i else "<s>"} for i, t in enumerate(tokens)]
    >>> X = [["take", "the", "first", "right"], ["enter", "the", "door", "ahead"]]
    >>> y = [["B-GHR1", "I-GHR1", "I-GHR1", "I-GHR1"], ["B-EDSZ", "I-EDSZ", "I-EDSZ", "I-EDSZ"]]
    >>> DictFeatureChunker(features=features).fit(X, y).predict([["enter", "the", "door", "ahead"]])
    [['B-EDSZ', 'I-EDSZ', 'I-EDSZ', 'I-EDSZ']]
    """

    def __init__(self, *, features=None, crf=None):
        self.features = features
        self.crf = crf

    def _features(self, X: Sequence) -> list:
        if not callable(self.features):
            raise ParameterError(
                "DictFeatureChunker needs features=: a function from a token sequence to feature dicts"
            )
        return [self.features(x) for x in X]

    def fit(self, X: Sequence, y: Sequence[Sequence[str]]) -> DictFeatureChunker:
        """Train a clone of ``crf`` on ``features(x)`` of each sequence and its BIO tags; returns ``self``."""
        if len(X) != len(y):
            raise ValueError(f"{len(X)} sequences but {len(y)} label sequences")
        if self.crf is None:
            import sklearn_crfsuite

            crf = sklearn_crfsuite.CRF(algorithm="lbfgs", c1=0.1, c2=0.1, max_iterations=200)
        else:
            crf = clone(self.crf)
        self.crf_ = crf.fit(self._features(X), [list(t) for t in y])
        self.classes_ = list(self.crf_.classes_)
        return self

    def predict(self, X: Sequence) -> list[list[str]]:
        """BIO tags of each sequence (the CRF's own Viterbi)."""
        if not hasattr(self, "crf_"):
            raise AttributeError("DictFeatureChunker is not fitted yet: call fit()")
        return [[str(t) for t in tags] for tags in self.crf_.predict(self._features(X))]
