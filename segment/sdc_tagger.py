"""The SDC tagger: the front end's CRF marks figure / verb / spatial-relation / landmark spans, then
:func:`routekit.segment.sdc.group_fields` groups them into SDCs.

Features: the ``rich`` template (the CRF paper's Table 2 plus lower case, shape, ordinals, suffixes) plus two
lexicon columns, whether a token is a spatial relation and whether it is a motion verb
(:data:`routekit.segment.sdc.SPATIAL_RELATIONS`, :data:`routekit.segment.sdc.MOTION_VERBS`), in a +-2 window. Training tags
come from the annotators' SDCs by :func:`routekit.segment.sdc.sdc_tags` (each token takes its innermost field), so SDCs
nested inside another's landmark are learnt and the outer one loses its landmark.
"""

from __future__ import annotations

import base64
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from joblib import delayed
from sklearn.base import BaseEstimator

from .crf import CrfChunker
from .cross_validation import complement, fold_indices
from .features import RICH_TEMPLATE
from .plumbing.errors import ModelError
from .plumbing.parallel import run_parallel
from .sdc import MOTION_VERBS, SPATIAL_RELATIONS, Sdc, group_fields, sdc_tags, spans_from_tags

__all__ = ["SDC_TEMPLATE", "SdcTagger", "sdc_columns", "cross_validate_sdcs"]

SDC_TEMPLATE = RICH_TEMPLATE[:-1] + (
    "U40:%x[-2,1]",
    "U41:%x[-1,1]",
    "U42:%x[0,1]",
    "U43:%x[1,1]",
    "U44:%x[2,1]",
    "U45:%x[-1,2]",
    "U46:%x[0,2]",
    "U47:%x[1,2]",
    "U48:%x[-1,1]/%x[0,lower]",
    "U49:%x[0,lower]/%x[1,1]",
    "B",
)
"""The SDC tagger's template: ``rich`` plus the spatial-relation (column 1) and motion-verb (column 2) lexicon flags."""


def sdc_columns(tokens: Sequence[str]) -> list[tuple[str, str, str]]:
    """``(token, spatial-relation flag, motion-verb flag)`` per token: the tagger's input sequence."""
    low = [t.lower() for t in tokens]
    return [
        (t, "sr" if w in SPATIAL_RELATIONS else "-", "v" if w in MOTION_VERBS else "-") for t, w in zip(tokens, low)
    ]


class SdcTagger(BaseEstimator):
    """Tag SDC fields with a CRF and group them into SDCs.

    A scikit-learn estimator: the constructor only stores its parameters (so ``sklearn.base.clone`` and
    ``GridSearchCV`` work), :meth:`fit` returns ``self``.

    Parameters
    ----------
    c1, c2, max_iterations
        As :class:`routekit.segment.crf.CrfChunker` (same defaults).

    Attributes
    ----------
    crf_ : CrfChunker
        The fitted CRF over :data:`SDC_TEMPLATE`.

    Examples
    --------
    >>> from routekit.segment.sdc import Sdc, Span
    >>> toks = "walk through the door".split()
    >>> sdc = [Sdc(verb=Span(0, 1), spatial_relation=Span(1, 2), landmark=Span(2, 4))]
    >>> tagger = SdcTagger(max_iterations=20).fit([toks] * 3, [sdc] * 3)
    >>> [str(s) for s in tagger.predict([toks])[0]]
    ["SDC(verb='walk', spatial_relation='through', landmark='the door')"]
    """

    def __init__(self, *, c1: float = 0.1, c2: float = 0.1, max_iterations: int | None = 200):
        self.c1 = c1
        self.c2 = c2
        self.max_iterations = max_iterations

    def fit(self, token_lists: Sequence[Sequence[str]], sdcs: Sequence[Sequence[Sdc]]) -> SdcTagger:
        """Train on tokenised directions and their gold SDCs; returns ``self``."""
        self.crf_ = CrfChunker(template=SDC_TEMPLATE, c1=self.c1, c2=self.c2, max_iterations=self.max_iterations)
        self.crf_.fit([sdc_columns(t) for t in token_lists], [sdc_tags(len(t), s) for t, s in zip(token_lists, sdcs)])
        return self

    def predict_tags(self, tokens: Sequence[str]) -> list[str]:
        """BIO field tags of one direction."""
        if not tokens:
            return []
        return self.crf_.predict_one(sdc_columns(tokens))

    def predict(self, token_lists: Sequence[Sequence[str]]) -> list[list[Sdc]]:
        """The SDCs of each direction."""
        return [group_fields(spans_from_tags(t, self.predict_tags(t))) for t in token_lists]

    def save(self, path) -> None:
        """Write the model (routekit's CRF model file; see :meth:`routekit.segment.crf.CrfChunker.save`)."""
        self.crf_.save(path)

    @classmethod
    def load(cls, path) -> SdcTagger:
        """Read a model written by :meth:`save`."""
        crf = CrfChunker.load(path)
        tagger = cls(c1=crf.c1, c2=crf.c2, max_iterations=crf.max_iterations)
        tagger.crf_ = crf
        return tagger

    def to_base64(self) -> str:
        """The model file :meth:`save` writes, as base64 text: how a JSON document carries its tagger (a decoder
        model file's and a Stata policy file's ``tagger``; :meth:`from_base64` reads it back)."""
        with tempfile.TemporaryDirectory(prefix="routekit-tagger-") as tmp:
            path = Path(tmp) / "tagger.crf"
            self.save(path)
            return base64.b64encode(path.read_bytes()).decode("ascii")

    @classmethod
    def from_base64(cls, text) -> SdcTagger:
        """The tagger :meth:`to_base64` wrote.

        Raises
        ------
        ModelError
            When ``text`` is not base64 or the model file it holds is refused by :meth:`load` (truncated, edited,
            foreign); the error names no file (the caller names the document that carried it).
        """
        try:
            raw = base64.b64decode(text, validate=True)
        except (TypeError, ValueError) as exc:  # binascii.Error is a ValueError
            raise ModelError(f"not base64 text ({exc})") from None
        fd, tmp = tempfile.mkstemp(prefix="routekit-tagger-", suffix=".crf")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(raw)
            return cls.load(tmp)
        except ModelError as exc:
            raise ModelError(exc.problem) from None
        finally:
            os.unlink(tmp)


def _sdc_fold(test, token_lists, sdcs, factory):
    train = complement(len(token_lists), test)
    model = factory().fit([token_lists[i] for i in train], [sdcs[i] for i in train])
    return test, model.predict([token_lists[i] for i in test])


def cross_validate_sdcs(
    token_lists,
    sdcs,
    subjects,
    *,
    folds: int = 5,
    seed: int = 0,
    jobs: int = 1,
    factory=SdcTagger,
    progress: bool = True,
) -> list[list[Sdc]]:
    """Predicted SDCs of every direction, each from a tagger trained on the other subjects' directions."""
    parts = fold_indices(len(token_lists), folds, seed=seed, groups=subjects)
    tasks = (delayed(_sdc_fold)(t, token_lists, sdcs, factory) for t in parts)
    out: list[list[Sdc] | None] = [None] * len(token_lists)
    for test, predicted in run_parallel(
        tasks, jobs=jobs, progress=progress, name="sdc: fold", describe=lambda r: f"{len(r[0])} directions"
    ):
        for i, p in zip(test, predicted):
            out[i] = p
    return out
