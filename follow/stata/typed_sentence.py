"""Following a typed sentence (:func:`text_sdcs`, :func:`decode_text`, ``policy decode --text``): tokenised as the
corpus directions are (:func:`routekit.segment.tokenize.tokenize_with_offsets`), tagged by the model's tagger, decoded
from a start region with the start heading given (degrees counter-clockwise from +x, map east) or decoded. Only the
floor's map is read: no directions.


:func:`decoded_json` describes a decode (a typed sentence's or a corpus direction's) as JSON.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from routekit.segment.plumbing.errors import ParameterError

from .model_file import DecoderModel

__all__ = ["check_region", "text_sdcs", "decode_text", "decoded_json"]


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
        :func:`routekit.follow.stata.space_cache.space_of` of the floor's environment.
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
    (:meth:`~routekit.follow.stata.decoder.GlobalDecoder.grounded_objects`: name and ``[x, y]``) and its end
    (place, ``[x, y]``, facing in degrees counter-clockwise from +x)."""
    from ..draw import sdc_text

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
