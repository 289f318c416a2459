"""The ``routekit`` command line.

One parser, one sub-command group per package. Packages contribute their
commands through the ``routekit.commands`` entry-point group (see
``pyproject.toml``), each a ``register(subparsers)`` function, so this module
never imports ``backend`` or ``follow``.

Errors in the user's input (:class:`routekit.segment.plumbing.errors.RoutekitError`) print one
line, ``routekit: error: FILE:LINE: problem``, and exit with status 1; usage
errors exit with 2; ``--debug`` shows the traceback instead. Warnings about odd but readable input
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

from .plumbing.errors import ParameterError, RoutekitError, RoutekitWarning
from .plumbing.parallel import SCHEDULER_ENV

__all__ = [
    "main",
    "run",
    "register",
    "print_json",
    "add_crf_options",
    "add_quiet_option",
    "add_jobs_options",
    "add_path_argument",
    "check_path",
    "check_paths",
    "sdcs_table",
    "crf_params_from_args",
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
    from .plumbing.atomic_write import remove_pending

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
    from .plumbing.parallel import scheduler_from_env, use_scheduler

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


def _template_arg(value: str):
    """A preset name, or a template file (CRF++ syntax, one line per feature)."""
    from pathlib import Path

    from .features import PRESETS

    if value in PRESETS:
        return value
    from .features import compile_template
    from .plumbing.errors import TemplateError

    path = Path(value)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{value!r} is neither a preset ({', '.join(PRESETS)}) nor a template file")
    try:
        lines = tuple(path.read_text(encoding="utf-8").splitlines())
        compile_template(lines)
    except UnicodeDecodeError as exc:
        raise argparse.ArgumentTypeError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except TemplateError as exc:
        raise argparse.ArgumentTypeError(
            f"{path}:{exc.line}: {exc.problem}" if exc.line else f"{path}: {exc.problem}"
        ) from None
    return lines


def crf_params_from_args(args) -> dict:
    """The :class:`routekit.segment.crf.CrfChunker` parameters given by :func:`add_crf_options`'s flags."""
    return {
        "template": args.template,
        "algorithm": args.algorithm,
        "c1": args.c1,
        "c2": args.c2,
        "max_iterations": args.max_iterations or None,
        "tag_scheme": getattr(args, "tag_scheme", "bio"),
    }


def add_quiet_option(p) -> None:
    """Add --quiet: no progress bar or per-fold lines on stderr (they are off anyway when stderr is not a terminal,
    except for one line per finished unit)."""
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


def add_crf_options(
    p, *, c1: float = 0.1, c2: float = 0.1, max_iterations: int | None = 200, tag_scheme: bool = True
) -> None:
    """Add the CRF's --template, --algorithm, --c1, --c2, --max-iterations and (unless ``tag_scheme`` is false:
    commands whose decoders read BIO models) --tag-scheme flags to a sub-command."""
    p.add_argument(
        "--template",
        type=_template_arg,
        default="paper",
        help="feature template: a preset (paper = the CRF paper's Table 2, default; rich; conll; conll-rich) or a file",
    )
    p.add_argument(
        "--algorithm",
        default="lbfgs",
        choices=("lbfgs", "l2sgd", "ap", "pa", "arow"),
        help="CRFsuite training algorithm (default lbfgs)",
    )
    p.add_argument("--c1", type=float, default=c1, help=f"L1 regularisation (lbfgs; default {c1:g})")
    p.add_argument("--c2", type=float, default=c2, help=f"L2 regularisation (lbfgs, l2sgd; default {c2:g})")
    p.add_argument(
        "--max-iterations",
        type=int,
        default=max_iterations,
        help=f"stop training after this many iterations (default {max_iterations or 'until convergence'};"
        " 0 = until convergence)",
    )
    if not tag_scheme:
        return
    p.add_argument(
        "--tag-scheme",
        choices=("bio", "bioes"),
        default="bio",
        help="tags the CRF trains on (default bio; bioes marks one-token chunks and chunk ends, and "
        "predictions are read back as BIO; the map-constrained decoders need bio)",
    )


def _cmd_train(args) -> int:
    from .corpus import read_corpus

    instructions = read_corpus(args.corpus)  # a bad corpus is reported before scikit-learn is imported
    from .crf import CrfChunker

    print(f"training on {len(instructions)} instructions from {args.corpus}", file=sys.stderr)
    model = CrfChunker(**crf_params_from_args(args), progress=not args.quiet)
    model.fit([i.sequence() for i in instructions], [list(i.labels) for i in instructions])
    model.save(args.output)
    print(f"wrote {args.output} ({len(model.classes_)} labels)", file=sys.stderr)
    return 0


def _cmd_tag(args) -> int:
    from .labels import chunks
    from .model_file import read_model_file
    from .plumbing.errors import CorpusError

    read_model_file(args.model)  # a bad model file is reported before scikit-learn and spaCy are imported
    from .crf import CrfChunker
    from .tokenize import tokenize

    text = " ".join(args.text)
    tokens = tokenize(text)
    if not tokens:
        raise CorpusError("empty instruction: nothing to tag")
    model = CrfChunker.load(args.model)
    tags = model.predict_one(tokens)
    found = [
        {"label": c.label, "start": c.start, "end": c.end, "text": " ".join(tokens[c.start : c.end])}
        for c in chunks(tags)
    ]
    if args.json:
        print_json({"tokens": tokens, "labels": tags, "chunks": found})
    else:
        width = max(len(t) for t in [*tokens, "token"])
        print(f"{'token':<{width}}  tag")
        for tok, tag in zip(tokens, tags):
            print(f"{tok:<{width}}  {tag}")
        print()
        print("chunks:")
        for c in found:
            print(f"{c['label']}: {c['text']}")
    return 0


def _cmd_cv(args) -> int:
    from .corpus import read_corpus

    instructions = read_corpus(args.corpus)  # a bad corpus is reported before joblib and scikit-learn are imported
    from .cross_validation import cross_validate, fold_groups, fold_indices

    groups = fold_groups(instructions, args.group_by)
    runs = len(fold_indices(len(instructions), args.folds, seed=args.seed, groups=groups))
    grouped = "" if groups is None else f", grouped by {args.group_by}"
    if runs != args.folds:
        grouped += f" (--folds {args.folds}, but there are only {len(set(groups))} {args.group_by}s)"
    print(
        f"{runs}-fold cross-validation of {args.front_end} on {len(instructions)} instructions{grouped}",
        file=sys.stderr,
    )
    params = crf_params_from_args(args) if args.front_end == "crf" else {}
    result = cross_validate(
        instructions,
        args.front_end,
        folds=args.folds,
        seed=args.seed,
        group_by=args.group_by,
        jobs=args.jobs,
        progress=not args.quiet,
        **params,
    )
    if args.json:
        print_json(result)
    else:
        print(f"front end: {result['front_end']}   folds: {result['folds']}")
        for kind in ("exact", "overlap"):
            r = result[kind]
            if r is None:
                print(f"{kind:8} -   (the baseline marks no chunk boundaries, as in the paper)")
            else:
                print(f"{kind:8} precision {r['precision']:6.2f}  recall {r['recall']:6.2f}  F1 {r['f1']:6.2f}")
    return 0


def _grid_point(value: str) -> dict:
    """One ``--grid`` setting: ``c1=0.1,c2=0.1,max_iterations=200`` (``max_iterations=0``: until convergence)."""
    point = {}
    for item in value.split(","):
        name, sep, text = item.partition("=")
        name, text = name.strip().replace("-", "_"), text.strip()
        if not sep or not name or not text:
            raise argparse.ArgumentTypeError(f"{value!r}: expected NAME=VALUE[,NAME=VALUE...], e.g. c1=0.1,c2=0.1")
        try:
            number = float(text)
        except ValueError:
            point[name] = None if text.lower() == "none" else text
            continue
        point[name] = int(number) if name == "max_iterations" else number
    if point.get("max_iterations") == 0:
        point["max_iterations"] = None
    return point


def _cmd_tune(args) -> int:
    from .corpus import read_corpus

    instructions = read_corpus(args.corpus)  # a bad corpus is reported before joblib and scikit-learn are imported
    from .crf import CrfChunker
    from .model_selection import CRF_SWEEP, nested_cross_validate

    grid = args.grid or [dict(p) for p in CRF_SWEEP]
    print(
        f"nested cross-validation of crf on {len(instructions)} instructions: {args.folds} outer folds, "
        f"{args.inner_folds} inner folds, {len(grid)} settings",
        file=sys.stderr,
    )
    result = nested_cross_validate(
        instructions,
        CrfChunker(**crf_params_from_args(args)),
        grid,
        folds=args.folds,
        inner_folds=args.inner_folds,
        seed=args.seed,
        select_by=args.select_by,
        jobs=args.jobs,
    )
    if args.json:
        print_json(result)
        return 0

    def setting(p):
        return ", ".join(f"{k} {'until convergence' if v is None else v}" for k, v in p.items())

    print(
        f"{result['folds']} outer folds x {result['inner_folds']} inner folds (seed {result['seed']}), "
        f"chosen by inner {result['select_by']} F1"
    )
    for f in result["outer_folds"]:
        inner = "   ".join(f"{s['exact_f1']:.2f}/{s['overlap_f1']:.2f}" for s in f["inner"])
        print(f"  outer fold {f['fold'] + 1}: inner exact/overlap F1 {inner}  -> {setting(f['chosen'])}")
    for name, r in (
        ("nested (tuned inside each fold)", result["nested"]),
        (f"untuned default ({setting(result['default']['params'])})", result["default"]),
    ):
        print(f"{name}: exact F1 {r['exact']['f1']:.2f}  overlap F1 {r['overlap']['f1']:.2f}")
    return 0


def _cmd_conll(args) -> int:
    from .conll2000 import run_conll2000

    result = run_conll2000(
        args.train,
        args.test,
        holdout=args.holdout,
        predictions=args.predictions,
        template=args.template,
        tag_scheme=args.tag_scheme,
        c1=args.c1,
        c2=args.c2,
        algorithm=args.algorithm,
        max_iterations=args.max_iterations or None,
        limit=args.limit,
    )
    if args.json:
        print_json(result)
    else:
        print(
            f"CoNLL-2000 {result['scored_on']}: precision {result['precision']:.2f}  recall {result['recall']:.2f}  "
            f"F1 {result['f1']:.2f}   (train {result['train_s']:.1f} s, tagging {result['tag_tokens_per_s']:,.0f} tokens/s)"
        )
    return 0


def _cmd_sdc_train(args) -> int:
    from .stata import gold_annotator, load_stata_floor

    floor = load_stata_floor(args.data)  # a bad floor directory is reported before scikit-learn is imported
    from .sdc_tagger import SdcTagger

    gold = gold_annotator(floor, args.annotator)
    idx = floor.annotated_by(gold)
    print(f"training the SDC tagger on {len(idx)} directions annotated by {gold}", file=sys.stderr)
    tagger = SdcTagger().fit([list(floor.directions[i].tokens) for i in idx], [floor.annotations[gold][i] for i in idx])
    tagger.save(args.output)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _cmd_sdc_eval(args) -> int:
    from .stata import gold_annotator, load_stata_floor

    floor = load_stata_floor(args.data)  # a bad floor directory is reported before scikit-learn is imported
    if args.model:
        from .model_file import read_model_file

        read_model_file(args.model)
    from .sdc import RuleSdcExtractor, group_fields, score_sdcs, spans_from_tags
    from .sdc_tagger import SdcTagger, cross_validate_sdcs

    gold_name = gold_annotator(floor, args.annotator)
    gold = floor.annotations[gold_name]
    idx = floor.annotated_by(gold_name)
    toks = [list(floor.directions[i].tokens) for i in idx]
    truth = [gold[i] for i in idx]
    if args.model:
        print(f"scoring {args.model} on {len(idx)} directions of {floor.path}", file=sys.stderr)
        predicted = SdcTagger.load(args.model).predict(toks)
        protocol = "saved model"
    else:
        subjects = [floor.directions[i].subject for i in idx]
        print(f"{args.folds}-fold cross-validation by subject on {len(idx)} directions ({gold_name})", file=sys.stderr)
        predicted = cross_validate_sdcs(
            toks, truth, subjects, folds=args.folds, seed=args.seed, jobs=args.jobs, progress=not args.quiet
        )
        protocol = f"{args.folds}-fold cross-validation by subject"
    ours = score_sdcs(truth, predicted)
    rule = score_sdcs(truth, [group_fields(spans_from_tags(t, RuleSdcExtractor().predict_one(t))) for t in toks])
    result = {
        "sdc": ours["sdc"],
        "lenient": ours["lenient"],
        "fields": ours["fields"],
        "gold": gold_name,
        "protocol": protocol,
        "directions": len(idx),
        "rule_baseline": {k: rule[k] for k in ("sdc", "lenient", "fields")},
        "snapped_spans": floor.snapped.get(gold_name, 0),
    }

    def versus(other):
        both = [i for i in idx if i in floor.annotations[other]]
        sc = score_sdcs([gold[i] for i in both], [floor.annotations[other][i] for i in both])
        return {"annotator": other, "directions": len(both), **{k: sc[k] for k in ("sdc", "lenient", "fields")}}

    if "crf_chunker" in floor.annotations:
        result["peer"] = versus("crf_chunker")
    humans = [a for a in sorted(floor.annotations) if a not in ("crf_chunker", gold_name)]
    if humans:
        result["inter_annotator"] = versus(humans[0])
    if args.json:
        print_json(result)
    else:
        print(_sdc_table(result))
    return 0


def _sdc_table(result: dict) -> str:
    rows = [("routekit SDC tagger (" + result["protocol"] + ")", result)]
    rows.append(("rule-only extractor", result["rule_baseline"]))
    for key, label in (("peer", "peer: crf_chunker"), ("inter_annotator", "inter-annotator")):
        if key in result:
            rows.append((f"{label} ({result[key]['annotator']})", result[key]))
    w = max(len(name) for name, _ in rows)  # the first column is as wide as its longest name
    out = [
        f"gold: {result['gold']}, {result['directions']} directions",
        f"{'':{w}} {'SDC P':>6} {'R':>6} {'F1':>6} {'lenient F1':>10} {'figure':>7} {'verb':>6} {'SR':>6} {'landm.':>6}",
    ]
    for name, r in rows:
        f = r["fields"]
        out.append(
            f"{name:{w}} {r['sdc']['precision']:6.2f} {r['sdc']['recall']:6.2f} {r['sdc']['f1']:6.2f} "
            f"{r['lenient']['f1']:10.2f} {f['figure']:7.2f} {f['verb']:6.2f} {f['spatial_relation']:6.2f} "
            f"{f['landmark']:6.2f}"
        )
    return "\n".join(out)


def _cmd_sdc_extract(args) -> int:
    from .plumbing.errors import CorpusError
    from .sdc import RuleSdcExtractor, group_fields, spans_from_tags

    if args.model:
        from .model_file import read_model_file

        read_model_file(args.model)  # a bad model file is reported before scikit-learn and spaCy are imported
    from .sdc_tagger import SdcTagger
    from .tokenize import tokenize

    text = " ".join(args.text)
    tokens = tokenize(text)
    if not tokens:
        raise CorpusError("empty direction: nothing to extract")
    tags = SdcTagger.load(args.model).predict_tags(tokens) if args.model else RuleSdcExtractor().predict_one(tokens)
    sdcs = group_fields(spans_from_tags(tokens, tags))
    if args.json:
        print_json(
            {
                "tokens": tokens,
                "sdcs": [
                    {
                        f: None if s is None else {"start": s.start, "end": s.end, "text": s.text}
                        for f, s in sdc.fields().items()
                    }
                    for sdc in sdcs
                ],
            }
        )
    else:
        print(sdcs_table(sdcs))
    return 0


def sdcs_table(sdcs) -> str:
    """SDCs as a table a reader can scan: one row per SDC, one column per field (``-``: not in the direction,
    brackets: implied, not written).

    Examples
    --------
    >>> from routekit.segment.sdc import Sdc, Span
    >>> print(sdcs_table([Sdc(verb=Span(0, 1, "go"), spatial_relation=Span(1, 2, "down"),
    ...                       landmark=Span(2, 4, "the hall")), Sdc(verb=Span(None, None, "enter"))]))
    SDC  figure  verb     spatial relation  landmark
    1    -       go       down              the hall
    2    -       [enter]  -                 -
    """
    from .sdc import FIELDS

    if not sdcs:
        return "no SDCs found"
    head = ["SDC"] + [f.replace("_", " ") for f in FIELDS]

    def cell(span):
        return "-" if span is None else (f"[{span.text}]" if span.start is None else span.text)

    rows = [[str(k)] + [cell(getattr(sdc, f)) for f in FIELDS] for k, sdc in enumerate(sdcs, start=1)]
    widths = [max(len(r[c]) for r in [head, *rows]) for c in range(len(head))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in [head, *rows])


def register(sub) -> None:
    """Add the ``segment`` and ``sdc`` command groups."""
    sd = sub.add_parser("sdc", help="Spatial Description Clauses: train, score and extract")
    dsub = sd.add_subparsers(dest="sdc_command", metavar="SUBCOMMAND")
    dsub.required = True
    p = dsub.add_parser("train", help="train the SDC tagger on a Stata-style floor directory")
    add_path_argument(
        p,
        "--data",
        kind="dir",
        what="floor directory",
        required=True,
        help="floor directory (directions.csv, annotations/, map/)",
    )
    p.add_argument("--annotator", help="whose SDCs are gold (default stefie10, else the first human annotator)")
    add_path_argument(p, "-o", "--output", kind="out-file", required=True, help="model file to write")
    p.set_defaults(func=_cmd_sdc_train)
    p = dsub.add_parser("eval", help="SDC precision/recall/F1 with the peer and the inter-annotator ceiling")
    add_path_argument(p, "--data", kind="dir", what="floor directory", required=True, help="floor directory")
    add_path_argument(
        p,
        "--model",
        kind="file",
        what="model file",
        help="score this saved model (default: cross-validate by subject on this floor)",
    )
    p.add_argument("--annotator", help="gold annotator (default stefie10)")
    p.add_argument("--folds", type=int, default=5, help="folds over subjects (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed that deals subjects to folds (default 0)")
    add_jobs_options(p, help="folds run in parallel (default 1)")
    p.add_argument("--json", action="store_true", help="print the scores as JSON")
    add_quiet_option(p)
    p.set_defaults(func=_cmd_sdc_eval)
    p = dsub.add_parser("extract", help="the SDCs of a direction (rule extractor without --model)")
    add_path_argument(
        p,
        "--model",
        kind="file",
        what="model file",
        help="model file from 'sdc train' (default: the rule-only extractor)",
    )
    p.add_argument("--json", action="store_true", help="print tokens and SDC fields as JSON")
    p.add_argument("text", nargs="+", help="the direction")
    p.set_defaults(func=_cmd_sdc_extract)

    seg = sub.add_parser("segment", help="the front end: train, tag, cross-validate chunkers")
    ssub = seg.add_subparsers(dest="segment_command", metavar="SUBCOMMAND")
    ssub.required = True

    p = ssub.add_parser("train", help="train a CRF chunker on a corpus and save it")
    add_path_argument(p, "corpus", kind="file-or-dir", help="corpus directory, .jsonl or CoNLL file")
    add_path_argument(p, "-o", "--output", kind="out-file", required=True, help="model file to write")
    add_crf_options(p)
    add_quiet_option(p)
    p.set_defaults(func=_cmd_train)

    p = ssub.add_parser("tag", help="tag an instruction with a saved model: tokens with labels, then the chunks")
    add_path_argument(
        p, "--model", kind="file", what="model file", required=True, help="model file from 'segment train'"
    )
    p.add_argument("--json", action="store_true", help="print tokens, labels and chunks as JSON")
    p.add_argument("text", nargs="+", help="the instruction")
    p.set_defaults(func=_cmd_tag)

    p = ssub.add_parser("cv", help="k-fold cross-validation: exact and overlap match")
    add_path_argument(p, "corpus", kind="file-or-dir", help="corpus directory, .jsonl or CoNLL file")
    p.add_argument(
        "--front-end",
        choices=("crf", "baseline"),
        default="crf",
        help="crf: the CRF chunker (default); baseline: the paper's rule baseline (System 2)",
    )
    p.add_argument("--folds", type=int, default=6, help="number of folds (default 6, as the paper)")
    p.add_argument("--seed", type=int, default=0, help="shuffling seed (default 0)")
    p.add_argument(
        "--group-by", choices=("map", "subject"), help="keep each map's (or writer's) instructions in one fold"
    )
    add_jobs_options(p, help="folds run in parallel (default 1)")
    p.add_argument("--json", action="store_true", help="print the scores as JSON")
    add_crf_options(p)
    add_quiet_option(p)
    p.set_defaults(func=_cmd_cv)

    p = ssub.add_parser("tune", help="choose the CRF's settings by nested cross-validation and score the choice")
    add_path_argument(p, "corpus", kind="file-or-dir", help="corpus directory, .jsonl or CoNLL file")
    p.add_argument(
        "--grid",
        type=_grid_point,
        action="append",
        metavar="NAME=VALUE,...",
        help="one setting to choose from, e.g. c1=0.1,c2=0.1,max_iterations=200 (repeat the option; "
        "default: the three-point sweep of docs/front-end.md)",
    )
    p.add_argument("--folds", type=int, default=6, help="outer folds, the reported ones (default 6)")
    p.add_argument("--inner-folds", type=int, default=3, help="folds inside each outer training part (default 3)")
    p.add_argument(
        "--select-by",
        choices=("exact", "overlap"),
        default="exact",
        help="inner F1 that chooses the setting (default exact)",
    )
    p.add_argument("--seed", type=int, default=0, help="shuffling seed of outer and inner folds (default 0)")
    add_jobs_options(p, help="fits run in parallel (default 1)")
    p.add_argument("--json", action="store_true", help="print the scores and choices as JSON")
    add_crf_options(p)
    p.set_defaults(func=_cmd_tune)

    p = ssub.add_parser("conll", help="train on CoNLL-2000 train, score test (chunk F1)")
    add_path_argument(p, "train", kind="file", help="CoNLL-2000 train.txt (word POS chunk)")
    add_path_argument(p, "test", kind="file", nargs="?", help="CoNLL-2000 test.txt (leave out with --holdout)")
    p.add_argument(
        "--holdout",
        type=float,
        metavar="SHARE",
        help="score on the last SHARE (e.g. 0.1) of TRAIN's sentences, training on the rest; the test "
        "file is not read (for choosing a template or setting)",
    )
    add_path_argument(p, "--predictions", kind="out-file", help="write 'word POS gold predicted' lines for conlleval")
    p.add_argument("--limit", type=int, help="use only the first N training sentences (for quick runs)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    add_crf_options(p, c1=0.0, c2=1.0, max_iterations=None)
    p.set_defaults(func=_cmd_conll, template="conll")


if __name__ == "__main__":  # pragma: no cover
    run()
