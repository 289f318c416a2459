"""k-fold cross-validation of chunkers over whole instructions (the CRF paper uses 6 folds).

Folds are deterministic for a given seed: instructions (or, with ``groups``,
whole groups such as maps or subjects) are shuffled by
``numpy.random.default_rng(seed)`` and dealt to folds. Folds run in parallel
with joblib; each fold trains a fresh clone of the front end on the other
folds and tags its own instructions. Scores are pooled over all folds' test
predictions, as conlleval pools one file.

A front end is routekit's ``"crf"`` or ``"baseline"``, or any estimator with
scikit-learn's ``fit(X, y)`` / ``predict(X)`` over token sequences (``X``: lists
of tokens, ``y``: lists of BIO tags), such as
:class:`routekit.segment.crf.DictFeatureChunker`; each fold fits a
``sklearn.base.clone`` of it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from joblib import delayed
from sklearn.base import clone

from .corpus import Instruction
from .metrics import exact_match, overlap_match
from .plumbing.errors import ParameterError
from .plumbing.parallel import run_parallel

__all__ = [
    "fold_indices",
    "fold_groups",
    "complement",
    "FoldPrediction",
    "cross_val_predict",
    "cross_validate",
    "make_front_end",
    "front_end_factory",
    "FRONT_ENDS",
]

FRONT_ENDS = ("crf", "baseline")


def fold_indices(n: int, folds: int = 6, *, seed: int = 0, groups: Sequence | None = None) -> list[np.ndarray]:
    """Test indices of each fold: a partition of ``range(n)`` into ``folds`` parts.

    With ``groups`` (one key per item), items of one group always share a fold;
    groups are shuffled, then each goes to the fold with the fewest items so
    far. If there are fewer groups than folds, there are as many folds as groups.

    Examples
    --------
    >>> [f.tolist() for f in fold_indices(6, 3, seed=0)]
    [[2, 3], [4, 5], [0, 1]]
    """
    if n < 2:
        raise ParameterError(f"cross-validation needs at least 2 instructions, got {n}")
    if folds < 2:
        raise ParameterError(f"folds must be at least 2, got {folds}")
    rng = np.random.default_rng(seed)
    if groups is None:
        if folds > n:
            raise ParameterError(f"{folds} folds for {n} instructions")
        order = rng.permutation(n)
        return [np.sort(part) for part in np.array_split(order, folds)]
    groups = list(groups)
    if len(groups) != n:
        raise ValueError(f"{len(groups)} group keys for {n} items")
    keys = sorted(set(groups), key=str)
    keys = [keys[i] for i in rng.permutation(len(keys))]
    folds = min(folds, len(keys))
    if folds < 2:
        raise ParameterError("grouped cross-validation needs at least 2 groups")
    members = {k: [] for k in keys}
    for i, g in enumerate(groups):
        members[g].append(i)
    parts: list[list[int]] = [[] for _ in range(folds)]
    for k in sorted(keys, key=lambda k: -len(members[k])):  # stable: ties keep the shuffled order
        min(parts, key=len).extend(members[k])
    return [np.array(sorted(p), dtype=np.int64) for p in parts]


def fold_groups(instructions: Sequence[Instruction], group_by: str | None) -> list | None:
    """Each instruction's group key for :func:`fold_indices` (its ``map`` or its writer's ``subject``), or None."""
    if group_by is None:
        return None
    groups = [getattr(i, group_by, None) if group_by != "subject" else i.extra.get("subject") for i in instructions]
    if any(g is None for g in groups):
        raise ParameterError(f"--group-by {group_by}: some instructions have no {group_by}")
    return groups


def complement(n: int, test: np.ndarray) -> np.ndarray:
    """The training indices of a fold: ``range(n)`` without ``test``, in order."""
    mask = np.ones(n, dtype=bool)
    mask[test] = False
    return np.flatnonzero(mask)


@dataclass(frozen=True)
class FoldPrediction:
    """One fold's test instructions and the tags the front end predicted for them."""

    fold: int
    test: np.ndarray
    predicted: list[list[str]]
    model: object


def make_front_end(name: str, **params):
    """A fresh front end by name: ``"crf"`` (:class:`routekit.segment.crf.CrfChunker` with ``params``) or ``"baseline"``."""
    if name == "crf":
        from .crf import CrfChunker

        return CrfChunker(**params)
    if name == "baseline":
        from .baseline import RuleBaseline

        return RuleBaseline()
    raise ParameterError(f"unknown front end {name!r} (expected one of {', '.join(FRONT_ENDS)})")


def front_end_factory(front_end) -> Callable[[], object]:
    """A function making a fresh, unfitted front end for each fold.

    ``front_end`` is an estimator with ``fit`` / ``predict`` (each call returns ``sklearn.base.clone`` of it) or
    already such a function.
    """
    if hasattr(front_end, "fit") and hasattr(front_end, "predict"):
        return lambda: clone(front_end)
    if callable(front_end):
        return front_end
    raise ParameterError(f"a front end needs fit() and predict(); got {type(front_end).__name__}")


def _run_fold(k: int, test: np.ndarray, instructions: Sequence[Instruction], factory: Callable, keep_model: bool):
    train = [instructions[i] for i in complement(len(instructions), test)]
    model = factory()
    model.fit([i.sequence() for i in train], [list(i.labels) for i in train])
    predicted = [list(p) for p in model.predict([instructions[i].sequence() for i in test])]
    return FoldPrediction(k, test, predicted, model if keep_model else None)


def cross_val_predict(
    instructions: Sequence[Instruction],
    factory,
    *,
    folds: int = 6,
    seed: int = 0,
    groups: Sequence | None = None,
    jobs: int = 1,
    keep_models: bool = False,
    progress: bool = True,
) -> list[FoldPrediction]:
    """Train a fresh front end on each fold's complement and tag the fold; one :class:`FoldPrediction` per fold.

    ``factory`` is a function returning an unfitted front end, or an estimator that each fold clones.
    """
    factory = front_end_factory(factory)
    parts = fold_indices(len(instructions), folds, seed=seed, groups=groups)
    tasks = (delayed(_run_fold)(k, test, instructions, factory, keep_models) for k, test in enumerate(parts))
    results = run_parallel(
        tasks, jobs=jobs, progress=progress, name="cv: fold", describe=lambda r: f"{len(r.test)} instructions"
    )
    return sorted(results, key=lambda r: r.fold)


def cross_validate(
    instructions: Sequence[Instruction],
    front_end="crf",
    *,
    folds: int = 6,
    seed: int = 0,
    group_by: str | None = None,
    jobs: int = 1,
    progress: bool = True,
    **params,
) -> dict:
    """Cross-validate a front end; the ``segment cv --json`` result.

    ``front_end`` is a name of :data:`FRONT_ENDS` (built with ``params``) or an estimator with ``fit`` /
    ``predict`` over token sequences (cloned for each fold; ``params`` must then be empty).

    Returns ``{"front_end", "folds", "exact": {...} or None, "overlap": {...}}``;
    exact match is None for the baseline, which marks no chunk boundaries (as
    in the paper's Table 4).
    """
    groups = fold_groups(instructions, group_by)
    if isinstance(front_end, str):
        name, factory = front_end, (lambda: make_front_end(front_end, **params))
    elif params:
        raise ParameterError(f"parameters {', '.join(sorted(params))} apply to a named front end, not to an estimator")
    else:
        name, factory = type(front_end).__name__, front_end
    results = cross_val_predict(
        instructions, factory, folds=folds, seed=seed, groups=groups, jobs=jobs, progress=progress
    )
    gold, pred = [], []
    for r in results:
        gold.extend(list(instructions[i].labels) for i in r.test)
        pred.extend(r.predicted)
    return {
        "front_end": name,
        "folds": len(results),
        "exact": exact_match(gold, pred).to_json() if name != "baseline" else None,
        "overlap": overlap_match(gold, pred).to_json(),
    }
