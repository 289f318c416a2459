"""Decoding a whole direction over a known floor map: a global, learned chain over (SDC, place, heading).

Kollar et al. (2010)'s *global inference* -- choose the path through the known map and the alignment of SDCs to its
segments that together maximise a score -- with the CRF paper's map-constrained decoding (Algorithm 4.1) lifted
from chunk labels to SDCs, and weights learned instead of set by hand.

**States** are ``(place, facing)``: the places of :func:`routekit.backend.stata.places.place_graph`
(intersections, doors, dead ends, region anchors, open areas) and, at each, the headings along its roadmap edges,
either way. **Transitions**: SDC ``k`` either *stays* (keeps or turns to another heading at the same place: "turn
left", "with your back to the windows") or *moves* along the shortest roadmap path to another place, arriving
facing along the path's last edge. The start place is the start region's anchor; the start heading is decoded
jointly (every heading at the start is a start state, scored by what the SDCs say).

**Score** of a transition for SDC ``k``: ``phi(t, k) . (w_0 + sum_{i in I_k} w_i)`` -- every feature crossed with
the SDC's active indicators ``I_k`` (its verb, spatial-relation and cue words as
:meth:`routekit.follow.features.SdcWords.indicators` gives them, seen at least twice in training, plus ``first``,
``last`` and ``no-landmark``), the shape of the imitation-learning paper's phi (Section III-C). ``phi`` has:

- geometry of the transition (:data:`~routekit.follow.stata.feature_names.GEOMETRY`): stay / turn in place left, right
  or back; length (metres / 10, and four bins); the departure turn against the facing and the arrival heading against it
  (ahead, left, right, back); the signed sum of turns and the number of turns over 45 degrees; intersections passed
  (distinct intersection clusters among the path's interior nodes; one-hot 0 / 1 / 2 / 3+); doors passed on the left, on
  the right, walked through; what the segment ends at (intersection, door, dead end, region, open area), the side of the
  door it ends at and its ordinal among the doors on that side ("the second door on the right");
- the landmark against the segment (:data:`~routekit.follow.stata.feature_names.LANDMARK`): grounding at the end place
  (the best object seen from it, within ``sight`` metres along the line of sight, by WordNet similarity times nearness),
  near the end (3 m), along the path (past, through), in front of and behind the arrival facing ("towards", "with your
  back to"), how much nearer the segment brings the nearest grounding object, and the same at the end and along the path
  with the learned word -> object-tag lexicon instead of WordNet.

**Decoding** is exact Viterbi over the chain (:func:`~routekit.follow.stata.viterbi.viterbi`), or the k best paths by
list Viterbi (:func:`~routekit.follow.stata.viterbi.kbest`); ``final`` restricts the last state (the goal region, in
training).

**Learning** (:class:`GlobalDecoder`): by default (``learner="marginal"``, issue 33) the alignment is summed over rather
than maximised: stochastic gradient ascent on ``log p(goal | words) = log Z_goal - log Z``
(:mod:`routekit.follow.stata.marginal`), from the prior with an L2 penalty toward it. With ``learner="perceptron"``: an
averaged latent structured perceptron (Collins 2002; the latent alignment as in Liang et al. 2006's bridging updates):
on each training direction the *target* is the best-scoring path under the current weights that ends in the goal region,
the *prediction* the best path with a margin (a cost of 1 on ending more than ``success_radius`` from the goal:
loss-augmented decoding); a difference updates the weights by ``phi(target) - phi(prediction)``. Two stages: the first
learns with WordNet grounding only; the word -> object-tag lexicon is then counted from the first stage's target
alignments (landmark words against the tags of the objects seen at each aligned segment's end, normalised PMI, as
``backend/sail_grounded.py`` learns SAIL's), and the second stage learns again with both. Everything it fits reads the
training directions only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from sklearn.base import BaseEstimator

from .feature_names import FEATURES, GEOMETRY
from .grounding import SdcInput, grounding, landmark_columns, object_scores, sdc_inputs, transition_scores
from .lexicon import learn_lexicon
from .marginal import goal_gradient
from .prior import LEARNED, prior_weights
from .space import DecoderSpace, wrap_degrees
from .viterbi import Decoded, backtrack, best_end, best_state, forward, kbest, viterbi

__all__ = ["GlobalDecoder", "goal_alignment", "check_decoder_params", "LEARNERS", "NORMALISE", "LEARN_ROWS"]

LEARNERS = ("marginal", "perceptron")
"""What :class:`GlobalDecoder`'s ``learner`` may be."""
NORMALISE = ("none", "factor", "sdc")
"""What :class:`GlobalDecoder`'s ``normalise`` may be."""
LEARN_ROWS = ("all", "base")
"""What :class:`GlobalDecoder`'s ``learn_rows`` may be."""


def check_decoder_params(params: dict) -> None:
    """Raise a one-line :class:`~routekit.segment.plumbing.errors.ParameterError`, naming the bad name or value and
    the valid ones, when ``params`` has a name :class:`GlobalDecoder` does not take, or a ``learner``, ``learn``,
    ``normalise`` or ``learn_rows`` it cannot use.

    Examples
    --------
    >>> check_decoder_params({"epochs": 1, "learner": "perceptron"})
    >>> check_decoder_params({"learner": "adam"})
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ParameterError: unknown decoder learner 'adam' (valid: marginal, perceptron)
    """
    from routekit.segment.plumbing.errors import ParameterError

    names = GlobalDecoder._param_names()
    for name in params:
        if name not in names:
            raise ParameterError(f"unknown decoder parameter {name!r} (valid: {', '.join(names)})")
    choices = {"learner": LEARNERS, "learn": ("all", *LEARNED), "normalise": NORMALISE, "learn_rows": LEARN_ROWS}
    for name, valid in choices.items():
        if name in params and params[name] not in valid:
            raise ParameterError(f"unknown decoder {name} {params[name]!r} (valid: {', '.join(valid)})")


@dataclass
class _Direction:
    inputs: list
    rows: list
    start_states: np.ndarray
    final: np.ndarray
    bonus: np.ndarray


class GlobalDecoder(BaseEstimator):
    """The learned global decoder (module docstring), a scikit-learn estimator: the constructor only stores its
    parameters, :meth:`fit` checks them before any work and returns self, fitted attributes end in ``_``, and
    :func:`sklearn.base.clone` gives an unfitted copy with equal parameters.

    Parameters
    ----------
    epochs : int, default 2
        Passes over the training directions per stage.
    lexicon : bool, default True
        Learn the word -> object-tag lexicon (second stage); False keeps WordNet grounding alone.
    margin : float, default 1.0
        Cost added, in loss-augmented decoding, to ending more than ``success_radius`` from the goal region.
    min_count : int, default 2
        Indicator words seen fewer times in the training SDCs are dropped.
    prior : bool, default True
        Start from :data:`PRIOR` (else from zero).
    rate : float, default 0.1
        Step of each update (the perceptron's, or the marginal learner's gradient step).
    learn : str, default "grounding"
        Which columns learning moves: ``"all"``, or a key of :data:`LEARNED` (the rest keep the prior).
    seed : int, default 0
        Order of the training directions in each pass.
    learner : str, default "marginal"
        ``"marginal"``: stochastic gradient ascent on ``log p(goal | words)`` summed over alignments
        (:mod:`routekit.follow.stata.marginal`), with an L2 penalty toward the prior; ``"perceptron"``: the
        latent structured perceptron (hard EM) of issue 25.
    l2 : float, default 3.0
        The marginal learner's L2 strength toward the prior weights (per pass over the data).
    normalise : str, default "none"
        ``"factor"`` or ``"sdc"``: each factor's (or the whole) score as a log-probability over the transitions
        leaving a state. Tried in issue 33 and not adopted (docs/stata-decoder.md, "What was tried").
    learn_rows : str, default "all"
        ``"base"``: the marginal learner moves only the base row, never an indicator word's (tried, not adopted).

    The perceptron's defaults were chosen on the start split's five *training* routes alone (leave one of them out,
    train on the other four; ``docs/stata-decoder.md``): there, learning every column from the prior fell below the
    prior alone (14.7 against 21.3 % within 5 m), learning the landmark and turn columns rose above it (26.7 %).

    Attributes
    ----------
    vocabulary_ : dict
        Indicator key to row of ``weights_`` (row 0: the base weights).
    weights_ : ndarray of shape (1 + len(vocabulary_), len(FEATURES))
        Averaged weights.
    lexicon_ : dict
        ``(word, tag) -> association`` (empty without the lexicon stage).
    history_ : list of dict
        Per stage and pass: how many training directions the prediction (before the pass's updates) ended in the
        goal region.
    snapshots_ : list of ndarray
        The last stage's averaged weights after 0, 1, ... passes (:meth:`at_epoch`; 0 is the starting point).
    fitted_on_ : tuple of (str, str)
        The (start region, goal region) of every training direction, in order -- what a caller can check a
        fold's decoder against.
    """

    def __init__(
        self,
        *,
        epochs: int = 2,
        lexicon: bool = True,
        margin: float = 1.0,
        min_count: int = 2,
        prior: bool = True,
        rate: float = 0.1,
        learn: str = "grounding",
        seed: int = 0,
        learner: str = "marginal",
        l2: float = 3.0,
        normalise: str = "none",
        learn_rows: str = "all",
    ):
        self.learn_rows = learn_rows
        self.normalise = normalise
        self.learner = learner
        self.l2 = l2
        self.epochs = epochs
        self.learn = learn
        self.prior = prior
        self.rate = rate
        self.lexicon = lexicon
        self.margin = margin
        self.min_count = min_count
        self.seed = seed

    @classmethod
    def _param_names(cls) -> list[str]:
        """The constructor's parameters, in its order (scikit-learn's estimator contract)."""
        import inspect

        return [p.name for p in inspect.signature(cls.__init__).parameters.values() if p.name != "self"]

    def get_params(self, deep: bool = True) -> dict:
        """The constructor's parameters as set, in the constructor's order (scikit-learn's contract:
        :func:`sklearn.base.clone` reads them; the order is the one :meth:`to_json` writes)."""
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params) -> GlobalDecoder:
        """Set constructor parameters (a name the constructor does not take is a
        :class:`~routekit.segment.plumbing.errors.ParameterError`); returns self."""
        names = self._param_names()
        for name, value in params.items():
            if name not in names:
                from routekit.segment.plumbing.errors import ParameterError

                raise ParameterError(f"unknown decoder parameter {name!r} (valid: {', '.join(names)})")
            setattr(self, name, value)
        return self

    # -- helpers ---------------------------------------------------------------------------------------------
    @staticmethod
    def _similarity():
        from ..features import _similarity_scorer

        return _similarity_scorer().score

    @staticmethod
    def start_states(space: DecoderSpace, region: str) -> np.ndarray:
        """Every facing at the start region's anchor (the start heading is decoded)."""
        return space.states_at(space.start_place(region))

    @staticmethod
    def goal_states(space: DecoderSpace, region: str) -> np.ndarray:
        """Mask of the end states (:attr:`DecoderSpace.end_states`) whose place lies in the goal region (the
        nearest places when none does)."""
        d = np.array([space.env.region_distance(region, n) for n in space.place_nodes])
        ends = space.end_states
        d_end = np.where(ends, d[space.state_place], np.inf)
        return ends & (d_end <= d_end.min() + 1e-9)

    def _rows(self, inp: SdcInput) -> list[int]:
        return [0] + [self.vocabulary_[i] for i in inp.indicators if i in self.vocabulary_]

    def _groundings(self, space, inputs, lexicon, memo) -> list:
        sim = self._similarity()
        out = []
        for x in inputs:
            if x.landmark not in memo:
                memo[x.landmark] = grounding(space, x, similarity=sim, lexicon=lexicon)
            out.append(memo[x.landmark])
        return out

    def scores(self, space: DecoderSpace, inputs: Sequence[SdcInput], *, weights=None, groundings=None) -> list:
        """Each SDC's transition scores under the fitted (or the given) weights."""
        W = self.weights_ if weights is None else weights
        grs = groundings if groundings is not None else self._groundings(space, inputs, self.lexicon_, {})
        return [self._score(space, gr, W[self._rows(x)].sum(axis=0)) for x, gr in zip(inputs, grs)]

    def _score(self, space: DecoderSpace, gr, u: np.ndarray) -> np.ndarray:
        """One SDC's transition scores: ``phi . u``, or with ``normalise`` each factor (``"factor"``: the geometry
        and the landmark blocks apart) or the whole score (``"sdc"``) as a log-probability over the transitions
        leaving the same state, so that a factor without evidence among the candidates contributes nothing."""
        mode = getattr(self, "normalise", "none")
        total = transition_scores(space, gr, u)
        if mode == "none":
            return total
        from .marginal import log_normalise_by_source

        if mode == "sdc":
            return log_normalise_by_source(space, total)
        geo = space.G @ u[: len(GEOMETRY)]
        return log_normalise_by_source(space, geo) + log_normalise_by_source(space, total - geo)

    def _phi_sum(self, space, grs, rows, transitions) -> np.ndarray:
        D = np.zeros_like(self._W)
        for gr, r, t in zip(grs, rows, transitions):
            D[r] += np.concatenate([space.G[t], landmark_columns(space, gr, [t])[0]])
        return D

    # -- fitting ---------------------------------------------------------------------------------------------
    def fit(self, space: DecoderSpace, directions: Sequence[tuple[Sequence, str, str]]) -> GlobalDecoder:
        """Learn from ``(sdcs, start region, goal region)`` training directions on one floor's space; returns self.

        Raises
        ------
        ParameterError
            Before any work, for a parameter value the decoder cannot use (:func:`check_decoder_params`).
        """
        check_decoder_params(self.get_params())
        from collections import Counter

        inputs = [sdc_inputs(s) for s, _, _ in directions]
        self.fitted_on_ = tuple((a, b) for _, a, b in directions)
        counts = Counter(i for inp in inputs for x in inp for i in x.indicators)
        vocab = sorted(i for i, c in counts.items() if c >= self.min_count)
        self.vocabulary_ = {k: r + 1 for r, k in enumerate(vocab)}
        data = self._training_data(space, inputs, directions)
        self.lexicon_ = {}
        self.history_ = []
        stages = 2 if self.lexicon else 1
        mask = np.ones(len(FEATURES))
        if self.learn != "all":
            mask[:] = [f in LEARNED[self.learn] for f in FEATURES]
        for stage in range(stages):
            memo: dict = {}
            grs_of = [self._groundings(space, d.inputs, self.lexicon_, memo) for d in data]
            self.weights_ = self._learn_stage(space, data, grs_of, mask, stage, last=stage + 1 == stages)
            if stage + 1 < stages:
                self.lexicon_ = learn_lexicon(self._aligned_tags(space, data, grs_of))
        del self._W
        return self

    def _training_data(self, space, inputs, directions) -> list:
        """The training directions with SDCs, each with its indicator rows, start states, goal states and the
        loss-augmented decoding's cost of each end state."""
        data = []
        for inp, (_, a, b) in zip(inputs, directions):
            if not inp:
                continue
            err = np.array([space.env.region_distance(b, n) for n in space.place_nodes])[space.state_place]
            data.append(
                _Direction(
                    inp,
                    [self._rows(x) for x in inp],
                    self.start_states(space, a),
                    self.goal_states(space, b),
                    self.margin * (err > space.env.success_radius),
                )
            )
        return data

    def _initial_weights(self) -> np.ndarray:
        if self.prior:
            return prior_weights(self.vocabulary_)
        return np.zeros((1 + len(self.vocabulary_), len(FEATURES)))

    def _learn_stage(self, space, data, grs_of, mask, stage: int, *, last: bool) -> np.ndarray:
        """One stage's passes from the starting weights: the averaged weights (the last stage keeps a snapshot
        after every pass, :meth:`at_epoch`)."""
        if last:
            self.snapshots_ = [self._initial_weights()]
        self._W = W = self._initial_weights()
        total = np.zeros_like(W)
        steps = 0
        rng = np.random.default_rng(self.seed)
        W0 = W.copy()
        for epoch in range(self.epochs):
            reached = 0
            loglik = 0.0
            for j in rng.permutation(len(data)):
                d, grs = data[j], grs_of[j]
                sc = [self._score(space, gr, W[r].sum(axis=0)) for gr, r in zip(grs, d.rows)]
                if self.learner == "marginal":
                    lp, hit = self._marginal_update(space, d, grs, sc, W, W0, mask, len(data))
                    loglik += lp
                else:
                    hit = self._perceptron_update(space, d, grs, sc, W, mask)
                reached += hit
                total += W
                steps += 1
            self.history_.append(
                {
                    "stage": stage,
                    "epoch": epoch,
                    "reached": reached,
                    "n": len(data),
                    **({"log_likelihood": round(loglik, 4)} if self.learner == "marginal" else {}),
                }
            )
            if last:
                self.snapshots_.append(total / steps)
        return total / steps if steps else W.copy()

    def _marginal_update(self, space, d, grs, sc, W, W0, mask, n: int) -> tuple[float, bool]:
        """One gradient step on ``log p(goal | words)`` of direction ``d``, with the L2 pull toward the start
        ``W0`` (in place); ``(log-probability, whether the best path ends in the goal)``."""
        lp, grads = goal_gradient(space, sc, grs, d.start_states, d.final)
        hit = bool(d.final[best_end(space, sc, d.start_states)])
        for r, gk in zip(d.rows, grads):
            W[r[:1] if self.learn_rows == "base" else r] += self.rate * mask * gk
        W -= (self.rate * self.l2 / n) * mask * (W - W0)
        return lp, hit

    def _perceptron_update(self, space, d, grs, sc, W, mask) -> bool:
        """One latent perceptron update of direction ``d`` (in place): toward the best path that ends in the goal,
        away from the loss-augmented prediction; whether the prediction ends in the goal."""
        V, backs = forward(space, sc, d.start_states)
        pred = backtrack(space, V, backs, best_state(V, final_bonus=d.bonus))
        target = backtrack(space, V, backs, best_state(V, final=d.final))
        if pred.transitions != target.transitions:
            W += (
                self.rate
                * mask
                * (
                    self._phi_sum(space, grs, d.rows, target.transitions)
                    - self._phi_sum(space, grs, d.rows, pred.transitions)
                )
            )
        return bool(d.final[pred.states[-1]])

    def _aligned_tags(self, space, data, grs_of) -> list:
        """(landmark words, tags of the objects seen at the segment's end) along each training direction's best
        alignment that ends in the goal region."""
        pairs = []
        for d, grs in zip(data, grs_of):
            sc = [self._score(space, gr, self.weights_[r].sum(axis=0)) for gr, r in zip(grs, d.rows)]
            target = viterbi(space, sc, d.start_states, final=d.final)
            for x, s in zip(d.inputs, target.states):
                if x.landmark:
                    node = int(space.state_node[s])
                    pairs.append((x.landmark, [space.object_names[o] for o in np.flatnonzero(space.vis[node] > 0)]))
        return pairs

    def to_json(self) -> dict:
        """The fitted decoder as plain JSON (parameters, vocabulary, weights, lexicon); :meth:`from_json` reads it.
        Nothing in it names a floor: no region, object instance or coordinate (``fitted_on_`` stays in memory)."""
        return {
            "params": self.get_params(),
            "vocabulary": dict(self.vocabulary_),
            "weights": [[float(x) for x in row] for row in self.weights_],
            "lexicon": [[w, t, float(v)] for (w, t), v in sorted(self.lexicon_.items())],
        }

    @classmethod
    def from_json(cls, doc: dict) -> GlobalDecoder:
        """A fitted decoder from :meth:`to_json`'s output (``KeyError`` / ``ValueError`` on a malformed one)."""
        out = cls(**doc["params"])
        out.vocabulary_ = {str(k): int(v) for k, v in doc["vocabulary"].items()}
        out.weights_ = np.asarray(doc["weights"], dtype=float).reshape(1 + len(out.vocabulary_), len(FEATURES))
        out.lexicon_ = {(str(w), str(t)): float(v) for w, t, v in doc["lexicon"]}
        out.fitted_on_ = tuple(tuple(p) for p in doc.get("fitted_on", ()))
        out.history_, out.snapshots_ = [], [out.weights_]
        return out

    def at_epoch(self, epochs: int) -> GlobalDecoder:
        """A copy whose weights are the last stage's averaged weights after ``epochs`` passes (0: the prior)."""
        import copy

        out = copy.copy(self)
        out.weights_ = self.snapshots_[min(epochs, len(self.snapshots_) - 1)]
        out.epochs = min(epochs, len(self.snapshots_) - 1)
        return out

    def decode_at_epochs(
        self, space: DecoderSpace, sdcs: Sequence, start_region: str, epochs: Sequence[int]
    ) -> list[str]:
        """The end place of the best path after each number of passes in ``epochs`` (as :meth:`at_epoch` then
        :meth:`decode`, grounding the landmarks once)."""
        inputs = sdc_inputs(sdcs)
        starts = self.start_states(space, start_region)
        if not inputs:
            return [space.place_of_state(int(starts[0]))] * len(epochs)
        grs = self._groundings(space, inputs, self.lexicon_, {})
        return [
            viterbi(space, self.scores(space, inputs, weights=self.at_epoch(e).weights_, groundings=grs), starts).end
            for e in epochs
        ]

    def prior_decoder(self) -> GlobalDecoder:
        """A copy that has learned nothing: the prior weights (:data:`PRIOR` over the fitted vocabulary) and no
        lexicon, so WordNet alone grounds the landmarks (the ``global-decoder+prior`` row)."""
        import copy

        out = copy.copy(self)
        out.weights_ = prior_weights(self.vocabulary_)
        out.lexicon_ = {}
        out.snapshots_ = [out.weights_]
        return out

    def grounded_objects(
        self, space: DecoderSpace, sdcs: Sequence, decoded: Decoded, *, threshold: float = 0.5
    ) -> list[tuple[int, ...]]:
        """Per SDC of a decode, the objects (indices into the floor's objects) its landmark words ground on at the
        segment's end or along it: seen from the end place (or a node of the path for a move) and naming the
        landmark at least ``threshold`` (WordNet grounding), best first; ``()`` for an SDC without a landmark."""
        inputs = sdc_inputs(sdcs)
        sim = self._similarity()
        node_index = {n: i for i, n in enumerate(space.env.graph)}
        out = []
        for x, t in zip(inputs, decoded.transitions):
            if not x.landmark:
                out.append(())
                continue
            ground, _ = object_scores(space, x, similarity=sim, lexicon=self.lexicon_)
            nodes = [int(space.state_node[space.dst[t]])]
            nodes += [node_index[n] for n in space.path_of(t)]
            seen = (space.vis[nodes] > 0).any(axis=0)
            score = np.where(seen, ground, 0.0)
            hits = np.flatnonzero(score >= threshold)
            out.append(tuple(int(o) for o in hits[np.argsort(-score[hits], kind="stable")]))
        return out

    # -- decoding --------------------------------------------------------------------------------------------
    def decode(
        self, space: DecoderSpace, sdcs: Sequence, start_region: str, *, k: int = 1, heading: float | None = None
    ):
        """The best path (``k == 1``) or the ``k`` best (a list) for a direction from a start region; with
        ``heading`` (degrees, counter-clockwise from +x) the start facing is the start place's facing nearest it,
        else it is decoded with the rest."""
        inputs = sdc_inputs(sdcs)
        starts = self.start_states(space, start_region)
        if heading is not None:
            starts = starts[[int(np.argmin(np.abs(wrap_degrees(space.state_heading[starts] - heading))))]]
        if not inputs:
            s = int(starts[0])
            node = space.place_of_state(s)
            empty = Decoded(0.0, s, (), (s,), (), node, float(space.state_heading[s]), node)
            return empty if k == 1 else [empty]
        sc = self.scores(space, inputs)
        return viterbi(space, sc, starts) if k == 1 else kbest(space, sc, starts, k)


def goal_alignment(decoder, space, sdcs: Sequence, start_region: str, goal_region: str):
    """The decoder's best-scoring alignment of a direction that ends in the goal region
    (:meth:`~routekit.follow.stata.decoder.GlobalDecoder.goal_states`): a
    :class:`~routekit.follow.stata.viterbi.Decoded` whose ``states`` give each SDC's end place and facing."""
    inputs = sdc_inputs(sdcs)
    return viterbi(
        space,
        decoder.scores(space, inputs),
        decoder.start_states(space, start_region),
        final=decoder.goal_states(space, goal_region),
    )
