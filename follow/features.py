"""phi(s, a): the feature rows of the imitation-learning paper's Section III-C, as numpy arrays.

Every action's features are computed on its *feature path*: the shortest known path from the place where the
current SDC started to the action's end place, entered with the heading the robot had when the SDC started and
ending in the action's final heading -- "a path from the start of the current SDC to the frontier node ... without
taking previous (potentially backtracking) actions into account". Distances are in the environment's feature
unit (``env.scale``: 10 m on the office floors, 5 steps on SAIL) and clipped at 3 units; angles in quarter turns
(90 degrees = 1), counter-clockwise (left) positive.

A row is ``[base | indicators (x) base]``: the *base* columns below, then the Cartesian product of the current
SDC's verb / spatial-relation indicators with every base column. Because an SDC has few active indicators, rows
are stored factorised -- the dense base block ``B`` (actions x base) and the SDC's active indicator ids --
and :func:`full_rows` expands them to the ``scipy.sparse`` rows of phi; the policy computes
``w . phi = B (w_base + sum_i W_i)`` without expanding.

Base groups (``GROUPS``; each Table I ablation zeroes groups, :data:`ABLATIONS`; the geometric ``path`` and
``landmark`` groups are computed by :mod:`routekit.follow.geometry`):

``path`` -- path geometry
    ``length``; ``net_turn`` (sum of signed turns at every place, the first from the start heading, the last into
    the final heading); ``total_turn`` (sum of their sizes); ``straightness`` (start-end distance / length, 1 for
    an empty path); ``final_cos``, ``final_sin`` of the final heading relative to the start heading and one-hot
    ``final_ahead`` / ``final_left`` / ``final_right`` / ``final_behind`` (the side rule of
    :func:`routekit.backend.actions.relative_side`); ``intersections`` (interior places with a hallway branching
    off, / 3); ``halls_left``, ``halls_right``, ``doors_left``, ``doors_right`` (branches passed at interior places
    on each side, relative to the heading of travel, / 3; counted on the semantic map: the known edges and the
    perceived door objects, :func:`routekit.follow.geometry.path_geometry`); ``ends_door`` with the side the
    door is entered from (``door_left`` / ``door_right`` / ``door_ahead``) and ``door_nth_0`` .. ``door_nth_3``
    (how many doors on that side were passed first: the office's ordinals);
    ``hall_nth_0`` .. ``hall_nth_2`` (hallways passed on the side of the final turn before it); ``dead_end`` (no
    edge ahead of the final pose); ``empty`` (the path has not moved); one-hot ``edges_1`` .. ``edges_4_or_more``
    (edges on the path: SAIL's "two segments", "walk forward once") and ``inter_1`` .. ``inter_3_or_more``
    (intersections passed: "the second intersection") -- the counts a linear cost cannot pick out of the
    continuous ``length`` and ``intersections``.
``landmark`` -- landmark-path geometry (0 with no landmark; ``no_landmark`` is 1 then)
    ``lm_d_start``, ``lm_d_end``, ``lm_d_min`` (distance from the path's start, end and closest point);
    ``lm_towards`` (``d_start - d_end``); bearing of the landmark at the start relative to the start heading and at
    the end relative to the final heading, each one-hot front / left / right / behind; ``lm_at_end`` (``d_end <=``
    0.1 unit); ``lm_past`` (the closest approach lies strictly inside the path, 0.1 unit closer than either end,
    and the landmark is behind at the end); ``lm_through`` (the path comes within 0.1 unit of it and goes on);
    ``lm_around`` (the bearing from the landmark to the path sweeps more than 135 degrees) -- after the
    original group's definitions (``../shared/data/stata8/NOTES.md``).
``similarity`` -- linguistic similarity of the SDC's landmark words and the landmark's name
    (:data:`routekit.follow.lexical.SIMILARITY_FEATURES`: exact, lemma, WordNet path, Wu-Palmer); 0 with no
    landmark or no landmark words.
``similarity_x_landmark`` -- exact and Wu-Palmer similarity times ``lm_at_end``, ``lm_past``, ``lm_through``,
    ``lm_towards`` and ``lm_d_end``: "turning right *and* seeing the elevator".
``decoder`` -- a known-map planner's advice, where the environment has one (``env.planner``, a Stata floor's
    :class:`routekit.follow.stata.planner.DecoderPlanner`; 0 elsewhere): ``dec_end`` (the action ends -- STOP
    and turns: stays -- at the place where the receding-horizon decode of the remaining SDCs over the perceived
    map ends the current SDC) and ``dec_toward`` (metres along the known graph the action gains towards that
    place, / unit, clipped at 3). Filled by :func:`routekit.follow.rollout.follow_dir`.
``stop`` -- only on STOP: ``stop`` (1; the bare STOP indicator, kept in every ablation), and ``stop_canon`` (RMS
    distance between the completed path's ``path`` features and the *canonical path* of the SDC's verb class, the
    mean of the training demonstrations' completed SDC paths of that class), ``stop_d_length``,
    ``stop_d_turn``, ``stop_d_doors`` (the per-feature distances of length, net turn and doors passed), and
    ``stop_empty`` (stopping without having moved).

Indicators: ``v:WORD`` for each verb word, ``r:WORD`` for each spatial-relation word and ``l:WORD`` for ordinal
and side words in the landmark (first, second, ..., last, end, left, right), plus ``last_sdc`` (the direction's
last SDC) and ``unit_last``: the SDC that completes its *unit* -- the front-end chunk (office) or sentence it came
from -- carries the indicators of all the unit's SDCs and ``unit_last``. The vocabulary is the words seen at least
twice in the training SDCs. A *verb class* is the verb's first word plus its first
spatial-relation word if that is a side word (``turn|right``, ``enter|left``, ``go|``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from routekit.segment.sdc import Sdc

from .actions import Action
from .geometry import LANDMARK_GROUP, PATH_GROUP, landmark_geometry, path_geometry

__all__ = ["GROUPS", "BASE_NAMES", "ABLATIONS", "SdcWords", "sdc_words", "FeatureSpace", "full_rows", "verb_class"]

_SIM = ["sim_exact", "sim_lemma", "sim_path", "sim_wup"]
_SIM_X = [
    f"{s}*{g}"
    for s in ("sim_exact", "sim_wup")
    for g in ("lm_at_end", "lm_past", "lm_through", "lm_towards", "lm_d_end")
]
_STOP = ["stop", "stop_canon", "stop_d_length", "stop_d_turn", "stop_d_doors", "stop_empty"]
_SIM_X_COLS = [LANDMARK_GROUP[1:].index(g) for g in ("lm_at_end", "lm_past", "lm_through", "lm_towards", "lm_d_end")]
_DECODER = ["dec_end", "dec_toward"]
GROUPS = {
    "path": PATH_GROUP,
    "landmark": LANDMARK_GROUP,
    "similarity": _SIM,
    "similarity_x_landmark": _SIM_X,
    "stop": _STOP,
    "decoder": _DECODER,
}
BASE_NAMES = tuple(n for g in GROUPS.values() for n in g)
_COL = {n: i for i, n in enumerate(BASE_NAMES)}
_NPATH = len(PATH_GROUP)
ABLATIONS = {
    "complete": {},
    "full-map": {},
    "no-similarity": {"drop": ("similarity", "similarity_x_landmark")},
    "no-stop": {"drop": ("stop",)},
    "no-verbs-relations": {"indicators": False},
    "supervised": {},
    "no-decoder": {"drop": ("decoder",)},
}
"""What each Table I configuration removes from phi (``full-map`` and ``supervised`` change the map and the
learner instead); ``no-decoder`` (not a Table I row) drops the Stata planner's advice."""

_SIDE_WORDS = {"left", "right", "straight", "ahead", "around", "back"}
_CUE_WORDS = {
    "first",
    "second",
    "third",
    "fourth",
    "1st",
    "2nd",
    "3rd",
    "last",
    "end",
    "next",
    "left",
    "right",
    "straight",
    "ahead",
    "far",
    "final",
    "two",
    "three",
    "one",
    "once",
    "twice",
    "four",
    "five",
}
_STOPWORDS = {"the", "a", "an", "your", "to", "of", "on", "at", "in", "you", "that", "this", "it", "its"}


@dataclass(frozen=True)
class SdcWords:
    """The words of one SDC the features read (lower-cased)."""

    verb: tuple[str, ...]
    relation: tuple[str, ...]
    landmark: tuple[str, ...]

    @property
    def verb_class(self) -> str:
        v = self.verb[0] if self.verb else ""
        r = next((w for w in self.relation if w in _SIDE_WORDS), "")
        if not r:
            r = next((w for w in self.verb[1:] if w in _SIDE_WORDS), "")
        return f"{v}|{r}"

    def indicators(self) -> list[str]:
        keys = [f"v:{w}" for w in self.verb if w not in _STOPWORDS]
        keys += [f"r:{w}" for w in self.relation if w not in _STOPWORDS]
        keys += [f"l:{w}" for w in self.landmark if w in _CUE_WORDS]
        return sorted(set(keys))


def sdc_words(sdc: Sdc) -> SdcWords:
    def words(span):
        return tuple(w.lower() for w in span.text.split()) if span is not None and span.text else ()

    return SdcWords(words(sdc.verb), words(sdc.spatial_relation), words(sdc.landmark))


def verb_class(sdc: Sdc) -> str:
    return sdc_words(sdc).verb_class


_SCORER = None


def _similarity_scorer():
    """One :class:`~routekit.follow.lexical.LexicalSimilarity` per process (its memo serves every policy; the scores
    of earlier runs are read from the user cache, :func:`~routekit.follow.lexical.similarity_memo_file`)."""
    global _SCORER
    if _SCORER is None:
        from .lexical import LexicalSimilarity, similarity_memo_file

        _SCORER = LexicalSimilarity(memo_file=similarity_memo_file())
    return _SCORER


@dataclass(eq=False)
class FeatureSpace:
    """The columns of phi: base names, indicator vocabulary, canonical paths, the ablation's masks.

    Parameters
    ----------
    indicators : sequence of str
        The indicator vocabulary (``v:``, ``r:``, ``l:`` keys and ``last_sdc``).
    canonical : dict
        ``{verb class: mean path-group features}``, with ``"*"`` the mean over all classes.
    drop : sequence of str
        Base groups zeroed (ablations).
    use_indicators : bool
        False drops the indicator products (``no-verbs-relations``).
    """

    indicators: tuple[str, ...] = ()
    canonical: dict = field(default_factory=dict)
    drop: tuple[str, ...] = ()
    use_indicators: bool = True

    def __post_init__(self):
        self.ind_index = {k: i for i, k in enumerate(self.indicators)}
        mask = np.ones(len(BASE_NAMES))
        for g in self.drop:
            for n in GROUPS[g]:
                if n != "stop":
                    mask[_COL[n]] = 0.0
        self.mask = mask
        self._sim = None

    @property
    def n_base(self) -> int:
        return len(BASE_NAMES)

    @property
    def n_features(self) -> int:
        return self.n_base * (1 + len(self.indicators))

    def names(self) -> list[str]:
        return list(BASE_NAMES) + [f"{k}*{n}" for k in self.indicators for n in BASE_NAMES]

    def active(self, sdc: Sdc, *, last: bool, unit: Sequence[Sdc] | None = None) -> np.ndarray:
        """Ids of the SDC's indicators in the vocabulary. ``unit``: when the SDC completes its unit (the chunk or
        sentence it came from), all the unit's SDCs, whose indicators it carries, plus ``unit_last``."""
        if not self.use_indicators:
            return np.zeros(0, dtype=np.int64)
        keys = sdc_words(sdc).indicators() + (["last_sdc"] if last else [])
        if unit is not None:
            keys = sorted({k for s in unit for k in sdc_words(s).indicators()} | set(keys) | {"unit_last"})
        return np.array(sorted(self.ind_index[k] for k in keys if k in self.ind_index), dtype=np.int64)

    def similarity(self, words: tuple[str, ...], name: str) -> np.ndarray:
        if self._sim is None:
            self._sim = _similarity_scorer()
        return self._sim.score(list(words), name)

    def rows(self, env, sdc: Sdc, sdc_start_heading: float, actions: Sequence[Action], smap=None) -> np.ndarray:
        """The base block B (len(actions) x n_base), float64, masked by the ablation; ``smap``, the semantic map
        the path features read (:func:`~routekit.follow.geometry.path_geometry`).

        Built block by block: the path rows of every action, the landmark rows of the actions with a landmark,
        one similarity per distinct landmark, their products, then the STOP columns."""
        words = sdc_words(sdc)
        lm_words = tuple(w for w in words.landmark if w not in _STOPWORDS)
        canon = self.canonical.get(words.verb_class, self.canonical.get("*"))
        n = len(actions)
        B = np.zeros((n, self.n_base))
        if not n:
            return B
        h0 = sdc_start_heading
        geo = {}  # one path row per movement: its landmark variants share it
        for a in actions:
            k = (a.path, a.end.heading)
            if k not in geo:
                geo[k] = path_geometry(env, a.path, h0, a.end.heading, smap)
        B[:, :_NPATH] = [geo[a.path, a.end.heading] for a in actions]
        o = _NPATH
        marks = np.array([a.landmark for a in actions])
        with_mark = np.flatnonzero(marks >= 0)
        B[marks < 0, o] = 1.0
        if len(with_mark):
            lm = np.array(
                [
                    landmark_geometry(env, actions[r].path, h0, actions[r].end.heading, actions[r].landmark)
                    for r in with_mark
                ]
            )
            B[with_mark, o + 1 : o + len(LANDMARK_GROUP)] = lm
            if lm_words:
                ids, inverse = np.unique(marks[with_mark], return_inverse=True)
                sim = np.array([self.similarity(lm_words, env.landmarks[i].name) for i in ids])[inverse]
                so = o + len(LANDMARK_GROUP)
                B[with_mark, so : so + 4] = sim
                B[with_mark, so + 4 : so + 14] = (sim[:, [0, 3], None] * lm[:, None, _SIM_X_COLS]).reshape(-1, 10)
        so = _COL["stop"]
        for r in (r for r, a in enumerate(actions) if a.is_stop):
            geo = B[r, :_NPATH]
            B[r, so] = 1.0
            if canon is not None:
                diff = geo - canon
                B[r, so + 1] = float(np.sqrt(np.mean(diff**2)))
                B[r, so + 2] = abs(diff[PATH_GROUP.index("length")])
                B[r, so + 3] = abs(diff[PATH_GROUP.index("net_turn")])
                B[r, so + 4] = abs(diff[PATH_GROUP.index("doors_left")]) + abs(diff[PATH_GROUP.index("doors_right")])
            B[r, so + 5] = geo[PATH_GROUP.index("empty")]
        return B * self.mask

    def to_json(self) -> dict:
        return {
            "indicators": list(self.indicators),
            "canonical": {k: [float(x) for x in v] for k, v in self.canonical.items()},
            "drop": list(self.drop),
            "use_indicators": self.use_indicators,
        }

    @classmethod
    def from_json(cls, doc: dict) -> FeatureSpace:
        return cls(
            indicators=tuple(doc["indicators"]),
            canonical={k: np.asarray(v, dtype=float) for k, v in doc["canonical"].items()},
            drop=tuple(doc["drop"]),
            use_indicators=bool(doc["use_indicators"]),
        )


def full_rows(B: np.ndarray, active: np.ndarray, n_indicators: int) -> sp.csr_matrix:
    """phi as ``scipy.sparse`` rows: ``[B | e_i (x) B for each active indicator i]`` (Section III-C's products).

    Examples
    --------
    >>> B = np.array([[1.0, 2.0]])
    >>> full_rows(B, np.array([1]), 2).toarray().tolist()
    [[1.0, 2.0, 0.0, 0.0, 1.0, 2.0]]
    """
    n, d = B.shape
    ind = np.zeros((1, n_indicators))
    ind[0, active] = 1.0
    return sp.hstack([sp.csr_matrix(B), sp.kron(sp.csr_matrix(ind), sp.csr_matrix(B))], format="csr")


def build_vocabulary(sdcs: Sequence[Sdc], *, min_count: int = 2) -> tuple[str, ...]:
    """Indicator keys seen at least ``min_count`` times in training SDCs, plus ``last_sdc``."""
    counts: dict[str, int] = {}
    for s in sdcs:
        for k in sdc_words(s).indicators():
            counts[k] = counts.get(k, 0) + 1
    return tuple(sorted(k for k, v in counts.items() if v >= min_count)) + ("last_sdc", "unit_last")
