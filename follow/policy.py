"""The linear policy pi(s) = argmin_a w . phi(s, a) (Eqs. 1-5) and its loss-augmented subgradient step (Eqs. 6-11).

Weights come in two blocks matching :mod:`routekit.follow.features`: ``w`` over the base columns and ``W`` (one row
per indicator) over the indicator x base products, so for a decision with base block ``B`` and active indicators
``I`` the costs are ``B (w + sum_{i in I} W_i)``.

Learning (:func:`subgradient_step`) minimises the regularised multiclass hinge loss over aggregated decisions,

    l(s, a*, w) = lambda/2 ||w||^2 + w.phi(s, a*) - min_a [w.phi(s, a) - l_sa],   l_sa = 0 if a = a* else 1  (Eq. 8)

with the subgradient ``lambda w + phi(s, a*) - phi(s, a')`` at the loss-augmented action
``a' = argmin_a [w.phi(s, a) - l_sa]`` (Eqs. 9-10), taken decision by decision (stochastic subgradient; a
decision DAgger visited ``count`` times weighs ``count``), with the update ``w <- w - alpha_t g`` and
``alpha_t = alpha0 / t^gamma`` (Eq. 11); ``t`` counts passes over the aggregate (one per DAgger round by default:
Fig. 4's iteration index), so the step keeps decaying across rounds. Blocks are stored as float16 to keep the aggregate small.

Policy files are JSON: ``{"format": "routekit-policy", "version": 1, "env", "feature_names", "features",
"weights", "params", "sha256"}`` (Stata policies also ``"planner"``: the global decoder their ``decoder`` features
read, :meth:`routekit.follow.stata.decoder.GlobalDecoder.to_json`, and its unknown-SDC cost; and ``"tagger"``: the
SDC tagger that gives the test directions' SDCs, ``{"crf": base64 of its CRF model file
(:meth:`routekit.segment.sdc_tagger.SdcTagger.to_base64`), "floor", "directions", "gold_annotator"}``, what it was
trained on), the hash over the canonical JSON of everything else, the tagger included; a missing, truncated,
foreign or edited file raises :class:`routekit.segment.plumbing.errors.ModelError`. Never pickle. ``"tagger"`` came after
version 1 without changing it: an older routekit reads such a file (and ignores the tagger), and a file without
one still loads (:meth:`LinearPolicy.sdc_tagger` refuses it where the tagger is needed).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from routekit.segment.plumbing.atomic_write import atomic_output
from routekit.segment.plumbing.errors import ModelError

from .features import FeatureSpace

__all__ = [
    "LinearPolicy",
    "Decisions",
    "hinge_subgradient",
    "subgradient_step",
    "softmax_objective",
    "softmax_fit",
    "choose",
    "POLICY_FORMAT",
    "POLICY_VERSION",
]

POLICY_FORMAT = "routekit-policy"
POLICY_VERSION = 1


def choose(costs: np.ndarray, rng: np.random.Generator | None = None) -> int:
    """argmin of the costs; ties (within 1e-12) broken by ``rng`` when given, else the first."""
    m = costs.min()
    ties = np.flatnonzero(costs <= m + 1e-12)
    if len(ties) > 1 and rng is not None:
        return int(rng.choice(ties))
    return int(ties[0])


@dataclass(eq=False)
class LinearPolicy:
    """Weights ``w`` (n_base,) and ``W`` (n_indicators, n_base) over a :class:`FeatureSpace`."""

    features: FeatureSpace
    w: np.ndarray = None
    W: np.ndarray = None
    t: int = 0
    params: dict = field(default_factory=dict)
    planner: dict | None = None
    tagger: dict | None = None

    def __post_init__(self):
        nb, ni = self.features.n_base, len(self.features.indicators)
        self.w = np.zeros(nb) if self.w is None else np.asarray(self.w, dtype=float)
        self.W = np.zeros((ni, nb)) if self.W is None else np.asarray(self.W, dtype=float).reshape(ni, nb)

    def effective(self, active: np.ndarray) -> np.ndarray:
        return self.w + self.W[active].sum(axis=0) if len(active) else self.w

    def costs(self, B: np.ndarray, active: np.ndarray) -> np.ndarray:
        """w . phi(s, a) for every action (rows of ``B``)."""
        return B @ self.effective(active)

    def flat(self) -> np.ndarray:
        return np.concatenate([self.w, self.W.ravel()])

    def sdc_tagger(self, path=None):
        """The SDC tagger the policy file carries (:class:`routekit.segment.sdc_tagger.SdcTagger`).

        Raises
        ------
        ModelError
            Naming ``path`` (the policy file), in one line: the file carries no tagger, or its tagger does not load
            (not base64, or a CRF model file that is truncated or edited).
        """
        if self.tagger is None:
            raise ModelError(
                "policy file carries no SDC tagger (written before policy files kept one, or edited): "
                "train it again with `routekit policy train --env stata`",
                path=path,
            )
        from routekit.segment.sdc_tagger import SdcTagger

        try:
            return SdcTagger.from_base64(self.tagger["crf"])
        except KeyError:
            raise ModelError('malformed policy file (its SDC tagger has no "crf")', path=path) from None
        except ModelError as exc:
            raise ModelError(f"malformed policy file (its SDC tagger: {exc.problem})", path=path) from None

    # -- files ----------------------------------------------------------------------------------------------
    def to_json(self, env: str) -> dict:
        body = {
            "format": POLICY_FORMAT,
            "version": POLICY_VERSION,
            "env": env,
            "feature_names": self.features.names(),
            "features": self.features.to_json(),
            "weights": [float(x) for x in self.flat()],
            "params": dict(self.params, t=self.t),
        }
        if self.planner is not None:
            body["planner"] = self.planner
        if self.tagger is not None:
            body["tagger"] = self.tagger
        body["sha256"] = _digest(body)
        return body

    def save(self, path, env: str) -> None:
        with atomic_output(path) as fh:
            json.dump(self.to_json(env), fh)
            fh.write("\n")

    @classmethod
    def load(cls, path) -> tuple[LinearPolicy, str]:
        """``(policy, env name)`` from a policy file; :class:`ModelError` on anything wrong with it."""
        path = Path(path)
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ModelError("no such policy file", path=path) from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ModelError(f"not a routekit policy file (bad JSON: {exc})", path=path) from None
        if not isinstance(doc, dict) or doc.get("format") != POLICY_FORMAT:
            raise ModelError(f'not a routekit policy file (no "format": "{POLICY_FORMAT}")', path=path)
        if doc.get("version") != POLICY_VERSION:
            raise ModelError(
                f"policy file version {doc.get('version')!r}; this routekit reads {POLICY_VERSION}", path=path
            )
        digest = doc.pop("sha256", None)
        if digest != _digest(doc):
            raise ModelError("policy file checksum mismatch: the file was edited or truncated", path=path)
        try:
            feats = FeatureSpace.from_json(doc["features"])
            if doc["feature_names"] != feats.names():
                raise ModelError("feature names do not match this routekit's features", path=path)
            flat = np.asarray(doc["weights"], dtype=float)
            if flat.shape != (feats.n_features,):
                raise ModelError(f"{flat.size} weights for {feats.n_features} features", path=path)
            params = dict(doc["params"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"malformed policy file ({exc})", path=path) from None
        nb = feats.n_base
        t = int(params.pop("t", 0))
        planner = doc.get("planner")
        if planner is not None and not isinstance(planner, dict):
            raise ModelError("malformed policy file (planner is not an object)", path=path)
        tagger = doc.get("tagger")
        if tagger is not None and not isinstance(tagger, dict):
            raise ModelError("malformed policy file (tagger is not an object)", path=path)
        return (cls(feats, flat[:nb], flat[nb:], t=t, params=params, planner=planner, tagger=tagger), str(doc["env"]))


def _digest(body: dict) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


@dataclass(eq=False)
class Decisions:
    """Aggregated decisions (DAgger's dataset D): per decision a base block, active indicators, the expert's row,
    and a count (how many times it was visited: aggregation keeps duplicates as counts)."""

    blocks: list = field(default_factory=list)
    actives: list = field(default_factory=list)
    experts: list = field(default_factory=list)
    counts: list = field(default_factory=list)
    index: dict = field(default_factory=dict)

    def add(self, key, B: np.ndarray, active: np.ndarray, expert: int) -> None:
        k = self.index.get(key) if key is not None else None
        if k is not None:
            self.counts[k] += 1
            return
        if key is not None:
            self.index[key] = len(self.blocks)
        self.blocks.append(B.astype(np.float16))
        self.actives.append(np.asarray(active, dtype=np.int64))
        self.experts.append(int(expert))
        self.counts.append(1)

    def __len__(self) -> int:
        return len(self.blocks)

    def visits(self) -> int:
        return int(sum(self.counts))


def hinge_subgradient(
    policy: LinearPolicy, B: np.ndarray, active: np.ndarray, expert: int
) -> tuple[float, int, np.ndarray]:
    """One decision's hinge loss (Eq. 7), loss-augmented action a' (Eq. 10) and the data part of Eq. 9's
    subgradient in base coordinates, ``d = B[a*] - B[a']``, as ``(loss, a', d)``: the full phi difference is
    ``d`` on the base block and on the block of each active indicator.

    Examples
    --------
    Three actions, one feature each, w = 1: the expert (row 0) costs 0.5, row 1 costs 0.2, row 2 costs 3.
    a' = argmin(0.5, 0.2 - 1, 3 - 1) = row 1; loss = 0.5 - (0.2 - 1) = 1.3; gradient = phi(a*) - phi(a') = 0.3.

    >>> from routekit.follow.features import FeatureSpace
    >>> fs = FeatureSpace()
    >>> pol = LinearPolicy(fs)
    >>> pol.w[:] = 0; pol.w[0] = 1.0
    >>> B = np.zeros((3, fs.n_base)); B[:, 0] = [0.5, 0.2, 3.0]
    >>> loss, a, dw = hinge_subgradient(pol, B, np.zeros(0, dtype=int), 0)
    >>> round(loss, 6), a, round(float(dw[0]), 6)
    (1.3, 1, 0.3)
    """
    c = policy.costs(B, active)
    aug = c - 1.0
    aug[expert] = c[expert]
    a = int(np.argmin(aug))
    loss = float(c[expert] - aug[a])
    return loss, a, B[expert] - B[a]


def subgradient_step(
    policy: LinearPolicy,
    data: Decisions,
    *,
    alpha0: float = 0.02,
    gamma: float = 0.5,
    lam: float = 1e-4,
    rng: np.random.Generator | None = None,
) -> float:
    """One pass of Eq. 11 over the aggregated decisions with ``alpha_t = alpha0 / t^gamma`` (``t``: passes so far,
    this one included): for each decision, in ``rng``'s random order (or stored order),
    ``w <- w - alpha_t (count / mean count) (lambda w + phi(s, a*) - phi(s, a'))`` -- a decision visited ``count``
    times weighs as ``count`` copies; returns the pass's count-weighted mean hinge loss (before each step).

    Raises
    ------
    ValueError
        When there is nothing to learn from.
    """
    if not len(data):
        raise ValueError("no decisions to learn from")
    order = rng.permutation(len(data)) if rng is not None else np.arange(len(data))
    counts = np.asarray(data.counts, dtype=float)
    weights = counts / counts.mean()
    policy.t += 1
    alpha = alpha0 / policy.t**gamma
    loss_sum = 0.0
    for k in order:
        B = data.blocks[k].astype(np.float64)
        active, expert = data.actives[k], data.experts[k]
        loss, a, d = hinge_subgradient(policy, B, active, expert)
        loss_sum += counts[k] * loss
        step = alpha * weights[k]
        shrink = 1.0 - step * lam
        policy.w *= shrink
        policy.W *= shrink
        if a == expert:
            continue
        policy.w -= step * d
        if len(active):
            policy.W[active] -= step * d
    return loss_sum / counts.sum()


def _stacked(data: Decisions, n_indicators: int):
    """The aggregate as one matrix: every candidate row of every decision (float32), the decision each row belongs
    to, the offsets of the decisions' first rows, the experts' rows and the decisions' indicator matrix."""
    import scipy.sparse as sp

    sizes = np.array([len(b) for b in data.blocks], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    rows = np.concatenate([b.astype(np.float32) for b in data.blocks])
    owner = np.repeat(np.arange(len(sizes)), sizes)
    n = len(sizes)
    lens = np.array([len(a) for a in data.actives], dtype=np.int64)
    cols = np.concatenate(data.actives) if lens.sum() else np.zeros(0, dtype=np.int64)
    A = sp.csr_matrix((np.ones(len(cols)), cols, np.concatenate([[0], np.cumsum(lens)])), shape=(n, n_indicators))
    return rows, owner, offsets, offsets[:-1] + np.asarray(data.experts, dtype=np.int64), A, np.arange(len(rows))


def softmax_objective(x: np.ndarray, stacked, weights: np.ndarray, lam: float, nb: int) -> tuple[float, np.ndarray]:
    """Count-weighted mean negative log-likelihood of the expert's rows under ``p(a | s) = exp(-w.phi(s, a)) /
    sum_b exp(-w.phi(s, b))`` (the candidates of each state normalised against each other) plus ``lam/2 ||x||^2``,
    and its gradient; ``x`` is the policy's flat weights ``[w | W]``."""
    import scipy.sparse as sp

    rows, owner, offsets, expert_rows, A, S = stacked
    ni = A.shape[1]
    w, W = x[:nb], x[nb:].reshape(ni, nb)
    E = (w[None, :] + A @ W).astype(np.float32)
    sizes = np.diff(offsets)
    c = np.einsum("ij,ij->i", rows, np.repeat(E, sizes, axis=0))  # each decision's rows are contiguous
    starts = offsets[:-1]
    m = np.minimum.reduceat(c, starts)
    z = np.exp(-(c - np.repeat(m, sizes)))
    Z = np.add.reduceat(z, starts)
    nll = c[expert_rows] - m + np.log(Z)
    g = -(z / np.repeat(Z, sizes)) * np.repeat(weights, sizes)
    g[expert_rows] += weights
    # per-decision sums of g_r * row_r: one sparse (decisions x rows) product, no temporary of the rows' size
    GE = np.asarray(
        sp.csr_matrix((g.astype(np.float32), S, offsets), shape=(len(starts), len(rows))) @ rows, dtype=np.float64
    )  # float32 like the rows: no upcast copy of them
    grad = np.concatenate([GE.sum(axis=0), np.asarray(A.T @ GE).ravel()]) / weights.sum()
    value = float(weights @ nll) / weights.sum()
    return value + 0.5 * lam * float(x @ x), grad + lam * x


def softmax_fit(policy: LinearPolicy, data: Decisions, *, lam: float = 1e-5, max_iter: int = 100) -> float:
    """Fit the policy's weights to the aggregated decisions by minimising :func:`softmax_objective` with L-BFGS,
    warm-started from the current weights: a conditional-logit (ranking) learner over each state's candidates, the
    alternative to Eq. 11's subgradient steps. A decision visited ``count`` times weighs ``count``. Returns the
    final objective (without the penalty's share it is the mean log-loss of the expert's rows).

    Examples
    --------
    Two decisions of three candidates, one feature: the expert's row has the smallest value in both, so the
    fitted weight is positive and the policy picks the expert's rows.

    >>> from routekit.follow.features import FeatureSpace
    >>> fs = FeatureSpace()
    >>> pol = LinearPolicy(fs)
    >>> D = Decisions()
    >>> for vals, e in (([0.1, 0.5, 0.9], 0), ([0.7, 0.2, 0.8], 1)):
    ...     B = np.zeros((3, fs.n_base)); B[:, 0] = vals; D.add(None, B, np.zeros(0, dtype=int), e)
    >>> _ = softmax_fit(pol, D, lam=1e-3)
    >>> bool(pol.w[0] > 0), [int(np.argmin(pol.costs(b.astype(float), a))) for b, a in zip(D.blocks, D.actives)]
    (True, [0, 1])
    """
    from scipy.optimize import minimize

    if not len(data):
        raise ValueError("no decisions to learn from")
    nb = policy.features.n_base
    stacked = _stacked(data, len(policy.features.indicators))
    counts = np.asarray(data.counts, dtype=np.float64)
    res = minimize(
        softmax_objective,
        policy.flat(),
        args=(stacked, counts, lam, nb),
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": max_iter, "ftol": 1e-7},
    )
    policy.w = res.x[:nb].copy()
    policy.W = res.x[nb:].reshape(policy.W.shape).copy()
    policy.t += 1
    return float(res.fun)
