"""The SAIL landmark lexicon: which landmark value (an object, a floor, a wall painting of the maps) a word of the
directions names, for the grounding features of :mod:`routekit.backend.sail_grounded` (what a path sees is
:func:`routekit.backend.sail_perception.path_perception`).

The lexicon (:func:`learn_lexicon`) is learned inside each leave-one-map-out fold from the two training maps only;
nothing from a test sentence or test path reaches it. Two layers (``rule="names+content"``, the default):

* *names*: a word of the training sentences whose form -- the word itself, or the word without a suffix ``s``,
  ``es``, ``ed``, ``en``, ``y`` or ``ing`` that leaves at least three letters -- is the name of a landmark value of
  the training maps (an object, a floor, a wall painting) names that value ("chairs" the chair, "wooden" the wood
  floor, "fishy" the fish painting). It is the exact and lemma match the direction-following policy uses.
* *content*: any other word names a landmark value when, on the training sentences, the value is in the
  perception of the sentence's gold path (at any pose it passes) much more often when the word is in the sentence
  than otherwise: at least ``min_count`` co-occurrences, a lift ``P(v | w) / P(v)`` of at least ``min_lift``, and
  the value of highest lift wins ("pink" the flower floor, "bench" the sofa). Only content words are learned:
  spaCy's English stop words and tokens with a character other than a letter name nothing, since in two maps a
  word like "three", "in" or "then" co-occurs with whatever those maps' long paths happen to pass.

``rule="learned"`` is the earlier lexicon (the lift rule over every word, no name layer; kept to reproduce its
figures), ``"content"`` and ``"names"`` the two layers alone. A word the training maps never saw names nothing,
and every grounding feature of its chunk is zero, so the decoder falls back to the CRF's own choice.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .maps import Map
from .sail_perception import path_perception

__all__ = ["Lexicon", "LEXICON_RULES", "name_match", "learn_lexicon"]


@dataclass(frozen=True)
class Lexicon:
    """Word -> landmark value, learned from training sentences and their paths (:func:`learn_lexicon`)."""

    names: dict

    def landmarks(self, tokens: Sequence[str]) -> tuple[str, ...]:
        """The landmark values the tokens name, in order, without repeats (unknown words name nothing)."""
        out: list[str] = []
        for t in tokens:
            v = self.names.get(t.lower())
            if v is not None and v not in out:
                out.append(v)
        return tuple(out)


LEXICON_RULES = ("names+content", "content", "names", "learned")
"""The lexicon rules of :func:`learn_lexicon`: the default first."""

_SUFFIXES = ("s", "es", "ed", "en", "y", "ing")


def _landmark_values(floors) -> frozenset[str]:
    """Every object, floor and wall painting of the maps."""
    values: set[str] = set()
    for floor in floors:
        for _, d in floor.graph.nodes(data=True):
            values.update(d.get("objects", ()))
        for _, _, d in floor.graph.edges(data=True):
            values.update(v for v in (d.get("floor"), d.get("wall")) if v)
    return frozenset(values)


def name_match(word: str, values) -> str | None:
    """The landmark value a word's form names: itself or itself without one suffix, at least 3 letters left.

    >>> name_match("wooden", {"wood", "wall"}), name_match("chairs", {"chair"}), name_match("go", {"go"})
    ('wood', 'chair', 'go')
    >>> name_match("is", {"i"}) is None     # "is" minus "s" leaves one letter: not a form of "i"
    True
    """
    word = word.lower()
    forms = [word] + [word[: -len(x)] for x in _SUFFIXES if word.endswith(x) and len(word) - len(x) >= 3]
    hits = sorted(set(forms) & set(values))
    return hits[0] if hits else None


def _lift_names(examples, floor_of: dict[str, Map], min_count: int, min_lift: float, keep) -> dict[str, str]:
    """The content layer: word -> the landmark value of highest lift, over the words ``keep`` accepts."""
    n = len(examples)
    word_count: dict[str, int] = {}
    value_count: dict[str, int] = {}
    joint: dict[tuple[str, str], int] = {}
    for e in examples:
        seen = path_perception(floor_of[e.map], e.path)
        words = {w for w in (t.lower() for t in e.tokens) if keep(w)}
        for v in seen:
            value_count[v] = value_count.get(v, 0) + 1
        for w in words:
            word_count[w] = word_count.get(w, 0) + 1
            for v in seen:
                joint[w, v] = joint.get((w, v), 0) + 1
    best: dict[str, tuple[float, str]] = {}
    for (w, v), c in sorted(joint.items()):  # sorted: ties go to the first value alphabetically
        if c < min_count:
            continue
        lift = (c / word_count[w]) / (value_count[v] / n)
        if lift >= min_lift and (w not in best or lift > best[w][0]):
            best[w] = (lift, v)
    return {w: v for w, (_, v) in best.items()}


def learn_lexicon(
    examples, floor_of: dict[str, Map], *, min_count: int = 3, min_lift: float = 2.0, rule: str = "names+content"
) -> Lexicon:
    """The landmark lexicon of training sentences (see the module docstring): only their words and gold paths.

    Parameters
    ----------
    examples : sequence
        Training sentences with ``tokens``, ``path`` and ``map``.
    floor_of : dict
        Map name -> :class:`~routekit.backend.maps.Map` of the examples' maps.
    min_count, min_lift
        The content layer's thresholds.
    rule : {"names+content", "content", "names", "learned"}
        Which layers (:data:`LEXICON_RULES`); ``learned`` is the lift rule over every word.

    Examples
    --------
    >>> from routekit.backend.sail_perception import _toy
    >>> m = _toy()
    >>> class E:  # a sentence at the sofa whose path sees only it, and one that sees only the wood hall
    ...     def __init__(s, tokens, path): s.tokens, s.path, s.map = tokens, path, "toy"
    >>> ex = [E(("to", "the", "couch"), [(2, 0, 0), (2, 0, 90)])] * 3 + [E(("go", "the", "sofas"), [(0, 0, 180)])] * 3
    >>> learn_lexicon(ex, {"toy": m}).names   # "to" and "go" are stop words; "sofas" is a form of "sofa"
    {'couch': 'sofa', 'sofas': 'sofa'}
    >>> learn_lexicon(ex, {"toy": m}, rule="learned").names   # every word by lift ("the" is everywhere: no lift)
    {'couch': 'sofa', 'go': 'wood', 'sofas': 'wood', 'to': 'sofa'}
    """
    if rule not in LEXICON_RULES:
        raise ValueError(f"lexicon rule must be one of {', '.join(LEXICON_RULES)}, got {rule!r}")
    if rule == "learned":
        return Lexicon(dict(sorted(_lift_names(examples, floor_of, min_count, min_lift, lambda w: True).items())))
    from spacy.lang.en.stop_words import STOP_WORDS

    names: dict[str, str] = {}
    if "content" in rule:
        names.update(
            _lift_names(examples, floor_of, min_count, min_lift, lambda w: w.isalpha() and w not in STOP_WORDS)
        )
    if "names" in rule:
        values = _landmark_values(floor_of[m] for m in sorted({e.map for e in examples}))
        for w in sorted({t.lower() for e in examples for t in e.tokens}):
            v = name_match(w, values)
            if v is not None:
                names[w] = v
    return Lexicon(dict(sorted(names.items())))
