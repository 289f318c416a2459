"""Following the CRF's k best chunkings of an office direction and choosing one after the rollouts (issue 12).

The complete policy follows the SDCs of the CRF's best chunking; when the CRF misses or merges a chunk, the
direction is lost whatever the policy does. The CRF's k best map-free chunkings (k-best Viterbi over the label
lattice, :func:`routekit.backend.decoding.constrained_viterbi` with every move legal) often hold one the policy
follows to the goal, so each candidate is followed (``to_sdcs`` chunk by chunk, as the ``complete`` row) and a
logistic regression over :data:`SELECTOR_FEATURES` of the candidate and its rollout picks the one to report.

The selector learns from the training floors only: each training floor's directions are chunked by a CRF trained
on the *other* training floor alone (so its chunkings are those of unseen text, as the test floor's are) and
followed by the fold's own policy; a candidate's label is whether its rollout reaches the goal office
(:class:`ChunkingSelectionTest`, the ``complete+chunking-selection`` row of ``routekit policy eval --env office``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .environments import Episode, office_sdc_sequence
from .policy import choose
from .rollout import follow_dir

__all__ = [
    "SELECTION_ROW",
    "SELECTOR_FEATURES",
    "kbest_chunkings",
    "CandidateRollouts",
    "follow_candidates",
    "ChunkingSelector",
    "ChunkingSelectionTest",
]

SELECTION_ROW = "complete+chunking-selection"
"""The Table I row of ``routekit policy eval --env office`` that :class:`ChunkingSelectionTest` fills."""

SELECTOR_FEATURES = (
    "crf_score_gap",  # the candidate's CRF score minus the best chunking's (<= 0)
    "mean_cost",  # mean w . phi of the actions the policy chose
    "mean_cost_gap",  # mean_cost minus the best chunking's
    "max_cost",  # the largest chosen action cost
    "mean_margin",  # mean gap between the chosen action's cost and the next-cheapest action's
    "min_margin",  # the smallest such gap (the closest call)
    "ends_at_door",  # the rollout ends at an office door
    "all_sdcs_stopped",  # every SDC was ended by STOP (none by the per-SDC step limit)
    "chunk_count_gap",  # the candidate's chunk count minus the best chunking's
    "first_chunking",  # the candidate is the CRF's best chunking
    "door_label_last",  # the candidate's last chunk is a door label (ED..)
    "decisions_per_sdc",  # decisions taken per SDC
)
"""The selector's features of one candidate chunking and its rollout, in column order."""


def kbest_chunkings(crf, tokens: Sequence[str], *, k: int = 5, arrays=None) -> list[tuple[tuple[str, ...], float]]:
    """The CRF's ``k`` best labellings of ``tokens``, best first, with their scores (map-free: every move legal).

    ``arrays`` is :func:`routekit.backend.crf_scores.crf_arrays` of ``crf`` (pass it to decode many directions
    with one CRF). The first labelling is the CRF's Viterbi labelling; the labellings are distinct.

    Examples
    --------
    >>> from routekit.segment.crf import CrfChunker
    >>> crf = CrfChunker().fit([["go", "left"], ["go", "right"]], [["B-GHL1", "I-GHL1"], ["B-GHR1", "I-GHR1"]])
    >>> [tags for tags, _ in kbest_chunkings(crf, ["go", "left"], k=2)][0]
    ('B-GHL1', 'I-GHL1')
    """
    from routekit.backend.crf_scores import crf_arrays
    from routekit.backend.decoding import constrained_viterbi
    from routekit.backend.maps import Pose

    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    arrays = crf_arrays(crf) if arrays is None else arrays
    state = arrays.state_scores(crf.features(list(tokens)))
    got = constrained_viterbi(
        state, arrays.transitions, arrays.labels, Pose("anywhere", 0.0), lambda label, pose: pose, k=k, prune=False
    )
    return [(d.tags, d.score) for d in got]


@dataclass(frozen=True)
class CandidateRollouts:
    """One direction's candidates: ``features`` (k x len(SELECTOR_FEATURES)), and per candidate whether its
    rollout reaches the goal (``success``) and its error in metres (``error``); row 0 is the best chunking."""

    direction: str
    features: np.ndarray
    success: np.ndarray
    error: np.ndarray


def follow_candidates(
    envs: dict, instructions, crf, features, policy, *, k: int = 5, seed: int = 0, **rollout_params
) -> list[CandidateRollouts]:
    """Follow each office instruction's ``k`` best chunkings with ``policy``; one :class:`CandidateRollouts` per
    instruction, in order.

    Instruction ``i``'s rollouts break ties with the generator seeded ``(seed, 10_000, i)``, as
    :func:`routekit.follow.evaluation.follow_all` seeds the test rollouts, so candidate 0's rollout is the
    ``complete`` row's."""
    from routekit.backend.crf_scores import crf_arrays
    from routekit.backend.maps import Pose
    from routekit.segment.labels import chunks

    arrays = crf_arrays(crf)
    out = []
    for i, inst in enumerate(instructions):
        env = envs[inst.map]
        stats, ok, err = [], [], []
        for rank, (tags, score) in enumerate(kbest_chunkings(crf, inst.tokens, k=k, arrays=arrays)):
            cs = chunks(tags)
            sdcs, owner = office_sdc_sequence(inst.tokens, cs)
            ep = Episode(
                inst.id,
                inst.map,
                Pose(inst.start[0], inst.start[1]),
                tuple(sdcs),
                None,
                inst.goal,
                inst.text or " ".join(inst.tokens),
                inst.map,
                tuple(owner),
            )
            rng = np.random.default_rng([seed, 10_000, i])
            costs, margins = [], []

            def actor(B, active, actions, expert):
                c = policy.costs(B, active)
                pick = choose(c, rng)
                costs.append(float(c[pick]))
                margins.append(float(np.partition(c, 1)[1] - c.min()) if len(c) > 1 else 0.0)
                return pick

            trace = follow_dir(env, ep, features, actor, **rollout_params)
            stats.append(
                (
                    score,
                    np.mean(costs) if costs else 0.0,
                    max(costs, default=0.0),
                    np.mean(margins) if margins else 0.0,
                    min(margins, default=0.0),
                    env.floor.office_of(trace.end.place) is not None,
                    sum(s.action.is_stop for s in trace.steps) == len(sdcs),
                    len(cs),
                    rank == 0,
                    bool(cs) and cs[-1].label.startswith("ED"),
                    len(trace.steps) / max(len(sdcs), 1),
                )
            )
            ok.append(bool(env.success(ep, trace.end)))
            err.append(float(env.error(ep, trace.end)))
        r = np.array(stats, dtype=float)
        x = np.column_stack(
            [
                r[:, 0] - r[0, 0],
                r[:, 1],
                r[:, 1] - r[0, 1],
                r[:, 2],
                r[:, 3],
                r[:, 4],
                r[:, 5],
                r[:, 6],
                r[:, 7] - r[0, 7],
                r[:, 8],
                r[:, 9],
                r[:, 10],
            ]
        )
        out.append(CandidateRollouts(inst.id, x, np.array(ok), np.array(err)))
    return out


class ChunkingSelector:
    """A logistic regression (standardised features) that scores how likely a candidate's rollout reaches the
    goal; :meth:`choose` picks the candidate of highest predicted success.

    Parameters
    ----------
    C : float, default 1.0
        Inverse regularisation strength of scikit-learn's ``LogisticRegression``.

    Attributes
    ----------
    model_ : sklearn.pipeline.Pipeline

    Examples
    --------
    >>> import numpy as np
    >>> good = CandidateRollouts("d", np.array([[0.0], [1.0]]), np.array([False, True]), np.zeros(2))
    >>> ChunkingSelector().fit([good] * 5).choose(good)
    1
    """

    def __init__(self, *, C: float = 1.0):
        self.C = C

    def fit(self, groups: Sequence[CandidateRollouts]) -> ChunkingSelector:
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        y = np.concatenate([g.success for g in groups])
        if len(set(y.tolist())) < 2:
            raise ValueError("the selector needs candidates that reach the goal and candidates that do not")
        X = np.vstack([g.features for g in groups])
        self.model_ = make_pipeline(StandardScaler(), LogisticRegression(C=self.C, max_iter=2000)).fit(X, y)
        return self

    def choose(self, group: CandidateRollouts) -> int:
        return int(np.argmax(self.model_.predict_proba(group.features)[:, 1]))


def _success(groups: Sequence[CandidateRollouts], pick) -> float:
    return round(100.0 * float(np.mean([g.success[pick(g)] for g in groups])), 2) if groups else 0.0


@dataclass(frozen=True)
class ChunkingSelectionTest:
    """A test set of ``routekit policy eval``: follow ``test``'s instructions by the k best chunkings of ``crf``
    (the fold's front end, trained on every training floor), the candidate chosen by a :class:`ChunkingSelector`
    fitted on the training floors (each chunked by a CRF trained on the other training floors alone, followed by
    the same policy).

    ``training`` maps each training floor to its instructions; the test floor's are read only by :meth:`follow`'s
    final rollouts, after the selector is fitted. Where the selector's rows all reach the goal or all miss it (a
    tiny training set), the first chunking is followed."""

    test: tuple
    training: tuple  # ((floor, instructions), ...)
    crf: object
    k: int = 5
    C: float = 1.0

    def _chooser(self, groups: Sequence[CandidateRollouts]):
        """The fitted selector's choice; the first chunking where the rows hold one outcome only (a tiny training
        set: nothing to learn from)."""
        if len({bool(v) for g in groups for v in g.success}) < 2:
            return lambda g: 0
        return ChunkingSelector(C=self.C).fit(groups).choose

    def follow(self, envs: dict, trainer) -> tuple[list[bool], list[float], dict]:
        """Success and error of the chosen candidates for every test instruction, and diagnostics: the success of
        the first chunking, of an oracle that knows which candidate succeeds, and, on the training floors, of the
        first chunking and of a selector fitted on the other training floors (its fit on unseen floors)."""
        from routekit.segment.crf import CrfChunker

        def crf_of(insts):
            return CrfChunker().fit([i.sequence() for i in insts], [list(i.labels) for i in insts])

        run = dict(
            features=trainer.features_, policy=trainer.policy_, k=self.k, seed=trainer.seed, **trainer._rollout_params()
        )
        floors = dict(self.training)
        own = {
            f: follow_candidates(envs, insts, crf_of([i for g, v in floors.items() if g != f for i in v]), **run)
            for f, insts in floors.items()
        }
        choose = self._chooser([g for groups in own.values() for g in groups])
        test = follow_candidates(envs, self.test, self.crf, **run)
        picks = [choose(g) for g in test]
        cross = {
            f: _success(own[f], self._chooser([g for h, groups in own.items() if h != f for g in groups])) for f in own
        }
        details = {
            "k": self.k,
            "first_chunking": _success(test, lambda g: 0),
            "oracle": round(100.0 * float(np.mean([g.success.any() for g in test])), 2) if test else 0.0,
            "training_floors": {
                f: {"first_chunking": _success(own[f], lambda g: 0), "cross_fitted_selector": cross[f]} for f in own
            },
        }
        return (
            [bool(g.success[p]) for g, p in zip(test, picks)],
            [float(g.error[p]) for g, p in zip(test, picks)],
            details,
        )
