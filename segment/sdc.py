"""Spatial Description Clauses (SDCs): figure, verb, spatial relation, landmark.

The imitation-learning paper represents a direction as a sequence of SDCs, each with up to four fields
(Kollar et al. 2010): the *figure* (what moves, usually "you"), the *verb* ("walk", "turn left"), the *spatial
relation* ("through", "past", "until") and the *landmark* ("the door near the elevators"). Here each field is
an optional token span of the direction with its text, and SDCs are kept in the order the direction gives them.

Extraction has two parts: a field tagger marks spans with BIO tags of the four field types (``F``, ``V``,
``SR``, ``L``) -- the CRF of the front end, or the rule extractor -- and :func:`group_fields` groups the spans
into SDCs the way the Stata annotators did:

* fields of one SDC come in the order figure, verb, spatial relation, landmark;
* a figure or a verb that comes after a later field starts a new SDC (a verb joins an SDC holding only a figure);
* a spatial relation after a spatial relation or a landmark starts a new SDC that *shares* the open SDC's verb
  and figure ("go out the doors toward the elevators" is two SDCs with one verb);
* a landmark after a landmark starts a new SDC of its own.

Scores (:func:`score_sdcs`): an SDC is correct when all four fields equal the gold spans (empty equals empty);
the lenient variant needs each field to overlap (or both to be empty), matching SDCs one to one; per field,
the distinct spans of that field are matched exactly. Figures are percentages.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from .labels import Chunk, chunks

__all__ = [
    "FIELDS",
    "FIELD_TAGS",
    "Span",
    "Sdc",
    "group_fields",
    "sdc_tags",
    "score_sdcs",
    "RuleSdcExtractor",
    "to_sdcs",
    "SPATIAL_RELATIONS",
    "MOTION_VERBS",
]

FIELDS = ("figure", "verb", "spatial_relation", "landmark")
FIELD_TAGS = {"figure": "F", "verb": "V", "spatial_relation": "SR", "landmark": "L"}
_FIELD_OF_TAG = {v: k for k, v in FIELD_TAGS.items()}
_ORDER = {f: i for i, f in enumerate(FIELDS)}


@dataclass(frozen=True, order=True)
class Span:
    """Tokens ``[start, end)`` of a direction and their text; ``start is None`` for a field implied, not written
    (e.g. the verb "enter" of a bare "second door on the right" chunk labelled EDR2)."""

    start: int | None
    end: int | None
    text: str = field(default="", compare=False)

    def overlaps(self, other: Span) -> bool:
        if self.start is None or other.start is None:
            return False
        return self.start < other.end and other.start < self.end

    @property
    def key(self):
        return (self.start, self.end) if self.start is not None else ("implied", self.text)


@dataclass(frozen=True)
class Sdc:
    """One Spatial Description Clause: each field an optional :class:`Span`."""

    figure: Span | None = None
    verb: Span | None = None
    spatial_relation: Span | None = None
    landmark: Span | None = None

    def fields(self) -> dict[str, Span | None]:
        return {f: getattr(self, f) for f in FIELDS}

    def key(self) -> tuple:
        """The four fields' spans, for exact matching."""
        return tuple(
            None if s is None else s.key for s in (self.figure, self.verb, self.spatial_relation, self.landmark)
        )

    def __str__(self) -> str:
        parts = [f"{f}={s.text!r}" for f, s in self.fields().items() if s is not None]
        return "SDC(" + ", ".join(parts) + ")"


def group_fields(spans: Iterable[tuple[str, Span]]) -> list[Sdc]:
    """Group ``(field, span)`` pairs, in text order, into SDCs by the annotators' rule (module docstring).

    Examples
    --------
    >>> t = "go out the doors toward the elevators".split()
    >>> sp = lambda a, b: Span(a, b, " ".join(t[a:b]))
    >>> for s in group_fields([("verb", sp(0, 1)), ("spatial_relation", sp(1, 2)), ("landmark", sp(2, 4)),
    ...                        ("spatial_relation", sp(4, 5)), ("landmark", sp(5, 7))]):
    ...     print(s)
    SDC(verb='go', spatial_relation='out', landmark='the doors')
    SDC(verb='go', spatial_relation='toward', landmark='the elevators')
    """
    out: list[Sdc] = []
    cur: dict[str, Span | None] = {}

    def close():
        if any(v is not None for v in cur.values()):
            out.append(Sdc(**cur))

    for name, span in spans:
        if name not in _ORDER:
            raise ValueError(f"unknown SDC field {name!r}")
        later = [f for f, v in cur.items() if v is not None and _ORDER[f] >= _ORDER[name]]
        if not later:
            cur[name] = span
            continue
        if name == "spatial_relation":
            shared = {"figure": cur.get("figure"), "verb": cur.get("verb")}
            close()
            cur = {**shared, "spatial_relation": span}
        else:
            close()
            cur = {name: span}
    close()
    return out


def sdc_tags(n_tokens: int, sdcs: Sequence[Sdc]) -> list[str]:
    """BIO field tags for training a tagger: each token takes the innermost (shortest) field span covering it."""
    best = [None] * n_tokens
    for sdc in sdcs:
        for name, span in sdc.fields().items():
            if span is None or span.start is None:
                continue
            size = span.end - span.start
            for i in range(span.start, min(span.end, n_tokens)):
                if best[i] is None or size < best[i][0]:
                    best[i] = (size, span.start, FIELD_TAGS[name])
    tags = []
    for i, b in enumerate(best):
        if b is None:
            tags.append("O")
        else:
            _, start, tag = b
            tags.append(("B-" if i == start or best[i - 1] != b else "I-") + tag)
    return tags


def spans_from_tags(tokens: Sequence[str], tags: Sequence[str]) -> list[tuple[str, Span]]:
    """``(field, span)`` pairs of a BIO field tagging, in order (chunks read as conlleval reads them)."""
    return [(_FIELD_OF_TAG[c.label], Span(c.start, c.end, " ".join(tokens[c.start : c.end]))) for c in chunks(tags)]


def _prf(correct_p: int, n_pred: int, correct_g: int, n_gold: int) -> dict:
    p = 100.0 * correct_p / n_pred if n_pred else 0.0
    r = 100.0 * correct_g / n_gold if n_gold else 0.0
    f = 2 * p * r / (p + r) if p + r else 0.0
    return {"precision": round(p, 2), "recall": round(r, 2), "f1": round(f, 2)}


def _lenient_match(a: Sdc, b: Sdc) -> bool:
    for x, y in zip(a.fields().values(), b.fields().values()):
        if (x is None) != (y is None):
            return False
        if x is not None and not (x.key == y.key or x.overlaps(y)):
            return False
    return True


def score_sdcs(gold: Sequence[Sequence[Sdc]], predicted: Sequence[Sequence[Sdc]]) -> dict:
    """``{"sdc", "lenient", "fields": {field: {...}}}`` over directions (see the module docstring)."""
    if len(gold) != len(predicted):
        raise ValueError(f"{len(gold)} gold directions but {len(predicted)} predicted")
    strict = [0, 0, 0]
    lenient = [0, 0, 0]
    per_field = {f: [0, 0, 0] for f in FIELDS}
    for g, p in zip(gold, predicted):
        gk, pk = Counter(s.key() for s in g), Counter(s.key() for s in p)
        strict[0] += sum((gk & pk).values())
        strict[1] += len(p)
        strict[2] += len(g)
        unused = list(g)
        hits = 0
        for s in p:
            for j, t in enumerate(unused):
                if _lenient_match(s, t):
                    hits += 1
                    del unused[j]
                    break
        lenient[0] += hits
        lenient[1] += len(p)
        lenient[2] += len(g)
        for f in FIELDS:
            gs = {getattr(s, f).key for s in g if getattr(s, f) is not None}
            ps = {getattr(s, f).key for s in p if getattr(s, f) is not None}
            per_field[f][0] += len(gs & ps)
            per_field[f][1] += len(ps)
            per_field[f][2] += len(gs)
    return {
        "sdc": _prf(strict[0], strict[1], strict[0], strict[2]),
        "lenient": _prf(lenient[0], lenient[1], lenient[0], lenient[2]),
        "fields": {f: _prf(c[0], c[1], c[0], c[2])["f1"] for f, c in per_field.items()},
    }


SPATIAL_RELATIONS = frozenset(
    """through past to toward towards until into onto down along at on in by across around
behind beside near from out up left right straight ahead between after before over under next opposite inside outside
end""".split()
)
"""A small lexicon of spatial relations (also a feature for the CRF tagger)."""
MOTION_VERBS = frozenset(
    """walk go turn take continue enter pass head follow exit leave proceed keep make move go
come reach stop bear veer stay hang cross climb enter get find see look face""".split()
)
"""A small lexicon of motion verbs (also a feature for the CRF tagger)."""
_FIGURES = frozenset({"you", "yourself"})
_STOP = frozenset({".", ",", ";", "!", "?", "and", "then", "(", ")", '"'})
_DETERMINERS = frozenset({"the", "your", "my", "a", "his", "her", "their"})
_THING_WORDS = {
    "ED": frozenset({"door", "doors", "office", "offices", "room", "rooms", "doorway", "doorways", "one"}),
    "GH": frozenset({"hall", "halls", "hallway", "hallways", "corridor", "corridors", "passage", "turn", "one"}),
}
_ORDINAL_WORDS = frozenset({"first", "second", "third", "1st", "2nd", "3rd", "last", "next"})


class RuleSdcExtractor:
    """The rule-only baseline: lexicon verbs, spatial relations and "you"; the words after a spatial relation up
    to the next cue or clause break are its landmark. ``fit`` learns nothing."""

    def fit(self, X=None, y=None) -> RuleSdcExtractor:
        return self

    def predict_one(self, tokens: Sequence[str]) -> list[str]:
        tags = ["O"] * len(tokens)
        low = [t.lower() for t in tokens]
        i = 0
        while i < len(low):
            w = low[i]
            if w in _FIGURES:
                tags[i] = "B-F"
            elif w in MOTION_VERBS:
                tags[i] = "B-V"
                if i + 1 < len(low) and low[i + 1] in ("left", "right", "around", "straight"):
                    tags[i + 1] = "I-V"
                    i += 1
            elif w in SPATIAL_RELATIONS and not (w in ("left", "right") and i and low[i - 1] in _DETERMINERS):
                tags[i] = "B-SR"
                j = i + 1
                start = None
                while (
                    j < len(low)
                    and low[j] not in _STOP
                    and low[j] not in MOTION_VERBS
                    and low[j] not in _FIGURES
                    and not (low[j] in SPATIAL_RELATIONS and low[j - 1] not in _DETERMINERS)
                ):
                    tags[j] = "I-L" if start is not None else "B-L"
                    start = j if start is None else start
                    j += 1
                i = j - 1
            i += 1
        return tags

    def predict(self, X) -> list[list[str]]:
        return [self.predict_one([t if isinstance(t, str) else t[0] for t in x]) for x in X]


_LABEL_FIELDS = {"GH": ("turn", "hallway"), "ED": ("enter", "door")}
_SIDES = {"L": "left", "R": "right", "S": "straight ahead"}
_SIDE_WORDS = frozenset({"left", "right", "straight", "ahead"})
_LABEL_ORDINALS = {"1": "first", "2": "second", "3": "third", "Z": "last"}
_COUNT_WORDS = frozenset({"two", "three", "once", "twice", "end", "final", "far"})


def _words(span: Span | None) -> set[str]:
    return {w.lower() for w in span.text.split()} if span is not None and span.text else set()


def _thing_span(tokens: Sequence[str], c: Chunk, words: frozenset) -> Span | None:
    """The chunk's last door (or hallway) word with the ordinal or determiner before it: "second door"."""
    hits = [i for i in range(c.start, c.end) if tokens[i].lower() in words]
    if not hits:
        return None
    end = hits[-1] + 1
    start = hits[-1]
    while start > c.start and tokens[start - 1].lower() in (_ORDINAL_WORDS | _DETERMINERS):
        start -= 1
    return Span(start, end, " ".join(tokens[start:end]))


def to_sdcs(
    tokens: Sequence[str], action_chunks: Sequence[Chunk], field_tags: Sequence[str] | None = None
) -> list[Sdc]:
    """SDCs of the front end's action chunks: one or more per chunk, with fields the words leave implicit filled in
    from the action label.

    ``field_tags`` (BIO field tags for ``tokens``, from an SDC tagger) supply the written fields; without them the
    rule extractor does. Within each chunk the fields are grouped by :func:`group_fields`; then the *last* SDC of
    the chunk -- the one that completes the action -- gets an implied verb ("enter" for ED labels, "turn" for GH
    labels with a side) wherever the words gave none, and as landmark the chunk's door (hallway) words with their
    ordinal ("second door") when the written landmark names no door (hallway), or an implied "door" ("hallway")
    when the words have none. The label's side and ordinal are never lost: when neither the SDC's spatial relation
    nor its verb has a side word, the relation becomes the implied written relation plus the side ("on right" for
    "on the right", whose "the right" the rule extractor reads as a landmark and the door words replace); when
    the landmark has no ordinal or count word, the label's ordinal is prefixed as implied ("third that one" for
    EDL3's "go into that one"; Z reads "last").

    Examples
    --------
    >>> toks = "second door on the right".split()
    >>> (s,) = to_sdcs(toks, [Chunk(0, 5, "EDR2")])
    >>> (s.verb.text, s.verb.start, s.spatial_relation.text, s.landmark.text)
    ('enter', None, 'on right', 'second door')
    >>> (s,) = to_sdcs("go into that one".split(), [Chunk(0, 4, "EDL3")])
    >>> (s.spatial_relation.text, s.landmark.text)
    ('into left', 'third that one')
    """
    if field_tags is None:
        field_tags = RuleSdcExtractor().predict_one(list(tokens))
    if len(field_tags) != len(tokens):
        raise ValueError(f"{len(field_tags)} field tags for {len(tokens)} tokens")
    out: list[Sdc] = []
    for c in action_chunks:
        inside = [("O" if i < c.start or i >= c.end else t) for i, t in enumerate(field_tags)]
        sdcs = group_fields(spans_from_tags(tokens, inside))
        verb, thing = _LABEL_FIELDS.get(c.label[:2], ("go", "place"))
        side = _SIDES.get(c.label[2:3]) if len(c.label) >= 3 else None
        last = sdcs[-1] if sdcs else Sdc()
        landmark = last.landmark
        words = _THING_WORDS.get(c.label[:2], frozenset())
        if landmark is None or not words & {t.lower() for t in tokens[landmark.start : landmark.end]}:
            landmark = _thing_span(tokens, c, words) or landmark or Span(None, None, thing)
        relation = last.spatial_relation
        if side and not _words(relation) & _SIDE_WORDS and not _words(last.verb) & _SIDE_WORDS:
            relation = Span(None, None, f"{relation.text} {side}" if relation is not None else side)
        ordinal = _LABEL_ORDINALS.get(c.label[3:4]) if len(c.label) >= 4 else None
        if ordinal and not _words(landmark) & (_ORDINAL_WORDS | _COUNT_WORDS):
            head, _, rest = landmark.text.partition(" ")
            text = f"{head} {ordinal} {rest}" if rest and head.lower() in _DETERMINERS else f"{ordinal} {landmark.text}"
            landmark = Span(None, None, text)
        filled = Sdc(
            figure=last.figure,
            verb=last.verb or Span(None, None, verb if side or c.label.startswith("ED") else "go"),
            spatial_relation=relation,
            landmark=landmark,
        )
        out.extend(sdcs[:-1] + [filled])
    return out
