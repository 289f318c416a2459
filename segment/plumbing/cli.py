"""The ``routekit`` command-line framework: one parser, sub-commands discovered, paths checked, errors shown.

Packages contribute their commands through the ``routekit.commands`` entry-point group (see ``pyproject.toml``),
each a ``register(subparsers)`` function, so this module imports no routekit module outside the plumbing: the
``segment``, ``backend`` and ``follow`` commands arrive by their entry points.

This is the one place that turns an exception into a message. Errors in the user's input
(:class:`routekit.segment.plumbing.errors.RoutekitError`) print one line, ``routekit: error: FILE:LINE: problem``,
and exit with status 1; a value or option combination that cannot work
(:class:`~routekit.segment.plumbing.errors.ParameterError`, and the command line's own
:class:`~routekit.segment.plumbing.errors.UsageError`) exits with 2, as argparse's usage errors do; ``--debug``
shows the traceback instead. Warnings about odd but readable input
(:class:`routekit.segment.plumbing.errors.RoutekitWarning`) print one line each, ``routekit: warning: MESSAGE``.

Every path argument is declared with :func:`add_path_argument` and checked by :func:`check_paths` before the
command imports anything heavy or starts any work: a missing input, a directory where a file is expected (or the
reverse), an output folder that cannot be written each end the command at once with one line naming the path.

Ctrl-C ends any command with ``routekit: interrupted`` and exit status 130: the first stops the parallel workers
and removes half-written files as the exception unwinds; a second one, or clean-up that takes longer than
:data:`INTERRUPT_GRACE_S`, kills the remaining worker processes, removes half-written files and exits at once.

This module imports only the standard library at start-up (and each command imports what it needs), so that
``routekit --help`` and the path checks take a fraction of a second.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

from .errors import ParameterError, RoutekitError, RoutekitWarning
from .parallel import SCHEDULER_ENV

__all__ = [
    "main",
    "run",
    "build_parser",
    "print_json",
    "add_quiet_option",
    "add_jobs_options",
    "available_cores",
    "add_path_argument",
    "check_path",
    "check_paths",
    "COMMAND_ORDER",
    "INTERRUPT_GRACE_S",
]


COMMAND_ORDER = ("demo", "corpus", "map", "segment", "compare", "sail", "sdc", "policy")
"""Order of ``routekit --help``'s sub-commands: the demo first, then the front end's data and models, the
end-to-end comparison, SAIL, and the imitation-learning paper's SDCs and policy (later packages' commands that
are not listed follow in name order)."""

INTERRUPT_GRACE_S = 1.0
"""Seconds the first Ctrl-C's orderly clean-up may take before routekit kills the workers and exits anyway."""


def print_json(obj) -> None:
    """Print a result as JSON on stdout: sorted keys are not used, so fields keep the documented order."""
    print(json.dumps(obj, indent=2, ensure_ascii=False))


class _Parser(argparse.ArgumentParser):
    """An argument parser whose sub-commands report their own unknown arguments, with their own usage line.

    argparse leaves a sub-command's unrecognised arguments to the top-level parser, which then prints the top-level
    usage (``routekit [-h] [--debug] COMMAND ...``) for ``routekit corpus stats DIR --jsn``.
    """

    def parse_known_args(self, args=None, namespace=None):
        namespace, extras = super().parse_known_args(args, namespace)
        if extras and self.get_default("func") is not None:  # a leaf sub-command: nothing may be left over
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras


def build_parser() -> argparse.ArgumentParser:
    from importlib.metadata import entry_points

    parser = _Parser(
        prog="routekit",
        description="Natural-language route directions to motion through a building. "
        "New here? Run `routekit demo`; `routekit COMMAND --help` describes each command.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for ep in sorted(entry_points(group="routekit.commands"), key=lambda e: e.name):
        ep.load()(sub)
    rank = {name: k for k, name in enumerate(COMMAND_ORDER)}
    sub._choices_actions.sort(key=lambda a: (rank.get(a.dest, len(rank)), a.dest))  # the order --help lists
    return parser


# -- paths --------------------------------------------------------------------------------------------------------
PATH_KINDS = ("file", "dir", "file-or-dir", "out-file", "out-dir")


def add_path_argument(p, *flags, kind: str, what: str | None = None, **kwargs):
    """``p.add_argument(*flags, **kwargs)`` for a path that :func:`check_paths` checks before the command runs.

    ``kind`` is what the path must be: ``file``, ``dir`` or ``file-or-dir`` (an input that exists and can be read),
    ``out-file`` (a file to write: not a directory, in a folder that exists or can be made, and can be written) or
    ``out-dir`` (a folder to write into). ``what`` names it in the messages ("model file", "floor directory").
    """
    if kind not in PATH_KINDS:
        raise ValueError(f"unknown path kind {kind!r}")
    action = p.add_argument(*flags, **kwargs)
    p.set_defaults(_paths=tuple(p.get_default("_paths") or ()) + ((action.dest, kind, what),))
    return action


def _writable_folder(folder: Path) -> None:
    """``folder`` (which may not exist yet) can be made and written into: its nearest existing ancestor is a
    writable directory."""
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise RoutekitError("is a file, not a folder to write into", path=probe)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise RoutekitError("folder is not writable (permission denied)", path=probe)


def check_path(path, kind: str, what: str | None = None) -> None:
    """Raise :class:`~routekit.segment.plumbing.errors.RoutekitError` naming ``path`` if it cannot be what ``kind`` says.

    Examples
    --------
    >>> check_path(".", "file", "model file")
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.RoutekitError: .: is a directory, not a model file
    """
    path = Path(path)
    if kind == "out-file":
        if path.is_dir():
            raise RoutekitError(f"is a directory, not a {what or 'file'} to write", path=path)
        _writable_folder(path.parent)
        return
    if kind == "out-dir":
        if path.exists() and not path.is_dir():
            raise RoutekitError("is a file, not a folder to write into", path=path)
        _writable_folder(path)
        return
    noun = what or {"file": "file", "dir": "directory", "file-or-dir": "file or directory"}[kind]
    if not path.exists():
        raise RoutekitError(f"no such {noun}", path=path)
    if kind == "file" and path.is_dir():
        raise RoutekitError(f"is a directory, not a {noun}", path=path)
    if kind == "dir" and not path.is_dir():
        raise RoutekitError(f"is a file, not a {noun}", path=path)
    if not os.access(path, os.R_OK | (os.X_OK if path.is_dir() else 0)):
        raise RoutekitError("cannot be read (permission denied)", path=path)


def check_paths(args) -> None:
    """Check every path argument the command declared with :func:`add_path_argument` (skipping those not given)."""
    for dest, kind, what in getattr(args, "_paths", ()):
        value = getattr(args, dest, None)
        for v in value if isinstance(value, (list, tuple)) else [value]:
            if v is not None:
                check_path(v, kind, what)


def _show_warning(show):
    """A :func:`warnings.showwarning` that prints a :class:`RoutekitWarning` as one line on stderr and hands every
    other warning to ``show``."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RoutekitWarning):
            print(f"routekit: warning: {message}", file=sys.stderr if file is None else file)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


def _kill_workers() -> None:
    """Kill the worker processes this one started (joblib's, and anything they started), at once.

    The resource trackers of loky and multiprocessing are left alone: they clean up shared memory and semaphores
    and end by themselves when this process does (killed, loky would start a new one and it would complain).
    """
    try:
        import psutil
    except ImportError:  # pragma: no cover - psutil is a dependency
        return
    workers = []
    for child in psutil.Process().children(recursive=True):
        try:
            if not any("resource_tracker" in part for part in child.cmdline()):
                workers.append(child)
        except psutil.Error:
            pass
    for worker in workers:
        try:
            worker.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(workers, timeout=1.0)


_announced = threading.Event()  # "routekit: interrupted" has been printed


def _say_interrupted() -> None:
    if not _announced.is_set():
        _announced.set()
        sys.stderr.write("routekit: interrupted\n")
        sys.stderr.flush()


def _hard_stop(*_) -> None:
    """End the process now: kill the workers, remove half-written files, say so (once), exit 130."""
    from .atomic_write import remove_pending

    try:
        _kill_workers()
        remove_pending()
        _say_interrupted()
    finally:
        os._exit(130)


class _Interrupts:
    """SIGINT handling of one command (main thread only).

    The first Ctrl-C raises KeyboardInterrupt, so the command unwinds: joblib cancels its tasks, atomic writes
    remove their temporary files, :meth:`finish` kills any worker still running. A watchdog ends the process if
    that takes longer than :data:`INTERRUPT_GRACE_S`, and a second Ctrl-C ends it at once (:func:`_hard_stop`), so
    neither a busy worker nor a pool waiting for one keeps the command alive.

    With ``process`` (the ``routekit`` script, :func:`run`) the command owns the process: after an interrupt,
    further Ctrl-Cs are ignored while the interpreter exits, and the watchdog is armed again. Otherwise
    (:func:`main` called from Python) the previous SIGINT handler comes back when the command returns.
    """

    def __init__(self, *, process: bool = False):
        self.process = process
        self.interrupted = False
        self._timer = None
        self._old = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def _on_sigint(self, signum, frame):
        if self.interrupted:
            _hard_stop()
        self.interrupted = True
        self._watch()
        raise KeyboardInterrupt

    def _watch(self) -> None:
        self._timer = threading.Timer(INTERRUPT_GRACE_S, _hard_stop)
        self._timer.daemon = True
        self._timer.start()

    def finish(self) -> None:
        """After an interrupt: no worker may outlive the command; say so."""
        _kill_workers()
        _say_interrupted()

    def __exit__(self, *exc):
        if self._timer is not None:
            self._timer.cancel()
        if self._old is None:
            return False
        if self.interrupted and self.process:
            # The interpreter is about to exit. A Python handler would be reset to the default during finalisation
            # (a Ctrl-C then kills the process with SIGINT instead of exit 130); ignoring SIGINT is kept. The
            # watchdog sees that exiting takes no longer than the grace period.
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            self._watch()
        else:
            signal.signal(signal.SIGINT, self._old)
        return False


def main(argv: list[str] | None = None, *, process: bool = False) -> int:
    """Run one ``routekit`` command line; its exit status (0, 1 bad input, 2 usage, 130 interrupted).

    ``process`` is for :func:`run`, the script: the command owns the process (see :class:`_Interrupts`).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    with _Interrupts(process=process) as interrupts:
        try:
            check_paths(args)
            with warnings.catch_warnings(), _scheduler_context(args):
                if not args.debug:
                    warnings.showwarning = _show_warning(warnings.showwarning)
                status = args.func(args)
        except RoutekitError as exc:
            if args.debug:
                raise
            print(f"routekit: error: {exc.location_message()}", file=sys.stderr)
            return 2 if isinstance(exc, ParameterError) else 1
        except KeyboardInterrupt:
            interrupts.finish()
            return 130
        except BrokenPipeError:
            # The reader of stdout went away (``routekit ... --json | head``): stop quietly, as Python's documentation
            # advises, pointing stdout at devnull so the interpreter's final flush does not raise again.
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 1
    return int(status or 0)


def run() -> None:
    """The ``routekit`` script and ``python -m routekit``: :func:`main` on ``sys.argv``, then exit with its status."""
    sys.exit(main(process=True))


def _scheduler_context(args):
    """:func:`routekit.segment.plumbing.parallel.use_scheduler` for a command with ``--jobs`` (``--scheduler``, else
    ``$ROUTEKIT_SCHEDULER``); nothing for the others, which then never import the cluster module."""
    import contextlib

    if not hasattr(args, "scheduler"):
        return contextlib.nullcontext()
    from .parallel import scheduler_from_env, use_scheduler

    return use_scheduler(args.scheduler or scheduler_from_env())


def available_cores(*, at_most: int = 8) -> int:
    """The CPU cores this process may run on (its affinity where the system reports one), at most ``at_most``:
    the default ``--jobs`` of the commands whose defaults are sized for a whole machine (``policy``)."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(n, at_most))


def add_jobs_options(p, *, help: str = "parallel processes (default 1)", default: int = 1) -> None:
    """Add --jobs and --scheduler: the parallel jobs run on local processes or on a Dask cluster."""
    p.add_argument("--jobs", type=int, default=default, help=help)
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the parallel jobs on a Dask cluster: a scheduler's address (tcp://HOST:PORT) or local:N "
        f"for N local worker processes (default ${SCHEDULER_ENV}; needs the cluster extra, "
        "pip install '.[cluster]'); results are the same as a local run's",
    )


def add_quiet_option(p) -> None:
    """Add --quiet: no progress bar or per-fold lines on stderr (they are off anyway when stderr is not a terminal,
    except for one line per finished unit)."""
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


if __name__ == "__main__":  # pragma: no cover
    run()
