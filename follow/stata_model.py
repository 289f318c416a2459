"""A trained global decoder as one file, and what it is for: scoring it on any floor with directions, and following
a typed sentence on any floor map.

**Training** (:func:`train_model`, ``routekit policy train --env stata --config global-decoder``): the SDC tagger is
trained on the gold SDCs of every annotated direction of every floor given (the floor's gold annotator,
:func:`routekit.follow.stata_evaluation.gold_annotator`; with one floor it is
:func:`~routekit.follow.stata_global.fold_tagger` over all its directions); the decoder is
:func:`~routekit.follow.stata_global.train_decoder` (its passes chosen inside, on the training directions) on every
annotated direction of the *first* floor. :meth:`~routekit.follow.stata_decoder.GlobalDecoder.fit` learns over one
floor's decoder space, so further floors add to the tagger's training data only (``settings`` records which floors
trained what).

**The file** (:func:`save_model`, :func:`load_model`): the header line ``ROUTEKIT-STATA-DECODER`` then one JSON
document, ``{"format": "routekit-stata-decoder", "version": 1, "decoder", "tagger", "settings", "training_data",
"routekit_version", "sha256"}``: ``decoder`` is :meth:`~routekit.follow.stata_decoder.GlobalDecoder.to_json`
(parameters, indicator vocabulary, weights, the word -> object-tag lexicon), ``tagger`` the base64 of the SDC
tagger's own CRF model file (:meth:`routekit.segment.sdc_tagger.SdcTagger.to_base64`, the file
:meth:`~routekit.segment.sdc_tagger.SdcTagger.save` writes, itself checksummed; a Stata policy file carries its
tagger the same way, :mod:`routekit.follow.policy`), ``settings`` the passes chosen inside and their inner figures, ``training_data`` the SHA-256 of every file
training read (``directions.csv``, the annotation files, the map files), and ``sha256`` is over the canonical JSON
(sorted keys, no spaces) of everything else. Nothing is pickled. A foreign file, a policy file, a CRF model file,
another version, an edited or a truncated file each raise one :class:`~routekit.segment.plumbing.errors.ModelError` line
naming the file.

**Evaluation** (:func:`evaluate_model`, ``policy eval --env stata --model FILE``): every annotated direction of the
floor is a test item and nothing is trained. Rows ``global-decoder`` (the model's tagger's SDCs),
``global-decoder+gold-sdcs`` (the floor's gold SDCs), ``global-decoder+prior`` (the model's tagger's SDCs, the
prior weights over the model's vocabulary and lexicon: nothing learned,
:meth:`~routekit.follow.stata_decoder.GlobalDecoder.prior_decoder`) and ``random-destination``; each decoder row
has every criterion of :func:`~routekit.follow.stata_global.score_ends` and the swapped-words control
(:func:`~routekit.follow.stata_global.swapped_pairs`: decoded from the direction's own start with its partner's
words, the partner's SDCs of the row's kind) scored two ways: ``swapped_words_success`` against the direction's
*own* goal (a follower that grounds the words falls to the random-destination level) and
``swapped_words_partner_goal`` against the *partner's* goal (the positive half: do the partner's words lead where
they say?).

**A typed sentence** (:func:`text_sdcs`, :func:`decode_text`, ``policy decode --text``): tokenised as the corpus
directions are (:func:`routekit.segment.tokenize.tokenize_with_offsets`), tagged by the model's tagger, decoded from
a start region with the start heading given (degrees counter-clockwise from +x, map east) or decoded. Only the floor's
map is read: no directions.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from routekit.segment.plumbing.atomic_write import atomic_output
from routekit.segment.plumbing.errors import ModelError, ParameterError

__all__ = [
    "MODEL_MAGIC",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "MODEL_ROWS",
    "SPACE_SCHEMA",
    "DecoderModel",
    "floor_files",
    "train_model",
    "model_document",
    "save_model",
    "read_model_document",
    "model_from_document",
    "load_model",
    "model_kind",
    "cached_space",
    "check_region",
    "text_sdcs",
    "decode_text",
    "decoded_json",
    "evaluate_model",
    "format_model_table",
]

MODEL_MAGIC = b"ROUTEKIT-STATA-DECODER\n"
MODEL_FORMAT = "routekit-stata-decoder"
MODEL_VERSION = 1
MODEL_ROWS = ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior")
"""The decoder rows of :func:`evaluate_model` (then ``random-destination``)."""

MAP_FILES = ("map/occupancy.cmf.gz", "map/objects.tag", "map/regions.tag")
_POLICY_FORMAT = "routekit-policy"
""":data:`routekit.follow.policy.POLICY_FORMAT`, not imported: that module pulls in scipy, and a bad ``--model`` is
reported before the heavy imports."""


@dataclass(frozen=True, eq=False)
class DecoderModel:
    """A trained global decoder with the SDC tagger it was trained with.

    Attributes
    ----------
    decoder : GlobalDecoder
        The fitted decoder (:class:`routekit.follow.stata_decoder.GlobalDecoder`).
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


# ---------------------------------------------------------------------------------------------------------------
# training


def _sha256(path: Path) -> str:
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
    return [{"floor": root.resolve().name, "path": rel, "sha256": _sha256(root / rel)} for rel in rels]


def train_model(floor_dirs: Sequence, *, decoder_params: dict | None = None, progress: bool = True) -> DecoderModel:
    """Train the SDC tagger on every floor's annotated directions and the decoder on the first floor's (module
    docstring).

    Parameters
    ----------
    floor_dirs : sequence of path
        Stata-style floor directories with directions and human annotations; the first trains the decoder.
    decoder_params : dict, optional
        Passed to :func:`~routekit.follow.stata_global.train_decoder` (e.g. ``{"epoch_candidates": (0, 1)}``).
    progress : bool, default True
        One line per stage on stderr.

    Raises
    ------
    ParameterError
        With no floor directory.
    DataDirError
        For a floor without directions or without human annotations.
    """
    from routekit.segment.stata import load_stata_floor

    dirs = [Path(d) for d in floor_dirs]
    if not dirs:
        raise ParameterError("no floor directory to train on")
    loaded = [load_stata_floor(d) for d in dirs]  # a bad floor directory is reported before the heavy imports
    import routekit
    from routekit.segment.sdc_tagger import SdcTagger

    from .stata_environment import stata_environment
    from .stata_evaluation import gold_annotator
    from .stata_global import EPOCH_CANDIDATES, MAX_MOVE, fold_tagger, train_decoder

    floors, golds, annotators = [], [], []
    for floor in loaded:
        name = gold_annotator(floor)
        floors.append(floor)
        annotators.append(name)
        golds.append(floor.annotations[name])
    n_tagger = sum(len(g) for g in golds)
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    say(f"training the SDC tagger on {n_tagger} annotated directions of {len(dirs)} floor(s)")
    if len(dirs) == 1:
        tagger = fold_tagger(floors[0], golds[0], sorted(golds[0]))
    else:
        idx = [(f, g, i) for f, g in zip(floors, golds) for i in sorted(g)]
        tagger = SdcTagger().fit([list(f.directions[i].tokens) for f, _, i in idx], [g[i] for _, g, i in idx])
    say(
        f"training the global decoder on the {len(golds[0])} annotated directions of {dirs[0]} "
        f"(passes chosen inside, on the same directions)"
    )
    env = stata_environment(dirs[0])
    space = cached_space(env)
    params = dict(decoder_params or {})
    candidates = tuple(params.get("epoch_candidates", EPOCH_CANDIDATES))
    decoder, chosen, inner = train_decoder(space, floors[0], golds[0], sorted(golds[0]), params)
    say(f"chose {chosen} passes (inner success % by passes: {inner})")
    settings = {
        "epochs": int(chosen),
        "inner_success": dict(inner),
        "epoch_candidates": [int(c) for c in candidates],
        "max_move_m": MAX_MOVE,
        "success_radius_m": env.success_radius,
        "decoder_floor": dirs[0].resolve().name,
        "decoder_directions": len(golds[0]),
        "tagger_floors": [d.resolve().name for d in dirs],
        "tagger_directions": n_tagger,
        "gold_annotators": annotators,
    }
    files = tuple(f for d in dirs for f in floor_files(d))
    return DecoderModel(decoder, tagger, settings, files, routekit.__version__)


# ---------------------------------------------------------------------------------------------------------------
# the file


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

    from .stata_decoder import GlobalDecoder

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


# ---------------------------------------------------------------------------------------------------------------
# the decoder space, cached on disk

SPACE_SCHEMA = "routekit-decoder-space/1"
_SPACE_CODE = (
    "follow/stata_decoder.py",
    "follow/stata_global.py",
    "follow/stata_model.py",
    "follow/stata_environment.py",
    "follow/environments.py",
    "backend/stata_places.py",
    "backend/stata_floor.py",
    "backend/roadmap.py",
    "backend/occupancy.py",
)
"""The sources a decoder space is built by: a change to any of them makes the cached spaces stale."""


def _space_key(env) -> tuple[str, dict]:
    """The cache key of an environment's decoder space: the map files' content, the environment's and the
    roadmap's parameters, the longest move and the sources that build it (never the floor's path or name)."""
    import routekit

    from .stata_global import MAX_MOVE

    root = Path(routekit.__file__).parent
    floor_dir = Path(env.floor.path)
    meta = {
        "schema": SPACE_SCHEMA,
        "maps": {rel: _sha256(floor_dir / rel) for rel in MAP_FILES},
        "env": {
            "max_range": env.max_range,
            "node_range": env.node_range,
            "success_radius": env.success_radius,
            "roadmap": env.floor.info.get("params", {}),
        },
        "max_move": MAX_MOVE,
        "code": {rel: _sha256(root / rel) for rel in _SPACE_CODE},
    }
    return hashlib.sha256(json.dumps(meta, sort_keys=True).encode()).hexdigest()[:24], meta


def _plain(value):
    """``value`` as JSON-able lists when it is (nested) tuples of str / int / float / bool / None (a dict of str
    keys as ``{"__dict__": ...}``), else raise TypeError."""
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {"__dict__": {k: _plain(v) for k, v in value.items()}}
    if value is None or isinstance(value, (str, bool, int, float)):
        return value
    raise TypeError(type(value).__name__)


def _tuples(value):
    if isinstance(value, dict) and set(value) == {"__dict__"}:
        return {k: _tuples(v) for k, v in value["__dict__"].items()}
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def cached_space(env, *, use_cache: bool = True):
    """:func:`routekit.follow.stata_global.space_of` of an environment, from the disk cache when it is current.

    The cache (``$ROUTEKIT_CACHE_DIR/stata-decoder-spaces/KEY.npz``, :func:`routekit.segment.plumbing.disk_cache.cache_root`)
    is keyed by the content of the floor's map files, the environment's parameters and the sources that build the
    space (:data:`_SPACE_CODE`); every field of the space but the environment and its place graph is stored --
    arrays as NumPy arrays, tuples as JSON, never a pickle -- and a loaded space takes ``env`` and the decoder's
    place graph of the same floor (:func:`~routekit.backend.stata_places.place_graph` without regions). A space with a field of
    another kind, built over another place graph or handed back by ``space_of``'s in-process memo for another
    environment object (whose files may have changed since), is not cached. Building floor 8's space takes about 1.2 s;
    loading it a few hundredths.
    """
    from dataclasses import fields

    import numpy as np

    from .stata_decoder import DecoderSpace
    from .stata_global import decoder_places, space_of

    if not use_cache:
        return space_of(env)
    from routekit.segment.plumbing.disk_cache import cache_root

    key, meta = _space_key(env)
    path = cache_root() / "stata-decoder-spaces" / f"{key}.npz"
    names = [f.name for f in fields(DecoderSpace) if f.name not in ("env", "places")]
    try:
        with np.load(path, allow_pickle=False) as data:
            doc = json.loads(str(data["__json__"]))
            if doc.get("meta") == meta and set(doc["fields"]) | set(data.files) >= set(names) | {"__json__"}:
                values = {n: _tuples(doc["fields"][n]) if n in doc["fields"] else data[n] for n in names}
                return DecoderSpace(env=env, places=decoder_places(env), **values)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    space = space_of(env)
    if space.env is not env or tuple(space.places.places) != tuple(decoder_places(env).places):
        return space  # space_of's in-process memo of another environment object, or another place graph
    arrays, plain = {}, {}
    try:
        for n in names:
            value = getattr(space, n)
            if isinstance(value, np.ndarray) and value.dtype != object:
                arrays[n] = value
            else:
                plain[n] = _plain(value)
    except TypeError:
        return space
    arrays["__json__"] = np.array(json.dumps({"meta": meta, "fields": plain}))
    try:
        with atomic_output(path, "wb", encoding=None) as fh:
            np.savez(fh, **arrays)
    except OSError:
        pass  # a cache that cannot be written is no error
    return space


# ---------------------------------------------------------------------------------------------------------------
# a typed sentence


def _region_order(name: str):
    m = re.match(r"^(\D*)(\d+)$", name)
    return (m.group(1), int(m.group(2)), "") if m else (name, -1, name)


def check_region(env, region: str) -> None:
    """Raise :class:`ParameterError` (one line listing the valid regions, in number order) when the floor has no such
    region.

    Examples
    --------
    >>> from types import SimpleNamespace as NS
    >>> env = NS(floor=NS(path="floor", regions={"R10": None, "R2": None, "R1": None}))
    >>> check_region(env, "R2")
    >>> check_region(env, "R99")
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ParameterError: no region 'R99' in floor/map/regions.tag (valid: R1, R2, R10)
    """
    regions = env.floor.regions
    if region not in regions:
        where = Path(env.floor.path) / "map" / "regions.tag"
        valid = ", ".join(sorted(regions, key=_region_order))
        raise ParameterError(f"no region {region!r} in {where} (valid: {valid})")


def text_sdcs(model: DecoderModel, text: str) -> tuple[list[str], list]:
    """``(tokens, SDCs)`` of a typed sentence: tokenised as the corpus directions are, tagged by the model's
    tagger."""
    from routekit.segment.tokenize import tokenize_with_offsets

    tokens = [t for t, _ in tokenize_with_offsets(text)]
    return tokens, (model.tagger.predict([tokens])[0] if tokens else [])


def decode_text(model: DecoderModel, space, text: str, start_region: str, *, heading: float | None = None):
    """Follow a typed sentence over ``space``'s floor from a start region: ``(tokens, SDCs, decoded)``
    (:func:`decoded_json` describes them).

    Parameters
    ----------
    model : DecoderModel
    space : DecoderSpace
        :func:`routekit.follow.stata_global.space_of` of the floor's environment.
    text : str
    start_region : str
        A region of the floor's ``map/regions.tag`` (else :class:`ParameterError`, :func:`check_region`).
    heading : float, optional
        Start heading, degrees counter-clockwise from +x (map east): the start place's facing nearest it; decoded
        with the rest when not given.
    """
    check_region(space.env, start_region)
    tokens, sdcs = text_sdcs(model, text)
    return tokens, sdcs, model.decoder.decode(space, sdcs, start_region, heading=heading)


def _xy(p) -> list[float]:
    return [round(float(p[0]), 3), round(float(p[1]), 3)]


def _span(sdc) -> list[int] | None:
    spans = [s for s in sdc.fields().values() if s is not None and s.start is not None]
    return [min(s.start for s in spans), max(s.end for s in spans)] if spans else None


def decoded_json(decoder, space, tokens: Sequence[str], sdcs: Sequence, decoded) -> dict:
    """A decode as JSON: the start and end places, ``path`` (``[x, y]`` metres of every roadmap node along it, in
    order), and per SDC its words, its token span ``[start, end)``, the objects its landmark grounds on
    (:meth:`~routekit.follow.stata_decoder.GlobalDecoder.grounded_objects`: name and ``[x, y]``) and its end
    (place, ``[x, y]``, facing in degrees counter-clockwise from +x)."""
    from .draw import sdc_text

    env = space.env
    nodes = [decoded.start]
    for seg in decoded.segments:
        nodes += list(seg[1:]) if seg and seg[0] == nodes[-1] else list(seg)
    grounded = decoder.grounded_objects(space, sdcs, decoded) if sdcs else []
    items = []
    for k, sdc in enumerate(sdcs):
        state = decoded.states[k]
        place = space.place_of_state(state)
        span = _span(sdc)
        items.append(
            {
                "n": k + 1,
                "text": sdc_text(sdc),
                "words": {f: (s.text if s is not None else None) for f, s in sdc.fields().items()},
                "span": span,
                "span_text": " ".join(tokens[span[0] : span[1]]) if span else "",
                "grounded": [
                    {"object": int(o), "name": env.floor.objects[o].name, "xy": _xy(env.floor.objects[o].centroid)}
                    for o in grounded[k]
                ],
                "end_place": place,
                "end": _xy(env.position(place)),
                "facing": round(float(space.state_heading[state]), 1),
            }
        )
    return {
        "start": decoded.start,
        "start_xy": _xy(env.position(decoded.start)),
        "start_heading": round(float(decoded.start_heading), 1),
        "end": decoded.end,
        "end_xy": _xy(env.position(decoded.end)),
        "path": [_xy(env.position(n)) for n in nodes],
        "sdcs": items,
    }


# ---------------------------------------------------------------------------------------------------------------
# evaluation


def evaluate_model(model: DecoderModel, env, floor, *, progress: bool = True, predictions: bool = False) -> dict:
    """The model's rows on a floor with directions (module docstring): nothing is trained.

    Parameters
    ----------
    model : DecoderModel
    env : StataEnvironment
        The floor's environment (:func:`routekit.follow.stata_environment.stata_environment`).
    floor : StataFloor
        The same floor's directions (:func:`routekit.segment.stata.load_stata_floor`).
    progress : bool, default True
        A line on stderr every tenth of the test directions.
    predictions : bool, default False
        Keep, per test direction, the end of every row, the swapped-words ends, the partner and its goal
        (``result["predictions"]``).

    Returns
    -------
    dict
        ``rows`` (one per :data:`MODEL_ROWS`, then ``random-destination``), ``swapped_pairs``, ``test``
        (directions), ``gold_annotator`` (None when the floor has no human annotations: then every direction is
        a test item and the gold-SDC row is left out) and ``trained_on_this_floor`` (the floor's
        ``directions.csv`` is among the model's training files: the figures are not held out).
    """
    from routekit.segment.plumbing.errors import DataDirError

    from .stata_environment import route_breakdown, route_name
    from .stata_evaluation import gold_annotator
    from .stata_global import criteria, random_destination_criteria, score_ends, swapped_pairs

    space = cached_space(env)
    dirs = floor.directions
    try:
        annotator = gold_annotator(floor)
        gold = floor.annotations[annotator]
    except DataDirError:
        annotator, gold = None, {}
    test = sorted(gold) if gold else [d.index for d in dirs if d.tokens]
    partner = swapped_pairs(floor, test)
    needed = sorted(set(test) | set(partner.values()))
    tagged = dict(zip(needed, model.tagger.predict([list(dirs[i].tokens) for i in needed])))
    prior = model.decoder.prior_decoder()
    rows_of = {"global-decoder": (model.decoder, tagged), "global-decoder+prior": (prior, tagged)}
    if gold:
        rows_of["global-decoder+gold-sdcs"] = (model.decoder, gold)
    ends = {row: {} for row in rows_of}
    swapped = {row: {} for row in rows_of}
    step = max(1, len(test) // 10)
    for k, i in enumerate(test, start=1):
        start = dirs[i].start_region
        for row, (decoder, sdcs_of) in rows_of.items():
            ends[row][i] = decoder.decode(space, sdcs_of[i], start).end
            j = partner.get(i)
            if j is not None and j in sdcs_of:
                swapped[row][i] = decoder.decode(space, sdcs_of[j], start).end
        if progress and (k % step == 0 or k == len(test)):
            print(f"  model eval: {k}/{len(test)} directions decoded", file=sys.stderr, flush=True)
    goals = [dirs[i].goal_region for i in test]
    rows = []
    for row in MODEL_ROWS:
        if row not in rows_of:
            continue
        rec = {"config": row, **score_ends(env, goals, [ends[row][i] for i in test])}
        sw = [i for i in test if i in swapped[row]]
        if sw:
            rec["swapped_words_success"] = score_ends(
                env, [dirs[i].goal_region for i in sw], [swapped[row][i] for i in sw]
            )["success"]
            rec["swapped_words_partner_goal"] = score_ends(
                env, [dirs[partner[i]].goal_region for i in sw], [swapped[row][i] for i in sw]
            )["success"]
        else:
            rec["swapped_words_success"] = rec["swapped_words_partner_goal"] = None
        rec["swapped_n"] = len(sw)
        per = [criteria(env, dirs[i].goal_region, ends[row][i]) for i in test]
        rec["per_route"] = route_breakdown(floor, test, [p["success"] for p in per], [p["error"] for p in per])
        rows.append(rec)
    rows.append(
        {
            "config": "random-destination",
            **random_destination_criteria(env, goals),
            "swapped_words_success": None,
            "swapped_words_partner_goal": None,
        }
    )
    csv_path = Path(floor.path) / "directions.csv"
    digest = _sha256(csv_path) if csv_path.is_file() else None
    trained_here = any(f.get("path") == "directions.csv" and f.get("sha256") == digest for f in model.training_data)
    out = {
        "test": len(test),
        "gold_annotator": annotator,
        "swapped_pairs": len(partner),
        "trained_on_this_floor": trained_here,
        "rows": rows,
    }
    if predictions:
        out["predictions"] = [
            {
                "id": i,
                "route": route_name(dirs[i]),
                "subject": dirs[i].subject,
                "goal": dirs[i].goal_region,
                **{row: ends[row].get(i) for row in MODEL_ROWS if row in rows_of},
                **{"swapped:" + row: swapped[row].get(i) for row in MODEL_ROWS if row in rows_of},
                "partner": partner.get(i),
                "partner_goal": dirs[partner[i]].goal_region if i in partner else None,
            }
            for i in test
        ]
    return out


def format_model_table(result: dict) -> str:
    """:func:`evaluate_model`'s rows as a text table (``--json`` has everything)."""
    head = (
        f"{'row':26} {'5 m %':>7} {'10 m %':>7} {'15 m %':>7} {'centroid':>8} {'inside':>7} {'error m':>8} "
        f"{'n':>4} {'swapped':>8} {'partner':>8}"
    )
    lines = [head]
    for r in result["rows"]:
        sw = "" if r.get("swapped_words_success") is None else f"{r['swapped_words_success']:.2f}"
        pg = "" if r.get("swapped_words_partner_goal") is None else f"{r['swapped_words_partner_goal']:.2f}"
        lines.append(
            f"{r['config']:26} {r['success']:7.2f} {r['within_10m']:7.2f} {r['within_15m']:7.2f} "
            f"{r['success_centroid']:8.2f} {r['inside_region']:7.2f} {r['mean_error_m']:8.2f} {r['n']:4d} "
            f"{sw:>8} {pg:>8}"
        )
    lines.append(
        "swapped: the partner's words scored against the direction's own goal (success within 5 m); "
        "partner: the same ends against the partner's goal"
    )
    return "\n".join(lines)
