"""The policy's learners (issue 34): the softmax (conditional-logit) objective's gradient against finite
differences, a fit that separates what Eq. 11's few steps do not, and a DAgger policy that reaches the directions
it was trained on."""

from __future__ import annotations

import numpy as np
import pytest

from routekit.backend.maps import Pose
from routekit.follow.dagger import DaggerTrainer
from routekit.follow.environments import Episode, OfficeEnvironment, SubGoal
from routekit.follow.evaluation import follow_all, score_rollouts
from routekit.follow.features import FeatureSpace
from routekit.follow.policy import Decisions, LinearPolicy, _stacked, softmax_fit, softmax_objective
from routekit.segment.sdc import Sdc, Span

NORTH = 90.0


def _random_decisions(rng, n=12, ni=3):
    fs = FeatureSpace(indicators=tuple(f"v:{k}" for k in range(ni)))
    D = Decisions()
    for _ in range(n):
        m = int(rng.integers(2, 6))
        B = rng.normal(size=(m, fs.n_base)).astype(np.float16).astype(float)
        active = np.sort(rng.choice(ni, size=int(rng.integers(0, ni + 1)), replace=False))
        D.add(None, B, active, int(rng.integers(m)))
    D.counts = [int(c) for c in rng.integers(1, 4, size=len(D))]
    return fs, D


def test_softmax_gradient_matches_finite_differences():
    rng = np.random.default_rng(0)
    fs, D = _random_decisions(rng)
    st = _stacked(D, len(fs.indicators))
    weights = np.asarray(D.counts, dtype=float)
    x = rng.normal(scale=0.1, size=fs.n_features)
    _, grad = softmax_objective(x, st, weights, 1e-2, fs.n_base)
    for j in rng.choice(fs.n_features, size=15, replace=False):
        e = np.zeros_like(x)
        e[j] = 1e-3
        num = (
            softmax_objective(x + e, st, weights, 1e-2, fs.n_base)[0]
            - softmax_objective(x - e, st, weights, 1e-2, fs.n_base)[0]
        ) / 2e-3
        assert grad[j] == pytest.approx(num, rel=2e-2, abs=2e-4)


def test_softmax_objective_is_the_mean_log_loss_of_the_experts():
    # derived by hand, one decision at a time, against the vectorised objective
    rng = np.random.default_rng(1)
    fs, D = _random_decisions(rng, n=5)
    x = rng.normal(scale=0.3, size=fs.n_features)
    pol = LinearPolicy(fs, x[: fs.n_base], x[fs.n_base :])
    losses = []
    for B, a, e in zip(D.blocks, D.actives, D.experts):
        c = pol.costs(B.astype(float), a)
        losses.append(c[e] + np.log(np.exp(-c).sum()))
    want = float(np.average(losses, weights=D.counts))
    got, _ = softmax_objective(x, _stacked(D, len(fs.indicators)), np.asarray(D.counts, float), 0.0, fs.n_base)
    assert got == pytest.approx(want, rel=1e-4)


def test_softmax_fit_separates_what_it_can():
    # each decision's expert row is the one with the smallest first feature: a weight on it separates them all
    fs = FeatureSpace()
    D = Decisions()
    rng = np.random.default_rng(2)
    for _ in range(40):
        B = rng.normal(size=(6, fs.n_base))
        D.add(None, B, np.zeros(0, dtype=int), int(np.argmin(B[:, 0])))
    pol = LinearPolicy(fs)
    softmax_fit(pol, D, lam=1e-6, max_iter=200)
    picks = [int(np.argmin(pol.costs(b.astype(float), a))) for b, a in zip(D.blocks, D.actives)]
    assert picks == D.experts


def _sdc(verb=None, rel=None, landmark=None) -> Sdc:
    mk = lambda t: None if t is None else Span(None, None, t)  # noqa: E731
    return Sdc(verb=mk(verb), spatial_relation=mk(rel), landmark=mk(landmark))


def test_a_policy_trained_on_three_directions_reaches_them(corridor):
    # issue 34's own-training check on a small fixture: three directions from one start, three goals
    env = OfficeEnvironment(corridor, elevator_places=["S"])
    eps = [
        Episode("a", "corridor", Pose("S", NORTH), (_sdc("enter", "left", "second door"),), (SubGoal("D103"),), "103"),
        Episode("b", "corridor", Pose("S", NORTH), (_sdc("enter", "right", "first door"),), (SubGoal("D102"),), "102"),
        Episode("c", "corridor", Pose("S", NORTH), (_sdc("enter", "left", "first door"),), (SubGoal("D101"),), "101"),
    ]
    envs = {"corridor": env}
    trainer = DaggerTrainer(rounds=3, learner="softmax", seed=0).fit(envs, eps)
    ends = follow_all(envs, eps, trainer.features_, trainer.policy_, **trainer._rollout_params())
    ok, _ = score_rollouts(envs, eps, ends)
    assert all(ok), [e.place for e in ends]
    assert trainer.history_[-1]["agreement"] == 1.0


def test_an_unknown_learner_is_refused_before_any_work(corridor):
    from routekit.segment.plumbing.errors import ParameterError

    env = OfficeEnvironment(corridor, elevator_places=["S"])
    with pytest.raises(ParameterError, match="unknown learner 'adam'"):
        DaggerTrainer(learner="adam").fit({"corridor": env}, [])
