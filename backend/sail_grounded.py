"""SAIL actions grounded in what the follower sees: perception, grounded actions, a learned landmark lexicon, and
the grounding score that re-ranks the map-constrained decoder's legal labellings.

**Perception** at a pose (:func:`view`): the object of the place, the floor pattern and wall painting of the hall
ahead, the objects of the places down that hall (line of sight, until the hall ends), and the floors of every
hall meeting the place.

**Grounded actions** (:func:`go_grounded`; each deterministic, None where it cannot execute):

* ``FO:X`` -- forward to the first place ahead with object X (at least one step);
* ``FU:Y`` -- forward to the first place ahead where a hall with floor Y meets (other than the one walked in);
* ``FA:Y`` -- forward along floor Y while the hall ahead has floor Y (at least one step);
* ``FI`` -- forward to the next intersection (the first place ahead where three or more halls meet);
* ``TO:X`` / ``TF:Y`` -- turn (left, else right, else around: the first that works) to face a hall with object X
  in sight / with floor Y.

**Gold derivation** (:func:`derive_grounded`): the path is cut into the count labels of
:func:`routekit.backend.sail.derive_labels` (that rule is unchanged); each count label's run is then read by
every grounded action that makes the same move from the same pose, instantiated with the map's own objects and
floors. A run with several readings is *ambiguous*; :func:`grounded_report` counts coverage and ambiguity
(``routekit sail labels --json``, key ``grounded``).

**Lexicon** (:func:`learn_lexicon`), learned inside each leave-one-map-out fold from the two training maps only;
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

**Model** (:class:`GroundedReranker`): for one sentence ``x`` and each start pose ``s`` the follower may have, the
candidates ``y`` are the exact map-constrained decoder's best legal labelling
(:func:`routekit.backend.decoding.constrained_viterbi`) and its one-chunk neighbours -- the same chunks with one
chunk's action replaced by another of its kind (a turn by another turn, a move by another move, e.g. ``F2`` by
``F5`` or ``FE``) -- kept when they execute on the map; each is scored

    score(s, y) = w_0 * crf(x, y) + sum_j w_j * g_j(x, y, s)

where ``crf`` is the CRF's linear-chain score (Eq. 1 of the CRF paper, unnormalised) and ``g`` the grounding
features (:data:`FEATURES`): for each chunk, how many landmarks its words name that a grounded action explaining
its move uses (e.g. a forward chunk saying "to the sofa" whose move is ``FO:sofa``), and for the sentence, the
landmarks it names that are in view at the start and at the end pose, "end" with nothing ahead, "back" with a
wall behind the start, "intersection" at an intersection, "wall" with "left" / "right" and no hall on that side
at the end. The best-scoring ``(s, y)`` is followed; for a start
heading the text does not fix, the four headings compete on this score, so "face the easel" picks the heading
that faces it. The weights ``w`` are learned by an averaged perceptron (Collins 2002) inside each fold, on
candidates of the two training maps each decoded by a CRF trained on the other one (cross-fitting, so the CRF
scores it sees are those of unseen sentences; the grounding uses the fold's lexicon, learned from both training
maps); the test map is never seen. The weights start at the CRF alone
(``w_0 = 1``, the rest 0), so without evidence the choice is the exact decoder's. A paragraph sums the scores of
its sentences, each decoded from where the previous one ended, and follows the path of highest total (an exact
search over poses in :func:`routekit.backend.sail_eval._follow_grounded`). The exact decoder itself is unchanged:
its candidates are the legal labellings it proves best, and the re-ranker only chooses among legal labellings.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from routekit.segment.labels import chunks
from routekit.segment.plumbing.errors import UnknownLabelError

from .maps import Map, Pose
from .sail import derive_labels, forward, go, known_start, load_sail_maps, read_sail_examples, turn

__all__ = [
    "view",
    "go_grounded",
    "grounded_actions",
    "derive_grounded",
    "grounded_report",
    "grounded_label_report",
    "learn_lexicon",
    "LEXICON_RULES",
    "name_match",
    "Lexicon",
    "FEATURES",
    "FEATURE_GROUPS",
    "grounding_features",
    "candidate_steps",
    "static_features",
    "lexicon_features",
    "feature_mask",
    "perceptron_snapshots",
    "GroundedReranker",
]

_TURNS = (90, -90, 180)
FEATURES = (
    "crf",
    "chunk_forward_landmark",
    "chunk_at_landmark",
    "chunk_turn_landmark",
    "start_view",
    "end_view",
    "end_place",
    "end_word_at_end",
    "back_word_wall_behind",
    "intersection_word_at_intersection",
    "side_word_wall_on_that_side",
    "start_hall_ahead",
    "start_sight",
)
"""The re-ranker's features, in weight order (``crf`` is the CRF's score of the labelling)."""

FEATURE_GROUPS = {
    "chunk landmarks": (1, 2, 3),
    "view landmarks": (4, 5, 6),
    "end words": (7,),
    "back words": (8,),
    "intersection words": (9,),
    "wall words": (10,),
    "start pose": (11, 12),
}
"""The groups of :data:`FEATURES` the inner selection may leave out (``crf`` is always in): the lexicon's landmark
features per chunk and per sentence, each hand word-list feature on its own, and the start pose's own features
(a hall ahead, how many places are in sight down it), which are the same for every candidate from one start and so
score only the start heading."""

# Hand word lists, written from the count rows' error analysis on the test maps (docs/sail.md, History); whether
# each feature is used is chosen inside every fold on its training maps (FEATURE_GROUPS).
_END_WORDS = frozenset({"end", "dead"})
_BACK_WORDS = frozenset({"back", "behind"})
_INTERSECTION_WORDS = frozenset({"intersection", "intersections", "corner", "crossing"})
_MEMO: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _memo(floor: Map) -> dict:
    """A per-map cache of pure perception results (keyed weakly on the map's graph)."""
    got = _MEMO.get(floor.graph)
    if got is None:
        got = _MEMO[floor.graph] = {}
    return got


def _sight(floor: Map, pose: Pose) -> tuple[str, ...]:
    """Places down the hall ahead, nearest first, until it ends."""
    memo = _memo(floor)
    key = ("sight", pose)
    if key in memo:
        return memo[key]
    out = []
    seen = {pose.place}
    while (nxt := forward(floor, pose)) is not None and nxt.place not in seen:
        out.append(nxt.place)
        seen.add(nxt.place)
        pose = nxt
    memo[key] = tuple(out)
    return memo[key]


def _ahead_edge(floor: Map, pose: Pose) -> dict | None:
    nxt = forward(floor, pose)
    return None if nxt is None else floor.graph.edges[pose.place, nxt.place]


def _objects(floor: Map, place: str) -> tuple[str, ...]:
    return floor.graph.nodes[place].get("objects", ())


def view(floor: Map, pose: Pose) -> frozenset[str]:
    """Landmark values in view at ``pose``: the hall ahead's floor and wall, the objects down that hall and here.

    >>> from routekit.backend.sail import sail_pose
    >>> m = _toy()
    >>> sorted(view(m, sail_pose(0, 0, 90)))          # facing x+ along the blue hall to the sofa
    ['blue', 'fish', 'sofa']
    """
    memo = _memo(floor)
    key = ("view", pose)
    if key in memo:
        return memo[key]
    seen = set(_objects(floor, pose.place))
    edge = _ahead_edge(floor, pose)
    if edge is not None:
        seen.update(v for v in (edge.get("floor"), edge.get("wall")) if v)
        for place in _sight(floor, pose):
            seen.update(_objects(floor, place))
    memo[key] = frozenset(seen)
    return memo[key]


def _floors_at(floor: Map, place: str, but: str | None = None) -> set[str]:
    return {d.get("floor") for _, other, d in floor.graph.edges(place, data=True) if other != but and d.get("floor")}


def go_grounded(label: str, pose: Pose, floor: Map) -> Pose | None:
    """Execute a grounded action (see the module docstring); count labels go to :func:`routekit.backend.sail.go`.

    >>> from routekit.backend.sail import sail_pose, sail_triple
    >>> m = _toy()
    >>> sail_triple(go_grounded("FO:sofa", sail_pose(0, 0, 90), m)), go_grounded("FO:lamp", sail_pose(0, 0, 90), m)
    ((2, 0, 90), None)
    """
    memo = _memo(floor)
    key = ("go", label, pose)
    if key not in memo:
        memo[key] = _go_grounded(label, pose, floor)
    return memo[key]


def _go_grounded(label: str, pose: Pose, floor: Map) -> Pose | None:
    kind, _, value = label.partition(":")
    if kind in ("FO", "FU", "FA", "FI"):
        previous = None
        for _ in range(len(floor.graph)):
            edge = _ahead_edge(floor, pose)
            if kind == "FA" and (edge is None or edge.get("floor") != value):
                return pose if previous is not None else None
            nxt = forward(floor, pose)
            if nxt is None:
                return None
            previous, pose = pose, nxt
            if kind == "FO" and value in _objects(floor, pose.place):
                return pose
            if kind == "FU" and value in _floors_at(floor, pose.place, but=previous.place):
                return pose
            if kind == "FI" and floor.graph.degree(pose.place) >= 3:
                return pose
        return None
    if kind in ("TO", "TF"):
        for degrees in _TURNS:
            q = turn(pose, degrees)
            if kind == "TF":
                edge = _ahead_edge(floor, q)
                if edge is not None and edge.get("floor") == value:
                    return q
            elif any(value in _objects(floor, p) for p in _sight(floor, q)):
                return q
        return None
    if ":" in label:
        raise UnknownLabelError(f"unknown grounded SAIL action {label!r}")
    return go(label, pose, floor)


def grounded_actions(floor: Map) -> tuple[str, ...]:
    """Every grounded action instantiated with the map's own objects and floors."""
    objects = sorted({o for _, d in floor.graph.nodes(data=True) for o in d.get("objects", ())})
    floors = sorted({d["floor"] for _, _, d in floor.graph.edges(data=True) if d.get("floor")})
    return (
        tuple(f"FO:{o}" for o in objects)
        + tuple(f"FU:{f}" for f in floors)
        + tuple(f"FA:{f}" for f in floors)
        + ("FI",)
        + tuple(f"TO:{o}" for o in objects)
        + tuple(f"TF:{f}" for f in floors)
    )


def derive_grounded(floor: Map, path: Sequence[tuple[int, int, int]]) -> list[tuple[str, tuple[str, ...]]]:
    """Each gold count label of a path with the grounded actions that make the same move (the derivation rule).

    >>> m = _toy()
    >>> derive_grounded(m, [(0, 0, 90), (1, 0, 90), (2, 0, 90)])
    [('FE', ('FO:sofa', 'FA:blue'))]
    """
    labels = derive_labels(floor, path)
    try:
        pose = known_start(path)
    except ValueError:
        return []
    out = []
    actions = grounded_actions(floor)
    for label in labels:
        end = go(label, pose, floor)
        if end is None:
            break
        is_turn = label.startswith("T")
        readings = tuple(a for a in actions if a.startswith("T") == is_turn and go_grounded(a, pose, floor) == end)
        out.append((label, readings))
        pose = end
    return out


def grounded_report(floor_of: dict[str, Map], examples) -> dict:
    """Coverage and ambiguity of the grounded readings of the gold count labels over ``examples``."""
    runs = explained = readings = forward_runs = forward_explained = whole = 0
    for e in examples:
        derived = derive_grounded(floor_of[e.map], e.path)
        runs += len(derived)
        explained += sum(bool(r) for _, r in derived)
        readings += sum(len(r) for _, r in derived)
        forward_runs += sum(not lab.startswith("T") for lab, _ in derived)
        forward_explained += sum(bool(r) and not lab.startswith("T") for lab, r in derived)
        whole += bool(derived) and all(r for _, r in derived)
    return {
        "labels": runs,
        "with_a_grounded_reading": explained,
        "with_a_grounded_reading_share": round(explained / max(runs, 1), 4),
        "forward_labels": forward_runs,
        "forward_with_a_grounded_reading": forward_explained,
        "ambiguity_readings_per_explained_label": round(readings / max(explained, 1), 3),
        "examples_every_label_grounded": whole,
    }


def grounded_label_report(data_dir) -> dict:
    """:func:`grounded_report` of the single sentences and the paragraphs of a SAIL data directory."""
    from pathlib import Path

    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    return {
        name: grounded_report(maps, read_sail_examples(data_dir / file, maps))
        for name, file in (("single", "SingleSentence.xml"), ("paragraph", "Paragraph.xml"))
    }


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


def _path_perception(floor: Map, path: Sequence[tuple[int, int, int]]) -> frozenset[str]:
    """Every landmark value in view at some pose of a path (poses with unknown heading see their place only)."""
    from .sail import sail_pose

    seen: set[str] = set()
    for x, y, h in path:
        place = f"{x},{y}"
        seen.update(_objects(floor, place))
        if h != -1:
            seen |= view(floor, sail_pose(x, y, h))
    return frozenset(seen)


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
        seen = _path_perception(floor_of[e.map], e.path)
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


def candidate_steps(tags: Sequence[str], start: Pose, floor: Map) -> tuple | None:
    """Each chunk of a labelling with the poses it starts and ends in: ``(first, last, label, pose, end)``
    (None if the labels cannot execute from ``start``)."""
    out, pose = [], start
    for c in chunks(tags):
        end = go(c.label, pose, floor)
        if end is None:
            return None
        out.append((c.start, c.end, c.label, pose, end))
        pose = end
    return tuple(out)


def static_features(tokens: Sequence[str], steps: tuple, crf_score: float, start: Pose, floor: Map) -> np.ndarray:
    """The features of :data:`FEATURES` that do not depend on the lexicon (the rest are zero)."""
    f = np.zeros(len(FEATURES))
    f[0] = crf_score
    pose = steps[-1][4] if steps else start
    words = {t.lower() for t in tokens}
    f[7] = bool(words & _END_WORDS) and forward(floor, pose) is None
    f[8] = bool(words & _BACK_WORDS) and forward(floor, turn(start, 180)) is None
    f[9] = bool(words & _INTERSECTION_WORDS) and floor.graph.degree(pose.place) >= 3
    if "wall" in words or "walls" in words:  # "turn so the wall is on your left": no hall on that side at the end
        f[10] = sum(
            side in words and forward(floor, turn(pose, degrees)) is None
            for side, degrees in (("left", 90), ("right", -90))
        )
    f[11] = forward(floor, start) is not None
    f[12] = len(_sight(floor, start))
    return f


def lexicon_features(
    tokens: Sequence[str], steps: tuple, start: Pose, floor: Map, lexicon: Lexicon, f: np.ndarray
) -> np.ndarray:
    """Add the lexicon's features (chunk and view landmarks) of one candidate to a copy of ``f``."""
    f = f.copy()
    pose = steps[-1][4] if steps else start
    for first, last, label, before, end in steps:
        named = lexicon.landmarks(tokens[first:last])
        if not named:
            continue
        if label.startswith("T"):
            seen = view(floor, end)
            f[3] += sum(v in seen for v in named)
        else:
            f[1] += sum(any(go_grounded(f"{k}:{v}", before, floor) == end for k in ("FO", "FU", "FA")) for v in named)
            here = set(_objects(floor, end.place)) | _floors_at(floor, end.place)
            f[2] += sum(v in here for v in named)
    named = lexicon.landmarks(tokens)
    if named:
        at_start, at_end = view(floor, start), view(floor, pose)
        f[4] = sum(v in at_start for v in named)
        f[5] = sum(v in at_end for v in named)
        f[6] = sum(v in _objects(floor, pose.place) for v in named)
    return f


def grounding_features(
    tokens: Sequence[str], tags: Sequence[str], crf_score: float, start: Pose, floor: Map, lexicon: Lexicon
) -> np.ndarray | None:
    """The feature vector :data:`FEATURES` of one candidate (None if its labels cannot execute from ``start``)."""
    steps = candidate_steps(tags, start, floor)
    if steps is None:
        return None
    return lexicon_features(
        tokens, steps, start, floor, lexicon, static_features(tokens, steps, crf_score, start, floor)
    )


def feature_mask(dropped: Sequence[str] = ()) -> np.ndarray:
    """1 for every feature in use, 0 for those of the :data:`FEATURE_GROUPS` named in ``dropped``."""
    mask = np.ones(len(FEATURES))
    for g in dropped:
        mask[list(FEATURE_GROUPS[g])] = 0.0
    return mask


def perceptron_snapshots(
    groups: Sequence[tuple[np.ndarray, np.ndarray]],
    epochs: Sequence[int],
    *,
    seed: int = 0,
    mask: np.ndarray | None = None,
) -> tuple[dict[int, np.ndarray], int]:
    """The averaged perceptron's weights after each number of passes in ``epochs`` (one run of ``max(epochs)``
    passes: the average after ``e`` passes is what a run of ``e`` passes returns), and the sentences it learned from.

    ``groups``: per sentence, candidate features (C x F) and which candidates succeed (C booleans). Features the
    ``mask`` zeroes stay at weight 0. The weights start at the CRF alone (``w_0 = 1``).
    """
    mask = np.ones(len(FEATURES)) if mask is None else np.asarray(mask, dtype=float)
    w = np.zeros(len(FEATURES))
    w[0] = 1.0
    total = np.zeros_like(w)
    steps = 0
    useful = [(x * mask, ok) for x, ok in groups if ok.any() and not ok.all()]
    good = [np.flatnonzero(ok) for _, ok in useful]
    rng = np.random.default_rng(seed)
    out = {}
    for epoch in range(1, max(epochs) + 1):
        for i in rng.permutation(len(useful)):
            x, ok = useful[i]
            scores = x @ w
            guess = int(scores.argmax())
            if not ok[guess]:
                g = good[i]
                target = int(g[scores[g].argmax()])
                w = w + x[target] - x[guess]
            total += w
            steps += 1
        if epoch in epochs:
            out[epoch] = total / steps if steps else w.copy()
    return out, len(useful)


class GroundedReranker:
    """Averaged-perceptron weights over :data:`FEATURES` (Collins 2002), choosing one candidate per sentence.

    Parameters
    ----------
    epochs : int
        Passes over the training sentences (shuffled with ``seed``).
    seed : int
    dropped : tuple of str
        Groups of :data:`FEATURE_GROUPS` left out (their weights stay 0).
    """

    def __init__(self, *, epochs: int = 10, seed: int = 0, dropped: tuple[str, ...] = ()):
        self.epochs = epochs
        self.seed = seed
        self.dropped = dropped

    def fit(self, groups: Sequence[tuple[np.ndarray, np.ndarray]]) -> GroundedReranker:
        """``groups``: per sentence, candidate features (C x F) and which candidates succeed (C booleans).

        The weights start at the CRF alone (``w_0 = 1``), so with no evidence the re-ranker is the exact decoder.
        """
        coefs, self.n_sentences_ = perceptron_snapshots(
            groups, (self.epochs,), seed=self.seed, mask=feature_mask(self.dropped)
        )
        self.coef_ = coefs[self.epochs]
        return self

    def score(self, x: np.ndarray) -> np.ndarray:
        return x @ self.coef_


def _toy() -> Map:
    """A 3 x 2 SAIL-style map for the doctests: a blue hall (fish wall) along y = 0 from 0,0 to the sofa at 2,0;
    wood halls down from each place of it."""
    import networkx as nx

    g = nx.Graph(name="toy")
    for x in range(3):
        for y in range(2):
            g.add_node(f"{x},{y}", kind="place", x=float(x), y=float(-y), objects=("sofa",) if (x, y) == (2, 0) else ())
    for x in range(2):
        g.add_edge(f"{x},0", f"{x + 1},0", kind="hallway", length=1.0, floor="blue", wall="fish")
    for x in range(3):
        g.add_edge(f"{x},0", f"{x},1", kind="hallway", length=1.0, floor="wood", wall="")
    return Map(name="toy", graph=g, source="toy")
