"""DAgger for direction following (Fig. 4) and the supervised baseline of Table I.

``TRAIN_POLICY(Z_train, N)``: start from w = 0 (ties broken by the seeded generator); for t = 1..N roll the
current policy out on every training direction with FOLLOW_DIR, label every visited state with the expert's
action, add the labelled states to the aggregate D, and make ``epochs`` passes of subgradient steps of Eq. 11 on
all of D, decision by decision (:func:`routekit.follow.policy.subgradient_step`). The *beta schedule* says how often the expert, not the
policy, drives a rollout: ``"dagger"`` (default) is beta_1 = 1, beta_t = 0 after -- Fig. 4's line 2 "initialize
pi to any policy" taken as Ross et al.'s usual pi_1 = pi*, so the first aggregate holds demonstrations instead of
a zero policy's random walk (which, measured on the office floors, left DAgger far behind after 10 rounds); the
current policy drives every later round. ``"dagger-cold"`` is beta_t = 0 from round 1 (w = 0 with random ties).
``"supervised"`` is beta_t = 1 (only expert-visited states, the "Supervised learning" row).

Before round 1 the canonical paths of :mod:`routekit.follow.features` are learned from one expert-driven pass: the
mean path features of each verb class's completed SDC paths (where the expert STOPs).

Rollouts run in parallel with joblib (``jobs``) through :func:`routekit.segment.plumbing.parallel.run_parallel`;
each direction's tie-breaking generator is seeded from (seed, round, direction index), so the result does not
depend on ``jobs``.
"""

from __future__ import annotations

import sys
import time
import uuid
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from joblib import delayed
from sklearn.base import BaseEstimator

from routekit.segment.plumbing.errors import ParameterError
from routekit.segment.plumbing.parallel import run_parallel

from .environments import Environment, Episode
from .features import _NPATH, ABLATIONS, FeatureSpace, build_vocabulary, verb_class
from .policy import Decisions, LinearPolicy, choose, softmax_fit, subgradient_step
from .rollout import follow_dir

__all__ = [
    "DEFAULT_EPOCHS",
    "DaggerTrainer",
    "POLICY_PARAMS",
    "beta_schedule",
    "rollout_many",
    "ExpertDemonstrations",
    "expert_demonstrations",
    "canonical_paths",
]

_WORKER_ENVS: OrderedDict = OrderedDict()
_WORKER_ENVS_KEPT = 16
"""How many environments a worker process keeps warm (their caches) across rollout tasks, most recently used
first; older ones are dropped so that a long-lived worker (loky's, a Dask cluster's) does not hold every
environment it was ever sent."""

LEARNERS = ("subgradient", "softmax")
"""How :class:`DaggerTrainer` fits the aggregate each round."""

POLICY_PARAMS = (
    "rounds",
    "schedule",
    "config",
    "epochs",
    "alpha0",
    "gamma",
    "lam",
    "max_steps",
    "max_sdc_steps",
    "seed",
    "learner",
    "max_iter",
)
"""The :class:`DaggerTrainer` parameters a policy file records, in its order (:meth:`DaggerTrainer.policy_params`):
all but ``jobs`` and ``progress``."""

DEFAULT_EPOCHS = 2
"""Passes per round by default: the best mean success over all six ordered pairs of office floors (train on
one, follow the other's directions) in :func:`routekit.follow.evaluation.inner_epoch_selection` (2 passes 54.67 %,
5 passes 54.11 %, 10 52.56 %, 20 52.22 %, ``policy eval --env office --json``'s ``epoch_selection["*"]``). SAIL and
the Stata floors use it unchanged, so nothing is chosen on them; ``policy eval --env office`` chooses per fold
instead (``--epochs inner``)."""


def beta_schedule(name: str):
    """``t -> beta_t``: the probability that the expert drives round t's rollouts."""
    if name == "dagger":
        return lambda t: 1.0 if t == 1 else 0.0
    if name == "dagger-cold":
        return lambda t: 0.0
    if name == "supervised":
        return lambda t: 1.0
    raise ParameterError(f"unknown schedule {name!r} (expected dagger, dagger-cold or supervised)")


def _env_token(env: Environment) -> str:
    tok = getattr(env, "token", None)
    if tok is None:
        tok = env.token = uuid.uuid4().hex
    return tok


def _rollout_chunk(
    envs: dict, tokens: dict, episodes, indices, features, weights, *, seed, round_, beta, label, cost, rollout_params
):
    out = []
    local = {}
    for name, env in envs.items():  # keep each worker's environment (and its caches) across rounds
        local[name] = _WORKER_ENVS.setdefault(tokens[name], env)
        _WORKER_ENVS.move_to_end(tokens[name])
    while len(_WORKER_ENVS) > _WORKER_ENVS_KEPT:
        _WORKER_ENVS.popitem(last=False)
    policy = None if weights is None else LinearPolicy(features, weights[0], weights[1])
    for i, ep in zip(indices, episodes):
        env = local[ep.env]
        rng = np.random.default_rng([seed, round_, i])
        expert_drives = rng.random() < beta
        got, costs = [], []

        def actor(B, active, actions, expert):
            if expert_drives:
                return expert
            if policy is None:
                return choose(np.zeros(len(actions)), rng)
            c = policy.costs(B, active)
            k = choose(c, rng)
            costs.append(float(c[k]))
            return k

        record = (lambda key, B, active, e: got.append((key, B, active, e))) if label else None
        trace = follow_dir(env, ep, features, actor, label=label, record=record, **rollout_params)
        mean_cost = float(np.mean(costs)) if cost and costs else 0.0
        out.append(
            (i, trace.end, got, [(s.sdc, s.action.is_stop, s.chosen == s.expert) for s in trace.steps], mean_cost)
        )
    return out


def rollout_many(
    envs: dict,
    episodes: Sequence[Episode],
    features: FeatureSpace,
    policy: LinearPolicy | None,
    *,
    jobs: int = 1,
    seed: int = 0,
    round_: int = 0,
    beta: float = 0.0,
    label: bool = False,
    cost: bool = False,
    progress: bool = False,
    name: str = "rollouts",
    **rollout_params,
) -> list:
    """Roll a policy (None: w = 0) out on every episode, in parallel; ``[(index, end pose, labelled decisions,
    steps, mean chosen cost)]`` in episode order."""
    tokens = {n: _env_token(e) for n, e in envs.items()}
    n_chunks = max(1, min(len(episodes), 4 * jobs))
    parts = np.array_split(np.arange(len(episodes)), n_chunks)
    weights = None if policy is None else (policy.w, policy.W)
    tasks = [
        delayed(_rollout_chunk)(
            envs,
            tokens,
            [episodes[i] for i in p],
            list(p),
            features,
            weights,
            seed=seed,
            round_=round_,
            beta=beta,
            label=label,
            cost=cost,
            rollout_params=rollout_params,
        )
        for p in parts
        if len(p)
    ]
    results = run_parallel(tasks, jobs=jobs, progress=progress, name=name)
    flat = sorted((r for chunk in results for r in chunk), key=lambda r: r[0])
    return flat


class DaggerTrainer(BaseEstimator):
    """Train the linear policy by DAgger (Fig. 4) or, with ``schedule="supervised"``, on expert states only.

    A scikit-learn estimator: the constructor only stores its parameters (``sklearn.base.clone`` makes an unfitted
    copy with the same ones), :meth:`fit` checks them and returns ``self``, fitted attributes end in ``_``.

    Parameters
    ----------
    rounds : int, default 25
        N of Fig. 4.
    schedule : {"dagger", "dagger-cold", "supervised"}
    config : str, default "complete"
        A Table I configuration (:data:`routekit.follow.features.ABLATIONS`; ``full-map`` also removes perception).
    epochs : int, default DEFAULT_EPOCHS (2)
        Passes of stochastic subgradient steps over the aggregate per round.
    alpha0, gamma, lam : float
        Step ``alpha_t = alpha0 / t^gamma`` and the regulariser lambda of Eq. 8 (``lam=None``: 1e-4 for the
        subgradient learner, 1e-5 for the softmax learner).
    learner : {"subgradient", "softmax"}, default "subgradient"
        ``"subgradient"``: ``epochs`` passes of Eq. 11 per round. ``"softmax"``: per round, the weights minimise
        the count-weighted log-loss of the expert's rows with each state's candidates normalised against each
        other (:func:`routekit.follow.policy.softmax_fit`, L-BFGS warm-started from the last round, at most
        ``max_iter`` iterations; ``epochs`` is not read) -- the ranking learner issue 34 chose for the Stata
        floors, where Eq. 11's steps did not fit the expert (``docs/stata-policy.md``).
    max_iter : int, default 100
        The softmax learner's L-BFGS iterations per round.
    max_steps, max_sdc_steps : int
        FOLLOW_DIR's step limits.
    jobs : int
        Parallel rollouts.
    seed : int
    progress : bool
        One line per round on stderr.

    Attributes
    ----------
    policy_ : LinearPolicy
    features_ : FeatureSpace
    data_ : Decisions
        The aggregate D after the last round.
    history_ : list of dict
        Per round: decisions added, aggregate size, mean hinge loss, share of expert-agreeing decisions, wall time
        (rollouts, labelling, aggregation and the subgradient passes) and, of it, the fit's (``fit_seconds``).
    """

    def __init__(
        self,
        *,
        rounds: int = 25,
        schedule: str = "dagger",
        config: str = "complete",
        epochs: int = DEFAULT_EPOCHS,
        alpha0: float = 0.02,
        gamma: float = 0.5,
        lam: float | None = None,
        max_steps: int = 40,
        max_sdc_steps: int = 8,
        jobs: int = 1,
        seed: int = 0,
        progress: bool = False,
        learner: str = "subgradient",
        max_iter: int = 100,
    ):
        self.rounds = rounds
        self.schedule = schedule
        self.config = config
        self.epochs = epochs
        self.alpha0 = alpha0
        self.gamma = gamma
        self.lam = lam
        self.max_steps = max_steps
        self.max_sdc_steps = max_sdc_steps
        self.jobs = jobs
        self.seed = seed
        self.progress = progress
        self.learner = learner
        self.max_iter = max_iter

    def _rollout_params(self) -> dict:
        return {"full_map": self.config == "full-map", "max_steps": self.max_steps, "max_sdc_steps": self.max_sdc_steps}

    def policy_params(self) -> dict:
        """The parameters the policy records (:attr:`LinearPolicy.params <routekit.follow.policy.LinearPolicy>`,
        saved in its policy file): every constructor parameter but ``jobs`` and ``progress``, which do not change
        what is learnt, in :data:`POLICY_PARAMS` order."""
        return {k: getattr(self, k) for k in POLICY_PARAMS}

    def _checked_schedule(self):
        """Refuse an unknown parameter value before any work; ``t -> beta_t`` of the schedule in use.

        Raises
        ------
        ParameterError
            Naming the bad value and the valid ones.
        """
        if self.rounds < 1:
            raise ParameterError(f"rounds must be at least 1, got {self.rounds}")
        if self.learner not in LEARNERS:
            raise ParameterError(f"unknown learner {self.learner!r} (expected one of {', '.join(LEARNERS)})")
        if self.config not in ABLATIONS:
            raise ParameterError(f"unknown configuration {self.config!r} (expected one of {', '.join(ABLATIONS)})")
        return beta_schedule("supervised" if self.config == "supervised" else self.schedule)

    def fit(
        self, envs: dict, episodes: Sequence[Episode], *, demonstrations: ExpertDemonstrations | None = None
    ) -> DaggerTrainer:
        """Train on ``episodes`` (those with expert sub-goals). ``demonstrations`` (:func:`expert_demonstrations`)
        supplies the expert passes the canonical paths are read from, so trainings over subsets of one corpus (the
        Stata random splits) roll the expert out once per direction instead of once per training; only the passes
        of ``episodes`` are read, and passes made under other step limits or map mode are not used. The canonical paths are the same
        either way (tested)."""
        schedule = self._checked_schedule()
        episodes = [e for e in episodes if e.subgoals is not None and e.sdcs]
        if not episodes:
            raise ParameterError("no training directions with expert sub-goals")
        self.features_ = self._feature_space(envs, episodes, demonstrations)
        self.policy_ = LinearPolicy(self.features_, params=self.policy_params())
        self.data_ = Decisions()
        self.history_ = []
        for t in range(1, self.rounds + 1):
            started = time.perf_counter()
            policy = self.policy_ if t > 1 else None
            results = rollout_many(
                envs,
                episodes,
                self.features_,
                policy,
                jobs=self.jobs,
                seed=self.seed,
                round_=t,
                beta=schedule(t),
                label=True,
                **self._rollout_params(),
            )
            added, agree, total = self._aggregate(t, results)
            fit_started = time.perf_counter()
            losses = self._fit_round(t)
            self._record(t, added, agree, total, losses, started=started, fit_started=fit_started)
        return self

    def _feature_space(
        self, envs: dict, episodes: list[Episode], demonstrations: ExpertDemonstrations | None
    ) -> FeatureSpace:
        """The configuration's features: the training SDCs' indicator vocabulary and the expert's canonical paths."""
        spec = ABLATIONS[self.config]
        vocab = build_vocabulary([s for e in episodes for s in e.sdcs])
        if demonstrations is None or demonstrations.rollout_params != self._rollout_params():
            demonstrations = expert_demonstrations(envs, episodes, **self._rollout_params())
        canonical = canonical_paths([demonstrations.of(ep) for ep in episodes])
        return FeatureSpace(
            indicators=vocab,
            canonical=canonical,
            drop=tuple(spec.get("drop", ())),
            use_indicators=spec.get("indicators", True),
        )

    def _aggregate(self, t: int, results: list) -> tuple[int, int, int]:
        """Add round ``t``'s labelled decisions to the aggregate D; ``(decisions added, expert-agreeing steps,
        steps)``."""
        added = 0
        agree = total = 0
        for _, _, decisions, steps, _ in results:
            for key, B, active, expert in decisions:
                self.data_.add(key, B, active, expert)
                added += 1
            agree += sum(ok for _, _, ok in steps)
            total += len(steps)
        if added == 0:
            raise RuntimeError(f"DAgger round {t} produced no decisions")
        return added, agree, total

    def _fit_round(self, t: int) -> list[float]:
        """Round ``t``'s fit of the policy to the aggregate; the loss after each pass (one for softmax)."""
        rng = np.random.default_rng([self.seed, t])
        lam = self.lam if self.lam is not None else (1e-5 if self.learner == "softmax" else 1e-4)
        if self.learner == "softmax":
            return [softmax_fit(self.policy_, self.data_, lam=lam, max_iter=self.max_iter)]
        return [
            subgradient_step(self.policy_, self.data_, alpha0=self.alpha0, gamma=self.gamma, lam=lam, rng=rng)
            for _ in range(self.epochs)
        ]

    def _record(
        self, t: int, added: int, agree: int, total: int, losses: list[float], *, started: float, fit_started: float
    ) -> None:
        """Append round ``t`` to :attr:`history_` (and report it on stderr with ``progress``)."""
        self.history_.append(
            {
                "round": t,
                "decisions": added,
                "aggregate": len(self.data_),
                "visits": self.data_.visits(),
                "loss": round(losses[-1], 4),
                "epoch_losses": [round(x, 4) for x in losses],
                "agreement": round(agree / max(total, 1), 4),
                "seconds": round(time.perf_counter() - started, 2),
                "fit_seconds": round(time.perf_counter() - fit_started, 2),
            }
        )
        if self.progress:
            h = self.history_[-1]
            print(
                f"  dagger[{self.config}]: round {t}/{self.rounds}: {added} decisions, aggregate "
                f"{h['aggregate']} states, loss {h['loss']:.3f}, agreement {100 * h['agreement']:.1f} %",
                file=sys.stderr,
                flush=True,
            )


@dataclass(frozen=True)
class ExpertDemonstrations:
    """One expert-driven FOLLOW_DIR pass per direction (:func:`expert_demonstrations`): ``passes[(env, id)]`` lists
    ``(episode, [(verb class, path features of a completed SDC path), ...])`` in the order the expert STOPs, under
    the step limits and map mode ``rollout_params``."""

    rollout_params: dict
    passes: dict

    def of(self, ep: Episode) -> list:
        """The pass of ``ep`` (by id, checked against its SDCs, sub-goals and start); an episode the passes do not
        hold is an error."""
        for other, demo in self.passes.get((ep.env, ep.id), ()):
            if other is ep or (other.sdcs, other.subgoals, other.start) == (ep.sdcs, ep.subgoals, ep.start):
                return demo
        raise ValueError(f"no expert demonstration of direction {ep.id!r} on {ep.env!r}")


def expert_demonstrations(envs: dict, episodes: Sequence[Episode], **rollout_params) -> ExpertDemonstrations:
    """The expert's pass over every episode with sub-goals, from which the canonical paths of
    :mod:`routekit.follow.features` are the means (:func:`canonical_paths`). The expert ignores the policy's
    features, so a pass depends on the episode, the map mode and the step limits only: trainings on subsets of one
    corpus can share them."""
    import copy

    bare = FeatureSpace()
    passes = {}
    plain = {}
    for name, env in envs.items():  # the planner's advice is in no path feature: the expert walks without it
        if getattr(env, "planner", None) is not None:
            env = copy.copy(env)
            env.planner = None
        plain[name] = env
    for ep in episodes:
        if ep.subgoals is None or not ep.sdcs:
            continue
        env = plain[ep.env]
        rows: list = []  # each decision's base block: the STOP rows' path group is what the robot saw then
        trace = follow_dir(
            env,
            ep,
            bare,
            lambda B, active, actions, expert: expert,
            label=True,
            record=lambda key, B, active, e: rows.append(B[e, :_NPATH].copy()),
            **rollout_params,
        )
        passes.setdefault((ep.env, ep.id), []).append(
            (ep, [(verb_class(ep.sdcs[s.sdc]), geo) for s, geo in zip(trace.steps, rows) if s.action.is_stop])
        )
    return ExpertDemonstrations(dict(rollout_params), passes)


def canonical_paths(demonstrations: Sequence[list]) -> dict:
    """Mean path features of the completed SDC paths per verb class, and overall under ``"*"``."""
    sums: dict[str, list] = {}
    for demo in demonstrations:
        for cls, geo in demo:
            sums.setdefault(cls, []).append(geo)
    canon = {k: np.mean(v, axis=0) for k, v in sums.items()}
    canon["*"] = np.mean([g for v in sums.values() for g in v], axis=0)
    return canon
