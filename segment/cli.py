"""The segment layer's commands, ``routekit segment ...`` and ``routekit sdc ...``, and the CRF's options that
other layers' commands share (:func:`add_crf_options`, :func:`crf_params_from_args`).

:func:`register` adds them to the ``routekit`` parser of :mod:`routekit.segment.plumbing.cli` (through the
``routekit.commands`` entry point in ``pyproject.toml``), which runs them, checks their paths and shows their errors.
"""

from __future__ import annotations

import argparse
import sys

from .plumbing.cli import add_jobs_options, add_path_argument, add_quiet_option, print_json

__all__ = ["register", "add_crf_options", "crf_params_from_args", "sdcs_table"]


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
