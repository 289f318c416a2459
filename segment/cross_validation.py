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

import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import clone

from .corpus import Instruction
from .errors import RoutekitError, TaskError, UsageError
from .metrics import exact_match, overlap_match

__all__ = [
    "fold_indices",
    "fold_groups",
    "complement",
    "run_parallel",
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
        raise UsageError(f"cross-validation needs at least 2 instructions, got {n}")
    if folds < 2:
        raise UsageError(f"folds must be at least 2, got {folds}")
    rng = np.random.default_rng(seed)
    if groups is None:
        if folds > n:
            raise UsageError(f"{folds} folds for {n} instructions")
        order = rng.permutation(n)
        return [np.sort(part) for part in np.array_split(order, folds)]
    groups = list(groups)
    if len(groups) != n:
        raise ValueError(f"{len(groups)} group keys for {n} items")
    keys = sorted(set(groups), key=str)
    keys = [keys[i] for i in rng.permutation(len(keys))]
    folds = min(folds, len(keys))
    if folds < 2:
        raise UsageError("grouped cross-validation needs at least 2 groups")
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
        raise UsageError(f"--group-by {group_by}: some instructions have no {group_by}")
    return groups


def complement(n: int, test: np.ndarray) -> np.ndarray:
    """The training indices of a fold: ``range(n)`` without ``test``, in order."""
    mask = np.ones(n, dtype=bool)
    mask[test] = False
    return np.flatnonzero(mask)


class _Unit:
    """One task of :func:`run_parallel`, tagged with its place in submission order; returns ``(index, result)``,
    or ``(index, _Failure)`` when the task raises, so that a failure reaches the caller the same way from every
    backend and names its unit."""

    def __init__(self, func, index: int):
        self.func, self.index = func, index
        self.__name__ = getattr(func, "__name__", "task")  # names the Dask task: batch_of__run_fold_1_calls

    def __call__(self, *args, **kwargs):
        try:
            return self.index, self.func(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 -- reported to the caller as one TaskError line
            return self.index, _Failure.of(exc)


@dataclass(frozen=True)
class _Failure:
    """A task's exception as plain, picklable data: its class (for routekit's own errors), message and traceback."""

    kind: type | None
    problem: str
    path: str | None
    line: int | None
    element: str | None
    trace: str

    @classmethod
    def of(cls, exc: Exception) -> _Failure:
        import traceback

        trace = "".join(traceback.format_exception(exc))
        if isinstance(exc, RoutekitError):
            return cls(type(exc), exc.problem, exc.path, exc.line, exc.element, trace)
        return cls(None, f"{type(exc).__name__}: {' '.join(str(exc).split())}".rstrip(": "), None, None, None, trace)

    def error(self, unit: str) -> RoutekitError:
        """The error to raise in the caller: routekit's own error class with ``(unit)`` after its problem, else a
        :class:`TaskError` ``unit: ExceptionType: message``; the task's traceback is a note (``--debug`` shows it)."""
        if self.kind is not None:
            try:
                err = self.kind(f"{self.problem} ({unit})", path=self.path, line=self.line, element=self.element)
            except TypeError:  # a subclass with another constructor
                err = TaskError(self.problem, path=self.path, line=self.line, element=unit)
        else:
            err = TaskError(self.problem, element=unit)
        if hasattr(err, "add_note"):
            err.add_note("the task's traceback:\n" + self.trace)
        return err


def run_parallel(tasks, *, jobs: int = 1, progress: bool = True, name: str = "task", describe=None) -> list:
    """Run joblib ``delayed`` tasks; their results in submission order, however many workers ran them and whichever
    finished first.

    The tasks run on ``jobs`` local processes (joblib's default backend), or, inside
    :func:`routekit.segment.cluster.use_scheduler` (``--scheduler``), on joblib's Dask backend, where arguments that
    several tasks share (the same object: a corpus, the maps, an environment) are sent to each worker once
    (``scatter``) instead of once per task. A task that raises stops the job with one error naming its unit
    (``name k/n``): :class:`~routekit.segment.errors.TaskError`, or the task's own RoutekitError class.

    With ``progress``, a tqdm bar on stderr (done / total, elapsed, ETA, and ``describe(result)`` of the last
    finished task) when stderr is a terminal, else one line ``name k/n done (describe(result))`` per finished task.
    """
    from .cluster import joblib_backend

    tasks = list(tasks)
    units = [(_Unit(func, k), args, kwargs) for k, (func, args, kwargs) in enumerate(tasks)]
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc=name, unit=name.split()[-1], file=sys.stderr, dynamic_ncols=True)
    results: dict[int, object] = {}
    try:
        with joblib_backend(units, jobs=jobs) as (n_jobs, units), warnings.catch_warnings():
            # after a failure the tasks still running are cancelled: the failure's one line says enough
            warnings.filterwarnings("ignore", message=r".*tasks which were still being processed")
            outputs = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(units)
            try:
                for done, (k, res) in enumerate(outputs, start=1):
                    if isinstance(res, _Failure):
                        raise res.error(f"{name} {k + 1}/{len(tasks)}")
                    extra = describe(res) if (progress and describe) else ""
                    if bar is not None:
                        if extra:
                            bar.set_postfix_str(extra, refresh=False)
                        bar.update(1)
                    elif progress:
                        print(
                            f"  {name} {done}/{len(tasks)} done" + (f" ({extra})" if extra else ""),
                            file=sys.stderr,
                            flush=True,
                        )
                    results[k] = res
            except RoutekitError:
                raise
            except Exception as exc:  # the runner itself failed: a worker died, the cluster went away
                pending = [k + 1 for k in range(len(tasks)) if k not in results]
                shown = ", ".join(map(str, pending[:5])) + (", ..." if len(pending) > 5 else "")
                raise TaskError(
                    f"{type(exc).__name__}: {' '.join(str(exc).split())}".rstrip(": "),
                    element=f"{name} {shown} of {len(tasks)} (a worker failed)",
                ) from exc
            finally:
                outputs.close()  # cancels the tasks still running after a failure
    finally:
        if bar is not None:
            bar.close()
    return [results[k] for k in range(len(tasks))]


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
    raise UsageError(f"unknown front end {name!r} (expected one of {', '.join(FRONT_ENDS)})")


def front_end_factory(front_end) -> Callable[[], object]:
    """A function making a fresh, unfitted front end for each fold.

    ``front_end`` is an estimator with ``fit`` / ``predict`` (each call returns ``sklearn.base.clone`` of it) or
    already such a function.
    """
    if hasattr(front_end, "fit") and hasattr(front_end, "predict"):
        return lambda: clone(front_end)
    if callable(front_end):
        return front_end
    raise UsageError(f"a front end needs fit() and predict(); got {type(front_end).__name__}")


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
        raise UsageError(f"parameters {', '.join(sorted(params))} apply to a named front end, not to an estimator")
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
