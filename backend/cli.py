"""``routekit corpus ...``, ``routekit map ...`` and ``routekit demo``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from routekit.segment.cli import add_crf_options, crf_params_from_args
from routekit.segment.plumbing.cli import add_jobs_options, add_path_argument, add_quiet_option, print_json
from routekit.segment.plumbing.errors import CorpusError, MapError, UsageError

# Every command imports the modules it needs when it runs (numpy, networkx, scikit-learn, matplotlib): building
# the parser for ``routekit --help`` or for a path check must not.

__all__ = ["register", "default_corpus", "maps_dir_for"]


def default_corpus() -> Path:
    """The embedded office corpus, shipped as the ``routekit`` package's data (``annotations/office``).

    Read through :mod:`importlib.resources`, so it is found wherever routekit is installed and whatever the
    working directory.
    """
    from importlib.resources import files

    candidate = files("routekit") / "annotations" / "office"
    if not candidate.is_dir():
        raise CorpusError(
            f"the embedded office corpus is missing from the installed package (looked in {candidate}); "
            "reinstall routekit or pass a corpus path"
        )
    return Path(str(candidate))


def maps_dir_for(corpus, maps: str | None) -> Path:
    """``--maps`` if given, else ``maps/`` inside a corpus directory or beside a corpus file."""
    if maps:
        return Path(maps)
    corpus = Path(corpus)
    return corpus / "maps" if corpus.is_dir() else corpus.parent / "maps"


def _cmd_check(args) -> int:
    from routekit.segment.corpus import read_corpus

    from .gold_paths import check_instructions, maps_for

    corpus = args.corpus or default_corpus()
    instructions = read_corpus(corpus)
    maps = maps_for(instructions, maps_dir_for(corpus, args.maps))
    failures = check_instructions(instructions, maps)
    for f in failures:
        print(f, file=sys.stderr)
    n = len(instructions)
    summary = {"instructions": n, "failures": len(failures), "ok": n - len(failures)}
    if args.json:
        print_json({**summary, "messages": [str(f) for f in failures]})
    else:
        print(f"{n - len(failures)} of {n} instructions reach their goal" + ("" if failures else "; corpus OK"))
    return 1 if failures else 0


def _stats_table(stats: dict) -> str:
    from routekit.segment.corpus import PAPER_CORPUS, PAPER_TABLE3
    from routekit.segment.labels import ACTION_LABELS

    rows = [f"{'label':6} {'steps':>6} {'mean len':>9}   {'paper steps':>11} {'paper len':>9}"]
    for lab in ACTION_LABELS:
        n = stats["label_counts"].get(lab, 0)
        length = stats["label_mean_length"].get(lab, 0.0)
        pn, plen = PAPER_TABLE3[lab]
        rows.append(f"{lab:6} {n:6d} {length:9.1f}   {pn:11d} {plen:9.1f}")
    rows.append("")
    rows.append(f"instructions           {stats['instructions']:7d}   paper {PAPER_CORPUS['instructions']}")
    rows.append(f"maps                   {stats['maps']:7d}")
    rows.append(f"steps                  {stats['steps']:7d}   paper {sum(v[0] for v in PAPER_TABLE3.values())}")
    rows.append(
        f"steps per instruction  {stats['steps_per_instruction']:7.2f}   paper {PAPER_CORPUS['steps_per_instruction']}"
    )
    rows.append(
        f"cross-sentence steps   {stats['cross_sentence_steps']:7d}   paper {PAPER_CORPUS['cross_sentence_steps']}"
    )
    rows.append(f"distinct trigram ratio {stats['distinct_trigram_ratio']:7.3f}")
    return "\n".join(rows)


def _cmd_stats(args) -> int:
    from routekit.segment.corpus import corpus_stats, read_corpus

    stats = corpus_stats(read_corpus(args.corpus or default_corpus()))
    if args.json:
        keys = (
            "instructions",
            "maps",
            "steps",
            "steps_per_instruction",
            "label_counts",
            "cross_sentence_steps",
            "distinct_trigram_ratio",
            "tokens",
            "label_mean_length",
        )
        print_json({k: stats[k] for k in keys})
    else:
        print(_stats_table(stats))
    return 0


def _cmd_convert(args) -> int:
    from routekit.segment.corpus import read_corpus, write_conll, write_jsonl

    instructions = read_corpus(args.input)
    out = Path(args.output)
    if out.suffix.lower() == ".jsonl":
        write_jsonl(instructions, out)
    elif out.suffix.lower() in (".conll", ".txt", ".tsv", ".bio"):
        write_conll(instructions, out)
    else:
        raise CorpusError("output must end in .jsonl or .conll", path=out)
    print(f"wrote {len(instructions)} instructions to {out}", file=sys.stderr)
    return 0


def _find(instructions, ident: str):
    for inst in instructions:
        if inst.id == ident:
            return inst
    raise CorpusError(f"no instruction with id {ident!r}")


def _cmd_show_stata(args) -> int:
    import networkx as nx
    import numpy as np

    from .stata.floor_map import load_stata_map
    from .stata.map_figure import draw_stata_map
    from .stata.places import place_graph

    if args.map or args.instruction or args.corpus:
        raise UsageError("--stata draws a floor directory: give no map file, --corpus or --instruction with it")
    floor = load_stata_map(args.stata, use_cache=not args.no_cache)
    places = place_graph(floor)
    draw_stata_map(floor, args.output, places=places)
    g = floor.roadmap.graph
    xy = [(d["x"], d["y"]) for _, d in g.nodes(data=True)]
    off = {
        name: round(min(floor.distance_to_region(name, x, y) for x, y in xy), 2)
        for name in floor.regions
        if not floor.region_nodes(name)
    }
    from collections import Counter

    seen = [len(floor.seen_from(n)) for n in g]
    summary = {
        "floor": floor.roadmap.name,
        "nodes": g.number_of_nodes(),
        "edges": g.number_of_edges(),
        "node_kinds": dict(sorted(Counter(k for _, k in g.nodes(data="kind")).items())),
        "components": nx.number_connected_components(g),
        "edge_length_m": round(sum(d for *_, d in g.edges(data="length")), 1),
        "objects": len(floor.objects),
        "regions": len(floor.regions),
        "objects_visible_per_node": {
            "mean": round(float(np.mean(seen)), 2) if seen else 0.0,
            "max": max(seen, default=0),
        },
        "regions_off_roadmap_m": off,
        "places": places.counts(),
        "routes": len(floor.routes),
        "build_seconds": round(floor.info["build_seconds"], 3),
        "cached": floor.info["cached"],
        "output": str(args.output),
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"{summary['floor']}: roadmap of {summary['nodes']} nodes and {summary['edges']} edges "
            f"({summary['components']} component(s)), {summary['objects']} objects, {summary['regions']} regions, "
            f"{summary['places']['places']} places, {summary['routes']} routes; built in {summary['build_seconds']} s"
            f"{' (read from the cache)' if summary['cached'] else ''}"
        )
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _picture_of(inst, floor, moves) -> dict:
    """:func:`draw_map` arguments for one instruction's gold path: its start, steps, goal, and its text as caption."""
    from .gold_paths import start_pose

    return {
        "moves": moves,
        "start": start_pose(inst),
        "goal": inst.goal,
        "title": f"{floor.name}: instruction {inst.id}",
        "caption": inst.text,
    }


def _cmd_show(args) -> int:
    if args.stata:
        return _cmd_show_stata(args)
    if not args.map:
        raise UsageError("map show needs a map .json file or --stata DIR")
    from routekit.segment.corpus import read_corpus

    from .gold_paths import follow_gold
    from .maps import load_floor

    floor = load_floor(args.map)  # a bad map is reported before matplotlib is imported
    from .draw import draw_map

    kwargs = {"place_ids": args.ids}
    if args.instruction:
        if not args.corpus:
            raise CorpusError("--instruction needs --corpus")
        inst = _find(read_corpus(args.corpus), args.instruction)
        if inst.map != floor.name:
            raise CorpusError(f"instruction {inst.id} is on map {inst.map!r}, not {floor.name!r}")
        moves, failure = follow_gold(inst, floor)
        kwargs.update(_picture_of(inst, floor, moves))
        if failure is not None:
            print(f"warning: {failure}", file=sys.stderr)
    draw_map(floor, args.output, **kwargs)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


def _cmd_moves(args) -> int:
    from routekit.segment.labels import ACTION_LABELS

    from .actions import execute
    from .maps import Pose, load_floor

    floor = load_floor(args.map)
    try:
        pose = Pose.parse(args.pose)
    except ValueError as exc:
        raise MapError(str(exc)) from None
    if pose.place not in floor.graph:
        raise MapError(f"no place {pose.place!r}", path=args.map)
    floor.check_heading(pose)
    rows = []
    for label in ACTION_LABELS:
        move = execute(label, pose, floor)
        end = None if move is None else move.end
        rows.append(
            {
                "label": label,
                "end": None if end is None else str(end),
                "office": None if end is None else floor.office_of(end.place),
            }
        )
    if args.json:
        print_json({"pose": str(pose), "moves": rows})
    else:
        print(_moves_table(pose, rows))
    return 0


def _moves_table(pose, rows) -> str:
    """``map moves`` as a table: a title line, a header, one row per label (``-``: the label cannot be done)."""
    table = [("label", "ends at", "office")] + [(r["label"], r["end"] or "-", r["office"] or "-") for r in rows]
    w = [max(len(r[c]) for r in table) for c in range(3)]
    lines = [f"moves from {pose}"] + ["  ".join(v.ljust(x) for v, x in zip(r, w)).rstrip() for r in table]
    return "\n".join(lines)


def _cmd_compare(args) -> int:
    from routekit.segment.corpus import read_corpus

    from .gold_paths import maps_for

    instructions = read_corpus(args.corpus)
    maps = maps_for(instructions, maps_dir_for(args.corpus, args.maps))  # bad inputs: reported before sklearn
    from .comparison import compare_front_ends, format_table4

    print(
        f"comparing front ends by {args.folds}-fold cross-validation on {len(instructions)} instructions",
        file=sys.stderr,
    )
    result = compare_front_ends(
        instructions,
        maps,
        folds=args.folds,
        seed=args.seed,
        jobs=args.jobs,
        progress=not args.quiet,
        predictions=bool(args.predictions),
        **crf_params_from_args(args),
    )
    if args.predictions:
        import json

        from routekit.segment.plumbing.atomic_write import atomic_write_text

        records = result.pop("predictions")
        atomic_write_text(args.predictions, "".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
        print(f"wrote {args.predictions} ({len(records)} front end x instruction)", file=sys.stderr)
    if args.json:
        print_json(result)
    else:
        print(format_table4(result))
    return 0


def _cmd_sail_labels(args) -> int:
    from .sail import label_report
    from .sail_perception import grounded_label_report

    report = label_report(args.data)
    report["grounded"] = grounded_label_report(args.data)
    if args.json:
        print_json(report)
    else:
        print(f"inventory ({report['inventory_size']} labels): {' '.join(report['inventory'])}")
        for task in ("single", "paragraph"):
            r = report[task]
            print(
                f"{task}: {r['examples']} examples, labels reproduce {r['reproduced']} paths "
                f"({100 * r['reproduced_share']:.2f} %); {r['without_motion']} without motion; "
                f"non-primitive steps in {', '.join(r['non_primitive_steps']) or 'none'}"
            )
            print("  " + ", ".join(f"{k} {v}" for k, v in r["label_counts"].items()))
            g = report["grounded"][task]
            print(
                f"  grounded readings: {g['with_a_grounded_reading']} of {g['labels']} labels "
                f"({100 * g['with_a_grounded_reading_share']:.2f} %), {g['ambiguity_readings_per_explained_label']}"
                f" readings per explained label; every label grounded in {g['examples_every_label_grounded']}"
                " examples"
            )
    return 0


def _cmd_sail_eval(args) -> int:
    import json

    from routekit.segment.plumbing.atomic_write import atomic_output

    from .sail import load_sail_maps

    load_sail_maps(args.data)  # a bad data directory is reported before scikit-learn and spaCy are imported
    from .sail_eval import evaluate_sail
    from .sail_lexicon import LEXICON_RULES
    from .sail_tables import format_sail_table, sail_markdown

    if args.lexicon is not None and args.lexicon not in LEXICON_RULES:
        raise UsageError(f"--lexicon {args.lexicon!r}: expected one of {', '.join(LEXICON_RULES)}")
    result = evaluate_sail(
        args.data,
        args.task,
        criterion=args.criterion,
        segmentation=args.segmentation,
        start_heading=args.start_heading,
        actions=args.actions,
        lexicon=args.lexicon,
        design=args.design,
        seed=args.seed,
        jobs=args.jobs,
        progress=not args.quiet,
        **crf_params_from_args(args),
    )
    parts = [result["single"], result["paragraph"]] if result["task"] == "both" else [result]
    failures = [part.pop("failures") for part in parts]
    predictions = [part.pop("predictions") for part in parts]
    if args.failures:
        with atomic_output(args.failures) as fh:
            for part, fails in zip(parts, failures):
                for row in fails.get("crf+grounded", fails["crf+constrained"]):
                    fh.write(json.dumps(row | {"task": part["task"]}, ensure_ascii=False) + "\n")
    if args.predictions:
        with atomic_output(args.predictions) as fh:
            for records in predictions:
                for r in records:
                    fh.write(json.dumps(r, ensure_ascii=False) + "\n")
    if args.markdown:
        print("\n\n".join(sail_markdown(part) for part in parts))
        return 0
    for part in parts:
        part.pop("rows_by_criterion")
    if args.json:
        print_json(result)
    else:
        print("\n\n".join(format_sail_table(part) for part in parts))
    return 0


DEMO_STAGES = (
    "corpus check: every instruction's gold labels executed on its floor",
    "corpus statistics next to the CRF paper's Table 3",
    "picture of one instruction's gold path",
    "front ends compared by 6-fold cross-validation, 2 jobs (the CRF paper's Table 4)",
)
"""backend's stages of ``routekit demo``; the parts in the ``routekit.demo`` entry-point group add theirs (each
part's ``stages`` attribute)."""


def _demo_parts() -> list:
    """The later packages' demo parts (``routekit.demo`` entry points, e.g. follow's policy run), in name order."""
    from importlib.metadata import entry_points

    return [ep.load() for ep in sorted(entry_points(group="routekit.demo"), key=lambda e: e.name)]


class _DemoProgress:
    """One line on stderr as each stage of the demo starts: ``[k/N] stage (t s)``, t the seconds since the start."""

    def __init__(self, stages, *, quiet: bool):
        import time

        self.stages, self.quiet, self.k = list(stages), quiet, 0
        self._clock = time.perf_counter
        self.started = self._clock()

    def __call__(self, stage: str) -> None:
        self.k += 1
        if not self.quiet:
            print(
                f"routekit demo [{self.k}/{len(self.stages)}] {stage} ({self._clock() - self.started:.1f} s)",
                file=sys.stderr,
                flush=True,
            )

    def done(self) -> None:
        if not self.quiet:
            print(f"routekit demo: done in {self._clock() - self.started:.1f} s", file=sys.stderr, flush=True)


def _cmd_demo(args) -> int:
    parts = _demo_parts()
    stage = _DemoProgress([*DEMO_STAGES, *(s for part in parts for s in getattr(part, "stages", ()))], quiet=args.quiet)
    stage(DEMO_STAGES[0])
    from routekit.segment.corpus import corpus_stats, read_corpus

    from .gold_paths import check_instructions, follow_gold, maps_for

    corpus = Path(args.corpus) if args.corpus else default_corpus()
    out = Path(args.output)
    instructions = read_corpus(corpus)
    maps = maps_for(instructions, maps_dir_for(corpus, args.maps))
    failures = check_instructions(instructions, maps)
    print(f"== corpus check: {corpus}")
    print(f"{len(instructions) - len(failures)} of {len(instructions)} instructions reach their goal")
    for f in failures:
        print(f"  {f}")
    stage(DEMO_STAGES[1])
    print("\n== corpus statistics (next to the CRF paper's Table 3)")
    print(_stats_table(corpus_stats(instructions)), flush=True)
    stage(DEMO_STAGES[2])
    from .draw import draw_map

    inst = next((i for i in instructions if len(set(i.labels)) > 4), instructions[0])
    floor = maps[inst.map]
    moves, _ = follow_gold(inst, floor)
    picture = out / f"{floor.name}-{inst.id}.png"
    draw_map(floor, picture, **_picture_of(inst, floor, moves))
    print(f"\n== picture: {picture}  ({inst.id}: {inst.text})")
    stage(DEMO_STAGES[3])
    from .comparison import compare_front_ends, format_table4

    print("\n== front ends compared (the CRF paper's Table 4): 6-fold cross-validation, 2 jobs", flush=True)
    print(
        format_table4(compare_front_ends(instructions, maps, folds=6, seed=0, jobs=2, progress=not args.quiet)),
        flush=True,
    )
    for part in parts:
        part(corpus=corpus, output=out, stage=stage, quiet=args.quiet)
    stage.done()
    return 1 if failures else 0


def _demo_description() -> str:
    import textwrap

    stages = [*DEMO_STAGES, *(s for part in _demo_parts() for s in getattr(part, "stages", ()))]
    lines = [
        "The main job on the embedded office corpus (or --corpus), stage by stage; each stage announces itself "
        "with one line on stderr, tables go to stdout and pictures to --output. About a minute on 2 cores.",
        "",
        "stages:",
    ]
    for k, text in enumerate(stages, start=1):
        lines += textwrap.wrap(text, width=76, initial_indent=f"  {k}. ", subsequent_indent="     ")
    return "\n".join(textwrap.wrap(lines[0], width=79) + lines[1:])


def register(sub) -> None:
    """Add the ``corpus``, ``map`` and ``demo`` command groups."""
    corpus = sub.add_parser("corpus", help="check, describe and convert annotated corpora")
    csub = corpus.add_subparsers(dest="corpus_command", metavar="SUBCOMMAND")
    csub.required = True

    p = csub.add_parser("check", help="execute every gold label sequence and check it reaches the goal")
    add_path_argument(
        p,
        "corpus",
        kind="file-or-dir",
        nargs="?",
        help="corpus directory or .jsonl file (default: the embedded office corpus)",
    )
    add_path_argument(
        p, "--maps", kind="dir", what="maps folder", help="maps folder (default: maps/ in or beside the corpus)"
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_check)

    p = csub.add_parser("stats", help="corpus statistics (the CRF paper's Section 5 and Table 3)")
    add_path_argument(
        p,
        "corpus",
        kind="file-or-dir",
        nargs="?",
        help="corpus directory, .jsonl or CoNLL file (default: the embedded office corpus)",
    )
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(func=_cmd_stats)

    p = csub.add_parser("convert", help="convert between JSONL (also bracketed markup) and CoNLL")
    add_path_argument(p, "input", kind="file-or-dir", help="corpus directory, .jsonl or CoNLL file")
    add_path_argument(p, "-o", "--output", kind="out-file", required=True, help="output .jsonl or .conll")
    p.set_defaults(func=_cmd_convert)

    mp = sub.add_parser("map", help="draw maps and inspect actions on them")
    msub = mp.add_subparsers(dest="map_command", metavar="SUBCOMMAND")
    msub.required = True
    p = msub.add_parser("show", help="draw a floor, optionally with an instruction's gold path, or a Stata floor")
    add_path_argument(p, "map", kind="file", what="map file", nargs="?", help="map .json file")
    add_path_argument(
        p,
        "--stata",
        kind="dir",
        what="floor directory",
        metavar="DIR",
        help="draw a Stata-style floor directory instead: occupancy grid, roadmap, place graph, objects, "
        "regions (the roadmap is built once and cached)",
    )
    p.add_argument(
        "--no-cache", action="store_true", help="with --stata: rebuild the roadmap, do not read or write the cache"
    )
    p.add_argument(
        "--json", action="store_true", help="with --stata: print the roadmap's and the place graph's figures as JSON"
    )
    add_path_argument(p, "--corpus", kind="file-or-dir", help="corpus holding --instruction")
    p.add_argument("--instruction", help="id of the instruction whose gold path to draw")
    p.add_argument("--ids", action="store_true", help="label hallway places with their ids")
    add_path_argument(p, "-o", "--output", kind="out-file", required=True, help="output picture (.png, .svg, .pdf)")
    p.set_defaults(func=_cmd_show)
    p = msub.add_parser("moves", help="what each of the 15 labels does from a pose")
    add_path_argument(p, "map", kind="file", what="map file", help="map .json file")
    p.add_argument("--pose", required=True, help="PLACE@HEADING, heading in degrees counter-clockwise from +x")
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.set_defaults(func=_cmd_moves)

    p = sub.add_parser(
        "compare", help="cross-validate every front end on the same folds: exact, overlap, follow-through"
    )
    add_path_argument(p, "corpus", kind="file-or-dir", help="corpus directory or .jsonl file (with maps)")
    add_path_argument(
        p, "--maps", kind="dir", what="maps folder", help="maps folder (default: maps/ in or beside the corpus)"
    )
    p.add_argument("--folds", type=int, default=6, help="number of folds (default 6, as the paper)")
    p.add_argument("--seed", type=int, default=0, help="shuffling seed (default 0)")
    add_jobs_options(p, help="folds run in parallel (default 1)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    add_path_argument(
        p,
        "--predictions",
        kind="out-file",
        metavar="FILE",
        help="write each front end's end place and goal office for every instruction (JSON lines), for "
        "tests/rescore.py",
    )
    add_crf_options(p, tag_scheme=False)
    add_quiet_option(p)
    p.set_defaults(func=_cmd_compare)

    sp = sub.add_parser("sail", help="SAIL (MacMahon et al. 2006): label inventory and leave-one-map-out evaluation")
    ssub = sp.add_subparsers(dest="sail_command", metavar="SUBCOMMAND")
    ssub.required = True
    p = ssub.add_parser("labels", help="the action-label inventory derived from SAIL's paths")
    add_path_argument(
        p,
        "--data",
        kind="dir",
        what="SAIL data directory",
        required=True,
        help="SAIL data directory (maps/, SingleSentence.xml, Paragraph.xml)",
    )
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.set_defaults(func=_cmd_sail_labels)
    p = ssub.add_parser("eval", help="leave-one-map-out accuracy of each front end")
    add_path_argument(p, "--data", kind="dir", what="SAIL data directory", required=True, help="SAIL data directory")
    p.add_argument(
        "--task",
        choices=("single", "paragraph", "both"),
        default="single",
        help="single: one sentence per example (default); paragraph: whole paragraphs, sentence by "
        "sentence; both: each fold trained once and tested on both",
    )
    p.add_argument(
        "--criterion",
        choices=("pose", "place"),
        help="success: final place and heading (pose; default for --task single) or final place only "
        "(place; default for --task paragraph), as the published systems score them",
    )
    p.add_argument(
        "--segmentation",
        choices=("data", "spacy"),
        default="data",
        help="sentences an item is executed on: the data's own (paragraph P = examples P-1, P-2, ...; "
        "default) or spaCy's split of its text",
    )
    p.add_argument(
        "--start-heading",
        choices=("unknown", "given"),
        default="unknown",
        help="where the first heading is -1: try all four (unknown, default) or take the first heading "
        "the path records (given: tells the system which way the follower faced)",
    )
    p.add_argument(
        "--actions",
        choices=("grounded", "counts"),
        default="grounded",
        help="grounded (default): add the crf+grounded row, the exact decoder's legal labellings re-ranked "
        "by grounding scores; counts: the count labels' rows only",
    )
    p.add_argument(
        "--design",
        choices=("inner", "fixed"),
        default="inner",
        help="the grounded row's lexicon rule and thresholds, feature groups and perceptron passes: chosen "
        "inside each fold on its training maps, leaving one training map out (inner, default; the "
        "JSON's inner_selection), or the first candidate of each (fixed)",
    )
    p.add_argument(
        "--lexicon",
        metavar="{names+content,content,names,learned}",
        help="with --design fixed: the grounded row's landmark lexicon, learned from the training maps: "
        "names+content (default: landmark names and their forms, plus content words by lift), "
        "content or names alone, or learned (the earlier rule: every word by lift)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="the order in which the grounded row's averaged perceptron visits its training sentences, "
        "and in which each item's unknown start headings are tried (default 0)",
    )
    add_jobs_options(p, help="test maps run in parallel (default 1)")
    add_path_argument(
        p,
        "--failures",
        kind="out-file",
        help="write the failures of crf+grounded (with --actions counts: of the exact decoder, "
        "crf+constrained) as JSON lines (for error analysis)",
    )
    add_path_argument(
        p,
        "--predictions",
        kind="out-file",
        help="write every row's prediction for every item as JSON lines (front_end, task, map, id, "
        "start_heading chosen, end, labels, goal, ok under each criterion); written atomically",
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print the result as JSON")
    out.add_argument("--markdown", action="store_true", help="print a markdown table with the published numbers")
    add_crf_options(p, tag_scheme=False)
    add_quiet_option(p)
    p.set_defaults(func=_cmd_sail_eval)

    p = sub.add_parser(
        "demo",
        help="start here: the office corpus checked and described, one path drawn, the front "
        "ends compared, a DAgger policy trained and followed (about a minute)",
        description=_demo_description(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_path_argument(
        p,
        "--corpus",
        kind="dir",
        what="corpus directory",
        help="corpus directory (default: the embedded office corpus, annotations/office)",
    )
    add_path_argument(p, "--maps", kind="dir", what="maps folder", help="maps folder (default: maps/ in the corpus)")
    add_path_argument(
        p,
        "-o",
        "--output",
        kind="out-dir",
        default="routekit-demo",
        help="folder for the pictures (default: routekit-demo)",
    )
    add_quiet_option(p)
    p.set_defaults(func=_cmd_demo)
