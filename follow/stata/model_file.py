"""A trained global decoder as one file, and what it is for: scoring it on any floor with directions, and following
a typed sentence on any floor map.

**The file** (:func:`save_model`, :func:`load_model`): the header line ``ROUTEKIT-STATA-DECODER`` then one JSON
document, ``{"format": "routekit-stata-decoder", "version": 1, "decoder", "tagger", "settings", "training_data",
"routekit_version", "sha256"}``: ``decoder`` is :meth:`~routekit.follow.stata.decoder.GlobalDecoder.to_json`
(parameters, indicator vocabulary, weights, the word -> object-tag lexicon), ``tagger`` the base64 of the SDC tagger's
own CRF model file (:meth:`routekit.segment.sdc_tagger.SdcTagger.to_base64`, the file
:meth:`~routekit.segment.sdc_tagger.SdcTagger.save` writes, itself checksummed; a Stata policy file carries its tagger
the same way, :mod:`routekit.follow.policy`), ``settings`` the passes chosen inside and their inner figures,
``training_data`` the SHA-256 of every file training read (``directions.csv``, the annotation files, the map files), and
``sha256`` is over the canonical JSON (sorted keys, no spaces) of everything else. Nothing is pickled. A foreign file, a
policy file, a CRF model file, another version, an edited or a truncated file each raise one
:class:`~routekit.segment.plumbing.errors.ModelError` line naming the file.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from routekit.segment.plumbing.atomic_write import atomic_output
from routekit.segment.plumbing.errors import ModelError
from routekit.segment.stata import MAP_FILES

__all__ = [
    "MODEL_MAGIC",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "DecoderModel",
    "file_sha256",
    "floor_files",
    "model_document",
    "save_model",
    "model_kind",
    "read_model_document",
    "model_from_document",
    "load_model",
]


MODEL_MAGIC = b"ROUTEKIT-STATA-DECODER\n"


MODEL_FORMAT = "routekit-stata-decoder"


MODEL_VERSION = 1


_POLICY_FORMAT = "routekit-policy"
""":data:`routekit.follow.policy.POLICY_FORMAT`, not imported: that module pulls in scipy, and a bad ``--model`` is
reported before the heavy imports."""


@dataclass(frozen=True, eq=False)
class DecoderModel:
    """A trained global decoder with the SDC tagger it was trained with.

    Attributes
    ----------
    decoder : GlobalDecoder
        The fitted decoder (:class:`routekit.follow.stata.decoder.GlobalDecoder`).
    tagger : SdcTagger
        The SDC tagger (:class:`routekit.segment.sdc_tagger.SdcTagger`) trained on the same floors' gold SDCs.
    settings : dict
        The passes chosen inside (``epochs``) and their inner figures (``inner_success``), the candidates, and
        which floors and how many directions trained the decoder and the tagger.
    training_data : tuple of dict
        ``{"floor", "path", "sha256"}`` of every file training read (``path`` relative to the floor directory,
        ``floor`` that directory's name).
    routekit_version : str
    """

    decoder: object
    tagger: object
    settings: dict
    training_data: tuple
    routekit_version: str


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def floor_files(floor_dir, *, directions: bool = True) -> list[dict]:
    """``{"floor", "path", "sha256"}`` of the files training reads in a floor directory: ``directions.csv`` and
    every annotation file (with ``directions``; :func:`routekit.segment.stata.load_stata_floor` reads them) and the
    three map files, in that order (annotation files in name order)."""
    root = Path(floor_dir)
    rels = []
    if directions:
        rels.append("directions.csv")
        folder = root / "annotations"
        if folder.is_dir():
            rels += sorted(
                str(p.relative_to(root))
                for d in sorted(folder.iterdir())
                if d.is_dir()
                for p in d.glob("subject_row_*.xml")
            )
    rels += [r for r in MAP_FILES if (root / r).is_file()]
    return [{"floor": root.resolve().name, "path": rel, "sha256": file_sha256(root / rel)} for rel in rels]


def _digest(body: dict) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def model_document(model: DecoderModel) -> dict:
    """The JSON document of a model file (module docstring), ``sha256`` last."""
    body = {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "decoder": model.decoder.to_json(),
        "tagger": model.tagger.to_base64(),
        "settings": model.settings,
        "training_data": [dict(f) for f in model.training_data],
        "routekit_version": model.routekit_version,
    }
    body["sha256"] = _digest(body)
    return body


def save_model(model: DecoderModel, path) -> None:
    """Write the model file atomically: the header line, then one line of JSON (:func:`model_document`)."""
    doc = model_document(model)
    with atomic_output(path, "wb", encoding=None) as fh:
        fh.write(MODEL_MAGIC)
        fh.write(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode("utf-8"))
        fh.write(b"\n")


def model_kind(path) -> str | None:
    """What a file is, by its first bytes: ``"decoder"`` (this module's model file), ``"crf"`` (routekit's CRF
    model file: an SDC tagger or a chunker), ``"policy"`` (a JSON document whose ``format`` is a policy file's) or
    None (anything else, or unreadable).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (folder / "p.json").write_text('{"format": "routekit-policy", "version": 1}')
    >>> _ = (folder / "m.crf").write_bytes(b"ROUTEKIT-CRF-MODEL\\n{}")
    >>> model_kind(folder / "p.json"), model_kind(folder / "m.crf"), model_kind(folder / "missing")
    ('policy', 'crf', None)
    """
    from routekit.segment.model_file import MODEL_MAGIC as CRF_MAGIC

    try:
        raw = Path(path).read_bytes()
    except OSError:
        return None
    if raw.startswith(MODEL_MAGIC):
        return "decoder"
    if raw.startswith(CRF_MAGIC):
        return "crf"
    if raw.lstrip().startswith(b"{"):
        try:
            doc = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            return None
        if isinstance(doc, dict) and doc.get("format") == _POLICY_FORMAT:
            return "policy"
    return None


def read_model_document(path) -> dict:
    """The checked JSON document of a model file: header, format, version and checksum, with the standard library
    only (so a bad ``--model`` is reported before the decoder and the tagger are imported).

    Raises
    ------
    ModelError
        Naming the file: missing, a policy file or a CRF model file, foreign, another version, truncated, edited.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> bad = pathlib.Path(tempfile.mkdtemp()) / "m.decoder"
    >>> _ = bad.write_bytes(b"ROUTEKIT-STATA-DECODER\\n{}")
    >>> read_model_document(bad)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ModelError: .../m.decoder: not a routekit decoder model (no "format": ...)
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ModelError("no such model file", path=path) from None
    except IsADirectoryError:
        raise ModelError("is a directory, not a decoder model file", path=path) from None
    kind = model_kind(path)
    if kind == "policy":
        raise ModelError(
            "is a routekit policy file (a DAgger policy), not a decoder model (`policy train --env "
            "stata --config global-decoder` writes one)",
            path=path,
        )
    if kind == "crf":
        raise ModelError(
            "is a routekit CRF model file (a chunker or SDC tagger), not a decoder model (`policy "
            "train --env stata --config global-decoder` writes one)",
            path=path,
        )
    if not raw.startswith(MODEL_MAGIC):
        raise ModelError("not a routekit decoder model (wrong header)", path=path)
    try:
        doc = json.loads(raw[len(MODEL_MAGIC) :].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(
            f"decoder model is not readable JSON (truncated or edited? {exc})", path=path, line=2
        ) from None
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FORMAT:
        raise ModelError(f'not a routekit decoder model (no "format": "{MODEL_FORMAT}")', path=path)
    if doc.get("version") != MODEL_VERSION:
        raise ModelError(f"model file version {doc.get('version')!r}; this routekit reads {MODEL_VERSION}", path=path)
    digest = doc.pop("sha256", None)
    if digest != _digest(doc):
        raise ModelError("decoder model checksum mismatch: the file was edited or truncated", path=path)
    return doc


def model_from_document(doc: dict, path) -> DecoderModel:
    """The :class:`DecoderModel` of a checked document (:func:`read_model_document`); ModelError on a malformed
    one."""
    from routekit.segment.sdc_tagger import SdcTagger

    from .decoder import GlobalDecoder

    try:
        decoder = GlobalDecoder.from_json(doc["decoder"])
        tagger_text = doc["tagger"]
        settings = dict(doc["settings"])
        files = tuple(dict(f) for f in doc["training_data"])
        version = str(doc["routekit_version"])
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ModelError(f"malformed decoder model ({type(exc).__name__}: {exc})", path=path) from None
    try:
        tagger = SdcTagger.from_base64(tagger_text)
    except ModelError as exc:
        raise ModelError(f"malformed decoder model (its SDC tagger: {exc.problem})", path=path) from None
    return DecoderModel(decoder, tagger, settings, files, version)


def load_model(path) -> DecoderModel:
    """Read a model file written by :func:`save_model` (ModelError naming the file on anything wrong with it)."""
    return model_from_document(read_model_document(path), path)
