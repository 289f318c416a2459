"""routekit's CRF model file: a header line, one line of JSON metadata, then CRFsuite's model bytes.

:func:`read_model_file` checks everything a file can get wrong without training or tagging -- the header, the
metadata, the length and checksum of the model bytes and their structure (:func:`~routekit.segment.crfsuite_model
.check_crfsuite_model`) -- using only numpy, so the command line reports a bad ``--model`` in a fraction of a second,
before it imports scikit-learn or spaCy. :meth:`routekit.segment.crf.CrfChunker.load` reads files through it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .crfsuite_model import check_crfsuite_model
from .plumbing.errors import ModelError

__all__ = ["MODEL_MAGIC", "MODEL_FORMAT_VERSION", "read_model_file"]

MODEL_MAGIC = b"ROUTEKIT-CRF-MODEL\n"
MODEL_FORMAT_VERSION = 1


def read_model_file(path) -> tuple[dict, bytes]:
    """``(metadata, CRFsuite bytes)`` of a model file written by :meth:`routekit.segment.crf.CrfChunker.save`.

    Raises
    ------
    ModelError
        Naming the file and what is wrong with it: missing, a directory, empty, foreign, truncated, tampered with,
        or CRFsuite bytes the tagger could not read safely.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> bad = pathlib.Path(tempfile.mkdtemp()) / "m.crf"
    >>> _ = bad.write_bytes(b"lCRF")
    >>> read_model_file(bad)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ModelError: .../m.crf: not a routekit CRF model file (wrong header; made by another tool?)
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ModelError("no such model file", path=path) from None
    except IsADirectoryError:
        raise ModelError("is a directory, not a model file", path=path) from None
    if not raw:
        raise ModelError("empty file (0 bytes), not a routekit model", path=path)
    if not raw.startswith(MODEL_MAGIC):
        raise ModelError("not a routekit CRF model file (wrong header; made by another tool?)", path=path)
    head, sep, body = raw[len(MODEL_MAGIC) :].partition(b"\n")
    try:
        meta = json.loads(head.decode("utf-8")) if sep else None
    except (UnicodeDecodeError, json.JSONDecodeError):
        meta = None
    if not isinstance(meta, dict) or meta.get("format") != "routekit-crf":
        raise ModelError("corrupt model file: unreadable metadata", path=path, line=2)
    if meta.get("format_version") != MODEL_FORMAT_VERSION:
        raise ModelError(
            f"model format version {meta.get('format_version')!r}; this routekit reads {MODEL_FORMAT_VERSION}",
            path=path,
        )
    if len(body) != meta.get("crfsuite_bytes"):
        raise ModelError(f"truncated model file: {len(body)} of {meta.get('crfsuite_bytes')} model bytes", path=path)
    if hashlib.sha256(body).hexdigest() != meta.get("crfsuite_sha256"):
        raise ModelError("model file checksum mismatch (modified or damaged)", path=path)
    try:
        check_crfsuite_model(body)
    except ModelError as exc:
        raise ModelError(f"corrupt model file: {exc.problem}", path=path) from None
    return meta, body
