"""Where :func:`routekit.segment.plumbing.parallel.run_parallel` runs its tasks: local joblib processes or a Dask cluster.

Without a scheduler, ``run_parallel`` runs on joblib's local processes (``jobs`` of them). Inside
``with use_scheduler(ADDRESS):`` (what ``--scheduler ADDRESS`` and ``ROUTEKIT_SCHEDULER`` do on the command line) it
runs the same tasks on joblib's Dask backend instead: ``ADDRESS`` is a running scheduler's address
(``tcp://host:8786``), given to ``dask.distributed.Client``, or ``local:N``, which starts a ``LocalCluster`` of ``N``
single-threaded worker processes on this machine. The client is made once, at the first parallel job inside the
block, and closed (with its local cluster) when the block ends. Dask is the optional ``cluster`` extra
(``pip install '.[cluster]'`` in the checkout).

The scheduler is set in a context variable, so it reaches every ``run_parallel`` call of the command without a
parameter in every function between the command line and the runner, and nested calls in worker processes (where
the variable is unset) stay local.
"""

from __future__ import annotations

import contextvars
import logging
import os
import sys
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field

from .errors import ParameterError, RoutekitError, TaskError

__all__ = [
    "SCHEDULER_ENV",
    "EXTRA",
    "Scheduler",
    "parse_scheduler",
    "use_scheduler",
    "current_scheduler",
    "scheduler_from_env",
    "shared_inputs",
    "joblib_backend",
    "workers_ignore_ctrl_c",
]

SCHEDULER_ENV = "ROUTEKIT_SCHEDULER"
"""Environment variable read as ``--scheduler``'s default."""

EXTRA = "cluster"
"""The optional dependency group that installs Dask: ``pip install '.[cluster]'`` in the checkout."""


@dataclass
class Scheduler:
    """A Dask scheduler to run parallel jobs on: an address, or ``local:N`` (a local cluster of N workers).

    The ``client`` (a ``dask.distributed.Client``) is connected lazily by :meth:`connect`, once.
    """

    address: str | None = None
    local_workers: int | None = None
    client: object = field(default=None, repr=False, compare=False)
    _cluster: object = field(default=None, repr=False, compare=False)

    def connect(self):
        """The ``dask.distributed.Client`` of this scheduler (made on the first call)."""
        if self.client is None:
            from dask.distributed import Client, LocalCluster

            if self.local_workers is not None:
                self._cluster = LocalCluster(
                    n_workers=self.local_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=logging.ERROR,
                )
                self.client = Client(self._cluster, set_as_default=False)
            else:
                try:
                    self.client = Client(self.address, set_as_default=False)
                except (OSError, TimeoutError, ValueError) as exc:
                    raise ParameterError(
                        f"--scheduler {self.address}: cannot connect to the Dask scheduler "
                        f"({type(exc).__name__}: {exc})"
                    ) from None
        return self.client

    def close(self) -> None:
        """Close the client and the local cluster, if any were made."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __str__(self) -> str:
        return f"local:{self.local_workers}" if self.local_workers is not None else str(self.address)


def _require_dask() -> None:
    try:
        import dask  # noqa: F401
        import distributed  # noqa: F401
    except ImportError as exc:
        raise ParameterError(
            f"--scheduler needs Dask, which is not installed ({exc.name} is missing): in routekit's "
            f"checkout, pip install '.[{EXTRA}]' (dask and distributed)"
        ) from None


def parse_scheduler(value: str) -> Scheduler:
    """A :class:`Scheduler` from ``--scheduler``'s value; a :class:`ParameterError` if Dask is missing or it is malformed.

    Examples
    --------
    >>> parse_scheduler("local:2").local_workers
    2
    >>> parse_scheduler("tcp://10.0.0.5:8786").address
    'tcp://10.0.0.5:8786'
    """
    value = value.strip()
    if not value:
        raise ParameterError("--scheduler: empty address (expected HOST:PORT, tcp://HOST:PORT or local:N)")
    if value.startswith("local:"):
        n = value[len("local:") :]
        if not n.isdigit() or int(n) < 1:
            raise ParameterError(f"--scheduler {value}: expected local:N with N >= 1 workers")
        _require_dask()
        return Scheduler(local_workers=int(n))
    _require_dask()
    return Scheduler(address=value)


_CURRENT: contextvars.ContextVar[Scheduler | None] = contextvars.ContextVar("routekit_scheduler", default=None)


def current_scheduler() -> Scheduler | None:
    """The scheduler parallel jobs run on now (None: joblib's local processes)."""
    return _CURRENT.get()


def scheduler_from_env() -> str | None:
    """``$ROUTEKIT_SCHEDULER`` when set and not empty, else None."""
    return os.environ.get(SCHEDULER_ENV) or None


@contextmanager
def use_scheduler(address: str | Scheduler | None):
    """Run every :func:`~routekit.segment.plumbing.parallel.run_parallel` call inside the block on ``address``.

    ``address`` is a scheduler address, ``local:N``, a :class:`Scheduler`, or None (local processes, a no-op). A
    scheduler made here from a string is closed when the block ends. Yields the :class:`Scheduler` (or None).
    """
    if address is None:
        yield None
        return
    own = not isinstance(address, Scheduler)
    scheduler = parse_scheduler(address) if own else address
    token = _CURRENT.set(scheduler)
    try:
        yield scheduler
    finally:
        _CURRENT.reset(token)
        if own:
            scheduler.close()


_ATOMS = (type(None), bool, int, float, complex, str, bytes)


def shared_inputs(tasks) -> list:
    """The arguments that more than one of joblib's ``(func, args, kwargs)`` tasks receive as the same object
    (a corpus, the maps, an environment): what the Dask backend scatters to every worker once. Numbers, strings
    and None are left out.

    Examples
    --------
    >>> corpus, maps = ["i1", "i2"], {"m": 1}
    >>> tasks = [(len, (corpus, k, maps), {}) for k in range(3)]
    >>> [type(x).__name__ for x in shared_inputs(tasks)]
    ['list', 'dict']
    """
    first: dict[int, object] = {}
    tasks_using: dict[int, int] = {}
    for _, args, kwargs in tasks:
        for obj in {id(a): a for a in (*args, *kwargs.values()) if not isinstance(a, _ATOMS)}.values():
            first.setdefault(id(obj), obj)
            tasks_using[id(obj)] = tasks_using.get(id(obj), 0) + 1
    return [first[i] for i, n in tasks_using.items() if n > 1]


def workers_ignore_ctrl_c() -> None:
    """Start joblib's local worker processes with SIGINT blocked, so that Ctrl-C, which a terminal sends to the
    whole process group, reaches only routekit (its command line then stops the workers: see
    :mod:`routekit.segment.plumbing.cli`) and no worker prints a KeyboardInterrupt traceback, not even one still
    importing.

    The standard library spawns its resource tracker the same way (bpo-33613): the mask is blocked in the spawning
    thread around the spawn and inherited by the child. loky starts its workers through
    ``loky.backend.fork_exec.fork_exec``; this wraps that function once. If a later joblib moves it, the wrapper is
    not installed and only the tracebacks come back.
    """
    import signal

    try:
        from joblib.externals.loky.backend import fork_exec as module
    except ImportError:  # pragma: no cover - another joblib layout
        return
    spawn = getattr(module, "fork_exec", None)
    if spawn is None or getattr(spawn, "_routekit_blocks_sigint", False) or not hasattr(signal, "pthread_sigmask"):
        return

    def fork_exec(*args, **kwargs):
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            return spawn(*args, **kwargs)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    fork_exec._routekit_blocks_sigint = True
    module.fork_exec = fork_exec


@contextmanager
def joblib_backend(tasks: list, *, jobs: int):
    """Configure joblib for the current scheduler around one ``Parallel`` call; yields ``(n_jobs, tasks)``.

    No scheduler: joblib's default backend with ``jobs`` processes (sequential for 1, also inside a Dask worker,
    so nested calls stay local) and ``tasks`` unchanged. A scheduler: the Dask backend on its client with all its
    workers' threads, and the :func:`shared_inputs` of ``tasks`` scattered to every worker once, the tasks
    receiving their futures instead. (joblib's own ``scatter=`` hashes the data into its key, so a second job
    scattering equal data can find it released by the first: "lost dependencies"; ``hash=False`` keys are unique.)
    """
    from joblib import parallel_config

    scheduler = current_scheduler()
    if scheduler is None:
        if jobs == 1:
            with parallel_config(backend="sequential"):
                yield 1, tasks
        else:
            workers_ignore_ctrl_c()
            yield jobs, tasks
        return
    client = scheduler.connect()
    shared = shared_inputs(tasks)
    futures = dict(zip(map(id, shared), client.scatter(shared, broadcast=True, hash=False))) if shared else {}

    def sent(a):
        return futures.get(id(a), a)

    tasks = [(func, [sent(a) for a in args], {k: sent(a) for k, a in kwargs.items()}) for func, args, kwargs in tasks]
    with parallel_config(backend="dask", client=client, wait_for_workers_timeout=60):
        yield -1, tasks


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
    :func:`routekit.segment.plumbing.parallel.use_scheduler` (``--scheduler``), on joblib's Dask backend, where arguments that
    several tasks share (the same object: a corpus, the maps, an environment) are sent to each worker once
    (``scatter``) instead of once per task. A task that raises stops the job with one error naming its unit
    (``name k/n``): :class:`~routekit.segment.plumbing.errors.TaskError`, or the task's own RoutekitError class.

    With ``progress``, a tqdm bar on stderr (done / total, elapsed, ETA, and ``describe(result)`` of the last
    finished task) when stderr is a terminal, else one line ``name k/n done (describe(result))`` per finished task.
    """
    from joblib import Parallel  # here, not at the top: the command line's parser reads this module (SCHEDULER_ENV)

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
