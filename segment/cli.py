"""The ``routekit`` command line.

One parser, one sub-command group per package. Packages contribute their
commands through the ``routekit.commands`` entry-point group (see
``pyproject.toml``), each a ``register(subparsers)`` function, so this module
never imports ``backend`` or ``follow``.

Errors in the user's input (:class:`segment.errors.RoutekitError`) print one
line, ``routekit: error: FILE:LINE: problem``, and exit with status 1; usage
errors exit with 2; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib.metadata import entry_points

from .errors import RoutekitError

__all__ = ["main", "register", "print_json", "add_crf_options", "crf_params_from_args"]


def print_json(obj) -> None:
    """Print a result as JSON on stdout: sorted keys are not used, so fields keep the documented order."""
    print(json.dumps(obj, indent=2, ensure_ascii=False))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="routekit",
        description="Natural-language route directions to motion through a building.",
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks instead of one-line errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for ep in sorted(entry_points(group="routekit.commands"), key=lambda e: e.name):
        ep.load()(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except RoutekitError as exc:
        if args.debug:
            raise
        print(f"routekit: error: {exc.location_message()}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("routekit: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


def _template_arg(value: str):
    """A preset name, or a template file (CRF++ syntax, one line per feature)."""
    from pathlib import Path

    from .features import PRESETS

    if value in PRESETS:
        return value
    path = Path(value)
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{value!r} is neither a preset ({', '.join(PRESETS)}) nor a template file")
    return tuple(path.read_text(encoding="utf-8").splitlines())


def crf_params_from_args(args) -> dict:
    """The :class:`segment.crf.CrfChunker` parameters given by :func:`add_crf_options`'s flags."""
    return {"template": args.template, "algorithm": args.algorithm, "c1": args.c1, "c2": args.c2,
            "max_iterations": args.max_iterations or None}


def add_crf_options(p, *, c1: float = 0.1, c2: float = 0.1, max_iterations: int | None = 200) -> None:
    """Add the CRF's --template, --algorithm, --c1, --c2 and --max-iterations flags to a sub-command."""
    p.add_argument("--template", type=_template_arg, default="paper",
                   help="feature template: a preset (paper = the CRF paper's Table 2, default; rich; conll) or a file")
    p.add_argument("--algorithm", default="lbfgs", choices=("lbfgs", "l2sgd", "ap", "pa", "arow"),
                   help="CRFsuite training algorithm (default lbfgs)")
    p.add_argument("--c1", type=float, default=c1, help=f"L1 regularisation (lbfgs; default {c1:g})")
    p.add_argument("--c2", type=float, default=c2, help=f"L2 regularisation (lbfgs, l2sgd; default {c2:g})")
    p.add_argument("--max-iterations", type=int, default=max_iterations,
                   help=f"stop training after this many iterations (default {max_iterations or 'until convergence'};"
                        " 0 = until convergence)")


def _cmd_train(args) -> int:
    from .corpus import read_corpus
    from .crf import CrfChunker

    instructions = read_corpus(args.corpus)
    print(f"training on {len(instructions)} instructions from {args.corpus}", file=sys.stderr)
    model = CrfChunker(**crf_params_from_args(args), progress=True)
    model.fit([i.sequence() for i in instructions], [list(i.labels) for i in instructions])
    model.save(args.output)
    print(f"wrote {args.output} ({len(model.classes_)} labels)", file=sys.stderr)
    return 0


def _cmd_tag(args) -> int:
    from .crf import CrfChunker
    from .errors import CorpusError
    from .labels import chunks
    from .tokenize import tokenize

    text = " ".join(args.text)
    tokens = tokenize(text)
    if not tokens:
        raise CorpusError("empty instruction: nothing to tag")
    model = CrfChunker.load(args.model)
    tags = model.predict_one(tokens)
    found = [{"label": c.label, "start": c.start, "end": c.end, "text": " ".join(tokens[c.start:c.end])}
             for c in chunks(tags)]
    if args.json:
        print_json({"tokens": tokens, "labels": tags, "chunks": found})
    else:
        width = max(len(t) for t in tokens)
        for tok, tag in zip(tokens, tags):
            print(f"{tok:<{width}}  {tag}")
        print()
        for c in found:
            print(f"{c['label']}: {c['text']}")
    return 0


def _cmd_cv(args) -> int:
    from .corpus import read_corpus
    from .cross_validation import cross_validate

    instructions = read_corpus(args.corpus)
    print(f"{args.folds}-fold cross-validation of {args.front_end} on {len(instructions)} instructions",
          file=sys.stderr)
    params = crf_params_from_args(args) if args.front_end == "crf" else {}
    result = cross_validate(instructions, args.front_end, folds=args.folds, seed=args.seed,
                            group_by=args.group_by, jobs=args.jobs, **params)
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


def _cmd_conll(args) -> int:
    from .conll2000 import run_conll2000

    result = run_conll2000(args.train, args.test, predictions=args.predictions, template=args.template,
                           c1=args.c1, c2=args.c2, algorithm=args.algorithm, max_iterations=args.max_iterations or None,
                           limit=args.limit)
    if args.json:
        print_json(result)
    else:
        print(f"CoNLL-2000 test: precision {result['precision']:.2f}  recall {result['recall']:.2f}  "
              f"F1 {result['f1']:.2f}   (train {result['train_s']:.1f} s, tagging {result['tag_tokens_per_s']:,.0f} tokens/s)")
    return 0


def register(sub) -> None:
    """Add the ``segment`` command group: train, tag, cv, conll."""
    seg = sub.add_parser("segment", help="the front end: train, tag, cross-validate chunkers")
    ssub = seg.add_subparsers(dest="segment_command", metavar="SUBCOMMAND")
    ssub.required = True

    p = ssub.add_parser("train", help="train a CRF chunker on a corpus and save it")
    p.add_argument("corpus", help="corpus directory, .jsonl or CoNLL file")
    p.add_argument("-o", "--output", required=True, help="model file to write")
    add_crf_options(p)
    p.set_defaults(func=_cmd_train)

    p = ssub.add_parser("tag", help="tag an instruction with a saved model: tokens with labels, then the chunks")
    p.add_argument("--model", required=True, help="model file from 'segment train'")
    p.add_argument("--json", action="store_true", help="print tokens, labels and chunks as JSON")
    p.add_argument("text", nargs="+", help="the instruction")
    p.set_defaults(func=_cmd_tag)

    p = ssub.add_parser("cv", help="k-fold cross-validation: exact and overlap match")
    p.add_argument("corpus", help="corpus directory, .jsonl or CoNLL file")
    p.add_argument("--front-end", choices=("crf", "baseline"), default="crf")
    p.add_argument("--folds", type=int, default=6, help="number of folds (default 6, as the paper)")
    p.add_argument("--seed", type=int, default=0, help="shuffling seed (default 0)")
    p.add_argument("--group-by", choices=("map", "subject"), help="keep each map's (or writer's) instructions in one fold")
    p.add_argument("--jobs", type=int, default=1, help="folds run in parallel (default 1)")
    p.add_argument("--json", action="store_true", help="print the scores as JSON")
    add_crf_options(p)
    p.set_defaults(func=_cmd_cv)

    p = ssub.add_parser("conll", help="train on CoNLL-2000 train, score test (chunk F1)")
    p.add_argument("train", help="CoNLL-2000 train.txt (word POS chunk)")
    p.add_argument("test", help="CoNLL-2000 test.txt")
    p.add_argument("--predictions", help="write 'word POS gold predicted' lines for conlleval")
    p.add_argument("--limit", type=int, help="use only the first N training sentences (for quick runs)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    add_crf_options(p, c1=0.0, c2=1.0, max_iterations=None)
    p.set_defaults(func=_cmd_conll, template="conll")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
