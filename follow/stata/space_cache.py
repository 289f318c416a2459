"""Where a floor's decoder space comes from: built once per process (:func:`space_of`, over the place graph without
regions, :func:`decoder_places`) or read from the disk cache when it is current (:func:`cached_space`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from routekit.segment.plumbing.atomic_write import atomic_output
from routekit.segment.stata import MAP_FILES

from .model_file import file_sha256

__all__ = ["MAX_MOVE", "decoder_places", "space_of", "SPACE_SCHEMA", "cached_space"]


_SPACES: dict = {}


MAX_MOVE = 30.0
"""Longest move of one SDC, metres (chosen on the start split's training routes: as accurate as unlimited moves
there, in half the time)."""


def decoder_places(env):
    """The place graph the decoder reads (no region shapes a place), built once per environment."""
    pg = getattr(env, "_decoder_places", None)
    if pg is None:
        from routekit.backend.stata.places import place_graph

        pg = place_graph(env.floor, regions=False)
        env._decoder_places = pg
    return pg


def space_of(env):
    """The decoder space of an environment, built once per process (a worker builds it on its first task)."""
    from .space import decoder_space

    key = (str(env.floor.path), env.name, env.graph.number_of_nodes(), env.success_radius)
    if key not in _SPACES:
        _SPACES.clear()
        _SPACES[key] = decoder_space(env, max_move=MAX_MOVE, places=decoder_places(env))
    return _SPACES[key]


SPACE_SCHEMA = "routekit-decoder-space/1"


_SPACE_CODE = (
    "follow/stata/feature_names.py",
    "follow/stata/space.py",
    "follow/stata/space_cache.py",
    "follow/stata/environment.py",
    "follow/environments.py",
    "backend/stata/places.py",
    "backend/stata/floor_map.py",
    "backend/stata/tags.py",
    "backend/stata/roadmap_cache.py",
    "backend/roadmap.py",
    "backend/occupancy.py",
)
"""The sources a decoder space is built by: a change to any of them makes the cached spaces stale."""


def _space_key(env) -> tuple[str, dict]:
    """The cache key of an environment's decoder space: the map files' content, the environment's and the
    roadmap's parameters, the longest move and the sources that build it (never the floor's path or name)."""
    import routekit

    root = Path(routekit.__file__).parent
    floor_dir = Path(env.floor.path)
    meta = {
        "schema": SPACE_SCHEMA,
        "maps": {rel: file_sha256(floor_dir / rel) for rel in MAP_FILES},
        "env": {
            "max_range": env.max_range,
            "node_range": env.node_range,
            "success_radius": env.success_radius,
            "roadmap": env.floor.info.get("params", {}),
        },
        "max_move": MAX_MOVE,
        "code": {rel: file_sha256(root / rel) for rel in _SPACE_CODE},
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
    """:func:`routekit.follow.stata.space_cache.space_of` of an environment, from the disk cache when it is current.

    The cache (``$ROUTEKIT_CACHE_DIR/stata-decoder-spaces/KEY.npz``,
    :func:`routekit.segment.plumbing.disk_cache.cache_root`) is keyed by the content of the floor's map files, the
    environment's parameters and the sources that build the space (:data:`_SPACE_CODE`); every field of the space but
    the environment and its place graph is stored -- arrays as NumPy arrays, tuples as JSON, never a pickle -- and a
    loaded space takes ``env`` and the decoder's place graph of the same floor
    (:func:`~routekit.backend.stata.places.place_graph` without regions). A space with a field of another kind, built
    over another place graph or handed back by ``space_of``'s in-process memo for another environment object (whose
    files may have changed since), is not cached. Building floor 8's space takes about 1.2 s; loading it a few
    hundredths.
    """
    from dataclasses import fields

    import numpy as np

    from .space import DecoderSpace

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
