"""Every saved result of routekit, the command that makes it, and the docs tables it feeds: the one entry point.

    python tests/benchmarks/results.py --list          # the registry: name, file, command (or why there is none)
    python tests/benchmarks/results.py --run NAME      # regenerate one result through save_result.py (provenance)
    python tests/benchmarks/results.py --render        # rewrite every docs table between the results markers
    python tests/benchmarks/results.py --check         # exit 1, naming file, line and number, on any difference

:data:`REGISTRY` maps a name to the command that writes ``notebooks/policy_results/NAME.json`` and the tables
(``<!-- results:TABLE -->`` ... ``<!-- /results -->`` in docs/) rendered from it; a result whose command is
unknown or obsolete says why instead. The tables are rendered by the topic modules (``stata_policy_tables.py``,
``stata_decoder_tables.py``), which stay as libraries; this script is the one that renders and checks.

``--check`` reads files only (it reruns no experiment):

1. every marked table of docs/*.md and README.md, rendered again in memory, equals the page's
   (``FILE:LINE: table NAME: 52 where the saved JSON gives 18``);
2. a saved result with its predictions beside it equals their rescoring, where a rescorer exists (the decoder
   rows: ``stata_decoder_tables.rescore``; the policy rows: ``tests/rescore.py`` when it is there);
3. every figure of docs/*.md and README.md outside the markers -- a number with a decimal point, a percent
   sign or a unit of time or memory, in prose or a table, not in code, not a name (Algorithm 4.1) or a target
   (``<= 250 ms``) -- has a saved source: it is, as printed (rounded to its shown decimals), one of the values of
   the saved results its page names, renders or declares (:func:`page_sources`), or that value as a percentage;
   a figure printed in ms, s, minutes, MB or GB only matches a saved time or memory (:func:`unit_values`) in that
   unit; else it is listed in :data:`ALLOWED` with the reason (a published paper's figure, a constant of the
   method, history). ``FILE:LINE: 14.95 minutes has no saved source``;
4. every registered result carries the full provenance block, made on a clean checkout
   (:func:`missing_provenance`).

It also fails when a saved file is in no registry entry, and when a file saved with its argv (``save_result.py``
since issue 36) was made by another command than its entry's. ``tests/test_results_registry.py`` runs ``--check``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
RESULTS = ROOT / "notebooks" / "policy_results"
DATA = "../shared/data"


def _module(name: str, path: Path):
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def policy_tables():
    return _module("stata_policy_tables", HERE / "stata_policy_tables.py")


def decoder_tables():
    return _module("stata_decoder_tables", HERE / "stata_decoder_tables.py")


@dataclass(frozen=True)
class Result:
    """A saved result: the command that writes it (``None``: see ``why``) and the docs tables it feeds."""

    command: tuple[str, ...] | None
    tables: tuple[str, ...] = ()
    why: str = ""
    reads: tuple[str, ...] = ()
    """Data the command reads besides its ``--data`` directories (hashed into the provenance block)."""
    commit: str | None = None
    """The commit whose code the command runs (a record of the code before a change); ``None``: this checkout's."""
    script_from: str | None = None
    """With ``commit``: the commit whose version of the command's benchmark script runs on that code (a script
    written after the code it measures, or a driver); ``save_result.py --script-from``."""

    def output(self, name: str) -> Path:
        return RESULTS / f"{name}.json"


def _eval(*args: str, env: str = "stata", data: str | None = "stata8") -> tuple[str, ...]:
    base = ("routekit", "policy", "eval", "--env", env)
    return base + (("--data", f"{DATA}/{data}") if data else ()) + args


def _pred(name: str) -> tuple[str, ...]:
    return ("--predictions", f"notebooks/policy_results/{name}.predictions.jsonl")


def _office(verb: str, *args: str) -> tuple[str, ...]:
    """``routekit segment VERB`` on the office corpus, its 6 reported folds, 2 jobs, JSON."""
    return ("routekit", "segment", verb, "annotations/office", "--folds", "6", *args, "--jobs", "2", "--json")


DESIGN_33 = [
    {"learner": "perceptron", "rate": 0.05, "epochs": 0, "lexicon": False},
    {"learner": "perceptron", "rate": 0.05, "epochs": 0, "normalise": "factor", "lexicon": False},
    {"learner": "perceptron", "rate": 0.05, "epochs": 0, "normalise": "factor"},
    {"learner": "perceptron", "rate": 0.05, "epochs": 0, "normalise": "sdc"},
    {"learner": "perceptron", "rate": 0.05, "epochs": 0},
    {"learner": "perceptron", "rate": 0.05, "epochs": 3, "lexicon": False},
    {"learner": "perceptron", "rate": 0.05, "epochs": 3},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 1.0, "learn": "all"},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 1.0, "lexicon": False, "learn_rows": "base"},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 1.0, "lexicon": False},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 1.0},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 3.0, "lexicon": False, "learn": "all"},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 3.0},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 30.0, "lexicon": False},
    {"learner": "marginal", "epochs": 2, "rate": 0.1, "l2": 30.0},
    {"learner": "marginal", "epochs": 2, "rate": 0.3, "l2": 1.0},
]
"""The decoder parameters of issue 33's design runs (docs/stata-decoder.md, "What was tried"), one row each."""


REGISTRY: dict[str, Result] = {
    "stata": Result(_eval("--json", "--jobs", "2", *_pred("stata")), ("stata", "stata_seeds", "stata_headline")),
    "stata_seed1": Result(
        _eval("--configs", "complete,supervised", "--seed", "1", "--json", "--jobs", "2", *_pred("stata_seed1")),
        ("stata_seeds",),
    ),
    "stata_seed2": Result(
        _eval("--configs", "complete,supervised", "--seed", "2", "--json", "--jobs", "2", *_pred("stata_seed2")),
        ("stata_seeds",),
    ),
    "stata_loro_dagger": Result(
        _eval(
            "--protocol",
            "leave-one-route-out",
            "--configs",
            "complete,supervised,random-destination",
            "--json",
            "--jobs",
            "2",
            *_pred("stata_loro_dagger"),
        ),
        ("stata_loro_dagger", "stata_headline", "stata_targets_34"),
    ),
    "stata_unseen_dagger": Result(
        _eval(
            "--protocol",
            "unseen-regions",
            "--configs",
            "complete,random-destination",
            "--json",
            "--jobs",
            "2",
            *_pred("stata_unseen_dagger"),
        ),
        ("stata_unseen_dagger", "stata_targets_34"),
    ),
    "stata_fig5": Result(
        _eval("--configs", "random-destination", "--splits", "150", "--split-rounds", "3", "--json", "--jobs", "2"),
        ("stata_fig5", "stata_targets_34"),
    ),
    "stata_decoder_loro": Result(
        _eval(
            "--protocol",
            "leave-one-route-out",
            "--configs",
            "global-decoder,random-destination",
            "--json",
            "--jobs",
            "2",
            *_pred("stata_decoder_loro"),
        ),
        ("stata_decoder_loro", "stata_headline"),
    ),
    "stata_decoder_unseen": Result(
        _eval(
            "--protocol",
            "unseen-regions",
            "--configs",
            "global-decoder,random-destination",
            "--json",
            "--jobs",
            "2",
            *_pred("stata_decoder_unseen"),
        ),
        ("stata_decoder_unseen",),
    ),
    "stata_policy_diagnosis_before": Result(
        ("python", "tests/benchmarks/stata_policy_diagnosis.py", "--data", f"{DATA}/stata8", "--rounds", "5", "--json"),
        ("stata_policy_diagnosis",),
        why="the diagnosis on the code before issue 34's changes (on today's code the same command is another "
        "experiment)",
        commit="d7eab3c8aa6adc711dbf4edc3eb21e826d70dfa6",
    ),
    "stata_policy_diagnosis_after": Result(
        (
            "python",
            "tests/benchmarks/stata_policy_diagnosis.py",
            "--data",
            f"{DATA}/stata8",
            "--rounds",
            "5",
            "--expert",
            "goal",
            "--trainer",
            '{"learner": "softmax", "max_sdc_steps": 20}',
            "--json",
        ),
        ("stata_policy_diagnosis", "stata_targets_34"),
    ),
    "stata_policy_speed": Result(
        ("python", "tests/benchmarks/stata_policy_speed.py", "--data", f"{DATA}/stata8", "--rounds", "5", "--json"),
        ("stata_policy_speed", "stata_targets_34"),
    ),
    "office_before34": Result(
        _eval("--rounds", "10", "--configs", "complete", "--jobs", "2", "--json", env="office", data=None),
        ("office_sail_issue34",),
        why="the office run on the code before issue 34 closed its leaks (commit d7eab3c wrote no predictions)",
        reads=("annotations/office",),
        commit="d7eab3c8aa6adc711dbf4edc3eb21e826d70dfa6",
    ),
    "sail_before34": Result(
        _eval(
            "--task", "both", "--rounds", "5", "--configs", "complete", "--jobs", "2", "--json", env="sail", data="sail"
        ),
        ("office_sail_issue34",),
        why="the sail run on the code before issue 34 closed its leaks (commit d7eab3c wrote no predictions)",
        reads=(f"{DATA}/stata8",),
        commit="d7eab3c8aa6adc711dbf4edc3eb21e826d70dfa6",
    ),
    "office": Result(
        _eval("--rounds", "10", "--jobs", "2", "--json", *_pred("office"), env="office", data=None),
        ("office_table1", "office_sail_issue34"),
        reads=("annotations/office",),
        why="every office row: docs/following.md's Table I, the README's office row, notebooks/policy.ipynb",
    ),
    "sail": Result(
        _eval("--task", "both", "--rounds", "5", "--jobs", "2", "--json", *_pred("sail"), env="sail", data="sail"),
        ("sail_table1_single", "sail_table1_paragraph", "office_sail_issue34"),
        why="every SAIL policy row, both tasks (docs/following.md's SAIL table, notebooks/policy.ipynb)",
        reads=(f"{DATA}/stata8",),
    ),
    "compare_office": Result(
        (
            "routekit",
            "compare",
            "annotations/office",
            "--folds",
            "6",
            "--jobs",
            "2",
            "--json",
            *_pred("compare_office"),
        ),
        why="Table 4 on the office corpus: docs/decoding.md, the chunking columns of docs/front-end.md, the README's "
        "office rows",
        reads=("annotations/office",),
    ),
    "front_end_by_map": Result(
        _office("cv", "--group-by", "map"),
        why="docs/front-end.md: the CRF trained on two floors, tested on the third",
        reads=("annotations/office",),
    ),
    "front_end_by_subject": Result(
        _office("cv", "--group-by", "subject"),
        why="docs/front-end.md: no writer in both training and test folds",
        reads=("annotations/office",),
    ),
    "sdc_floor8": Result(
        ("routekit", "sdc", "eval", "--data", f"{DATA}/stata8", "--jobs", "2", "--json"),
        why="docs/sdc.md's tagger table and the README's SDC row",
    ),
    "conll_test": Result(
        (
            "routekit",
            "segment",
            "conll",
            f"{DATA}/conll2000/train.txt",
            f"{DATA}/conll2000/test.txt",
            "--template",
            "conll-rich",
            "--tag-scheme",
            "bioes",
            "--c2",
            "0.1",
            "--json",
        ),
        why="docs/front-end.md's CoNLL-2000 test-set figure (the setting chosen on train.txt) and the README's row",
        reads=(f"{DATA}/conll2000",),
    ),
    "sail_eval_unknown": Result(
        (
            "routekit",
            "sail",
            "eval",
            "--data",
            f"{DATA}/sail",
            "--task",
            "both",
            "--start-heading",
            "unknown",
            "--seed",
            "0",
            "--jobs",
            "2",
            "--json",
            *_pred("sail_eval_unknown"),
        ),
        why="docs/sail.md's tables (checked cell by cell by tests/test_sail_docs.py)",
    ),
    "sail_eval_given": Result(
        (
            "routekit",
            "sail",
            "eval",
            "--data",
            f"{DATA}/sail",
            "--task",
            "both",
            "--start-heading",
            "given",
            "--seed",
            "0",
            "--jobs",
            "2",
            "--json",
            *_pred("sail_eval_given"),
        ),
        why="docs/sail.md's tables (checked cell by cell by tests/test_sail_docs.py)",
    ),
    "sail_eval_seeds": Result(
        ("python", "tests/benchmarks/sail_eval_seeds.py", "--data", f"{DATA}/sail", "--jobs", "2", "--json"),
        why="docs/sail.md's seed table; the saved file is ten `routekit sail eval` runs merged by hand before this "
        "script (times from /usr/bin/time): --run makes it again as one command",
    ),
    "sail_labels": Result(
        ("routekit", "sail", "labels", "--data", f"{DATA}/sail", "--json"),
        why="docs/sail.md's count-label and grounded-reading statistics of the corpus",
    ),
    "stata8_map": Result(
        ("routekit", "map", "show", "--stata", f"{DATA}/stata8", "--json", "-o", "out/stata8-floor.png"),
        why="docs/sdc.md's statistics of floor 8's roadmap and objects (the picture goes to out/, not committed)",
        reads=(f"{DATA}/stata8",),
    ),
    "crf_sweep_c1_0_c2_1": Result(
        _office("cv", "--c1", "0", "--c2", "1", "--max-iterations", "100"),
        why="docs/front-end.md's settings sweep: c1 0, c2 1, 100 iterations, on the 6 reported folds",
        reads=("annotations/office",),
    ),
    "crf_sweep_100_iterations": Result(
        _office("cv", "--max-iterations", "100"),
        why="docs/front-end.md's settings sweep: c1 0.1, c2 0.1, 100 iterations, on the 6 reported folds",
        reads=("annotations/office",),
    ),
    "crf_sweep_converged": Result(
        _office("cv", "--max-iterations", "0"),
        why="docs/front-end.md's settings sweep: the default run to convergence, on the 6 reported folds",
        reads=("annotations/office",),
    ),
    "crf_nested": Result(
        _office("tune", "--inner-folds", "3"),
        ("crf_nested",),
        why="docs/front-end.md's nested cross-validation of the CRF settings",
        reads=("annotations/office",),
    ),
    "front_door_demo": Result(
        ("python", "tests/benchmarks/demo_time.py", "--repeat", "3", "--json"),
        ("front_door",),
        why="docs/benchmarks.md's front-door table: `routekit demo`'s wall time and stages (a benchmark: run it on an "
        "idle machine)",
        reads=("annotations/office",),
    ),
    "front_door_startup": Result(
        ("python", "tests/benchmarks/startup.py", "--json"),
        ("front_door",),
        why="docs/benchmarks.md's front-door table: `routekit --help` and the slowest bad-input report",
    ),
    "front_door_interrupts": Result(
        ("python", "tests/benchmarks/interrupts.py", "--json"),
        ("front_door",),
        why="docs/benchmarks.md's front-door table: one or two Ctrl-C to exit 130, no worker left",
    ),
    "limits": Result(
        ("python", "tests/benchmarks/bench_limits.py", "--json"),
        ("limits",),
        why="docs/benchmarks.md's Limits table: long instructions and a 10,000-place floor",
        reads=("annotations/office",),
    ),
    "decoding_speed": Result(
        ("python", "tests/benchmarks/bench_decoding.py", "--json"),
        ("decoding_speed",),
        why="docs/decoding.md's Speed section: the decoders' per-instruction latency against CRFsuite's tagging",
        reads=("annotations/office",),
    ),
    "policy_speed": Result(
        (
            "python",
            "tests/benchmarks/bench_policy.py",
            "--data",
            f"{DATA}/sail",
            "--stata",
            f"{DATA}/stata8",
            "--jobs",
            "2",
            "--json",
        ),  # fmt: skip
        ("policy_speed",),
        why="docs/following.md's Speed section: a DAgger round and a policy decision over SAIL",
        reads=(f"{DATA}/stata8",),
    ),
    "deliberate_breaks": Result(
        ("python", "tests/benchmarks/deliberate_breaks.py", "--json"),
        ("deliberate_breaks",),
        why="docs/benchmarks.md's deliberate-breaks record: the clean baseline of every break's test, then each break "
        "applied alone and caught (or not) by its test; it edits the checkout it runs in and restores it (run it "
        "in a worktree)",
    ),
    "stata_loro": Result(
        _eval(
            "--protocol",
            "leave-one-route-out",
            "--configs",
            "global-decoder,receding-horizon,random-destination",
            "--json",
            "--jobs",
            "2",
            *_pred("stata_loro"),
        ),
        ("stata_loro",),
        why="issues 25/26's leave-one-route-out run with receding-horizon, on the code that saved it (b53ce0a); its "
        "rows are superseded by stata_decoder_loro and stata_loro_dagger",
        commit="b53ce0aad2f207c7b3ce3e35ada6dc5276bb42f8",
    ),
    "stata_decode_text_floor1": Result(
        (
            "python",
            "tests/benchmarks/stata_decode_text.py",
            "--data",
            f"{DATA}/stata1-map",
            "--train-data",
            f"{DATA}/stata8",
            "--start",
            "R5",
            "--text",
            "Walk past the elevators and go to the tables near the windows.",
            "--repeat",
            "5",
            "--json",
        ),
        ("stata_decode_text_floor1",),
        why="docs/stata-decoder.md's --text timing on the map-only first floor, with a model trained on floor 8 "
        "(a benchmark: run it on an idle machine)",
        reads=(f"{DATA}/stata8",),
    ),
    "stata_decoder_design_33": Result(
        (
            "python",
            "tests/benchmarks/one_run_per_row.py",
            "--script",
            "tests/benchmarks/stata_decoder_design.py",
            "--params-each",
            json.dumps(DESIGN_33, separators=(",", ":")),
            "--",
            "--data",
            f"{DATA}/stata8",
            "--space",
            '{"max_move": 30}',
            "--jobs",
            "2",
            "--json",
        ),
        ("stata_decoder_design_33",),
        why="issue 33's design record: one stata_decoder_design.py run per row on the code of commit 21478e7, by "
        "this checkout's one_run_per_row.py",
        commit="21478e7d74287aa619ead35d4801cee9be495166",
        script_from="HEAD",
    ),
    "stata_decoder_factors_before": Result(
        ("python", "tests/benchmarks/stata_decoder_factors.py", "--data", f"{DATA}/stata8", "--json"),
        ("stata_decoder_factors_before",),
        why="the factor measurement on the code before issue 33's fixes: the script of 21478e7 (which added it) on "
        "its parent's code",
        commit="59c2cd85ce0b7485b545f3ed2a4b9f9bdc86004e",
        script_from="21478e7d74287aa619ead35d4801cee9be495166",
    ),
    "stata_decoder_factors_unseen": Result(
        (
            "python",
            "tests/benchmarks/stata_decoder_factors.py",
            "--data",
            f"{DATA}/stata8",
            "--protocol",
            "unseen-regions",
            "--json",
        ),
        ("stata_decoder_factors_unseen",),
        why="saved without provenance; the command is the script's unseen-regions run",
    ),
}
"""Saved result name (``notebooks/policy_results/NAME.json``) -> how it is made and the tables it feeds."""


PICTURES: dict[str, tuple[str, tuple[str, ...]]] = {
    "docs/stata-fig5.png": ("stata_fig5", ("python", "tests/benchmarks/stata_fig5_figure.py"))
}
"""A docs picture -> the saved result it is drawn from and the command that draws it. The PNG's ``Source`` text
chunk records that JSON's SHA-256 (the drawing script writes it): ``--check`` fails when it is not the saved
file's, ``--render`` redraws the picture."""


def picture_source(path: Path) -> str | None:
    """The ``Source`` text chunk of a PNG (``None`` when it has none)."""
    from PIL import Image

    with Image.open(path) as im:
        return im.text.get("Source") if hasattr(im, "text") else None


def stale_pictures() -> list[str]:
    import hashlib

    problems = []
    for rel, (name, _) in PICTURES.items():
        path, source = ROOT / rel, RESULTS / f"{name}.json"
        if not path.exists():
            problems.append(f"{rel}: missing (drawn from {_rel(source)}: results.py --render draws it)")
            continue
        want = f"{_rel(source)} sha256:{hashlib.sha256(source.read_bytes()).hexdigest()}"
        got = picture_source(path)
        if got != want:
            problems.append(f"{rel}: drawn from {got or 'an unrecorded source'}, not from the saved {_rel(source)}")
    return problems


# -- rendering -------------------------------------------------------------------------------------------------
def renderers() -> dict:
    """Table name -> a function returning its markdown body, from every topic module."""
    out = dict(policy_tables().TABLES)
    out.update(_module("follow_tables", HERE / "follow_tables.py").TABLES)
    dec = decoder_tables()
    for name in ("stata_decoder_loro", "stata_decoder_unseen", "stata_decoder_factors_before",
                 "stata_decoder_factors_unseen", "stata_decoder_design_33", "stata_loro",
                 "stata_decode_text_floor1"):  # fmt: skip
        out[name] = lambda n=name: dec.render_block(n)
    out.update(_module("bench_tables", HERE / "bench_tables.py").TABLES)
    out["deliberate_breaks"] = breaks_record
    return out


def breaks_record() -> str:
    """docs/benchmarks.md's record of ``deliberate_breaks.py --json``: the baseline, the breaks caught per class."""
    doc = json.loads((RESULTS / "deliberate_breaks.json").read_text())
    r, prov = doc["result"], doc["provenance"]
    classes: dict[str, list[int]] = {}
    for b in r["per_break"]:
        classes.setdefault(b["class"], [0, 0])
        classes[b["class"]][0] += b["caught"]
        classes[b["class"]][1] += 1
    lines = ["| class of break | caught |", "|---|---|"]
    lines += [f"| {c} | {k} of {n} |" for c, (k, n) in classes.items()]
    missed = f"; not caught: {', '.join(map(str, r['not_caught']))}" if r["not_caught"] else ""
    return "\n".join(lines) + (
        f"\n\n`{doc['command']}` on commit {prov['commit'][:7]}, {prov['started'][:10]}: baseline "
        f"{r['baseline_passed']} of {r['baseline_tests']} tests passed on the clean tree; caught "
        f"{r['caught']} of {r['breaks']} breaks{missed}, in {doc['wall_seconds'] / 60:.1f} minutes on "
        f"{prov['cores']} cores."
    )


BLOCK = re.compile(r"(<!-- results:([\w-]+) -->\n)((?:(?!<!-- results:).)*?)(<!-- /results -->)", re.S)
"""A table's block: marker line, rendered body, end marker (``stata_policy_tables``'s)."""


def pages() -> list[Path]:
    return sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def render_text(text: str, tables: dict, problems: list, where: str) -> str:
    def sub(m):
        name = m.group(2)
        line = text.count("\n", 0, m.start()) + 1
        if name not in tables:
            problems.append(f"{where}:{line}: table {name} is rendered by nothing in results.py")
            return m.group(0)
        try:
            body = tables[name]()
        except FileNotFoundError as exc:
            problems.append(f"{where}:{line}: table {name} has no saved source ({exc.filename})")
            return m.group(0)
        return m.group(1) + body + "\n" + m.group(4)

    return BLOCK.sub(sub, text)


NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?")


def first_difference(old: str, new: str) -> str:
    """The first number of ``old`` that differs from ``new``'s, as ``'52 where the saved JSON gives 18'``."""
    a, b = NUMBER.findall(old), NUMBER.findall(new)
    for x, y in zip(a, b):
        if x != y:
            return f"{x} where the saved JSON gives {y}"
    if len(a) != len(b):
        return f"{len(a)} numbers where the saved JSON gives {len(b)}"
    return "the text differs (no number does)"


def check_tables(paths=None) -> list[str]:
    tables = renderers()
    problems: list[str] = []
    for path in paths or pages():
        text = path.read_text()
        where = _rel(path)
        new = render_text(text, tables, problems, where)
        if new == text:
            continue
        for m_old, m_new in zip(BLOCK.finditer(text), BLOCK.finditer(new)):
            if m_old.group(3) != m_new.group(3):
                old_lines, new_lines = m_old.group(3).splitlines(), m_new.group(3).splitlines()
                k = next(
                    (i for i, (x, y) in enumerate(zip(old_lines, new_lines)) if x != y),
                    min(len(old_lines), len(new_lines)),
                )
                line = text.count("\n", 0, m_old.start(3)) + 1 + k
                problems.append(
                    f"{where}:{line}: table {m_old.group(2)}: "
                    f"{first_difference(chr(10).join(old_lines[k:]), chr(10).join(new_lines[k:]))}"
                )
    return problems


def _rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


# -- rescoring -------------------------------------------------------------------------------------------------
def check_rescoring() -> tuple[list[str], list[str]]:
    """(problems, notes): saved rows against the rescoring of the predictions beside them."""
    problems, notes = [], []
    dec = decoder_tables()
    floor = ROOT.parent / "shared" / "data" / "stata8"
    for name in dec.DECODER_RESULTS:
        preds_path = RESULTS / f"{name}.predictions.jsonl"
        if not preds_path.exists():
            continue
        if not floor.is_dir():
            notes.append(f"{name}: not rescored ({floor} is not there)")
            continue
        doc = json.loads((RESULTS / f"{name}.json").read_text())
        preds = [json.loads(x) for x in preds_path.read_text().splitlines()]
        rescored = dec.rescore(preds, floor)
        rows = {r["config"]: r for r in doc["result"]["rows"]}
        for row, rec in rescored.items():
            if row == "learned_minus_prior":
                continue
            for key, value in rec.items():
                if rows.get(row, {}).get(key) != value:
                    problems.append(
                        f"{_rel(RESULTS / (name + '.json'))}: {row} {key} is {rows.get(row, {}).get(key)} "
                        f"where its predictions rescore to {value}"
                    )
        if doc.get("rescored") != rescored:
            problems.append(f"{_rel(RESULTS / (name + '.json'))}: its stored 'rescored' is not its predictions'")
    # the policy rows (office, SAIL, Stata): tests/rescore.py's standard-library scorer, through the same checks
    # tests/test_rescore_predictions.py runs on every saved NAME.predictions.jsonl
    tests_dir = str(ROOT / "tests")
    if tests_dir not in sys.path:
        sys.path.insert(0, tests_dir)
    checks = _module("test_rescore_predictions", ROOT / "tests" / "test_rescore_predictions.py")
    for name in checks._saved_with_predictions():
        try:
            checks.test_saved_rows_are_what_their_saved_predictions_rescore_to(name)
        except AssertionError as exc:
            detail = " ".join(str(exc).split())[:300]
            problems.append(
                f"{_rel(RESULTS / (name + '.json'))}: a row differs from its predictions' rescoring: {detail}"
            )
    return problems, notes


# -- figures without a saved source ----------------------------------------------------------------------------
FIGURE = re.compile(r"(?<![\w.\-/#])(\d+(?:\.\d+)?)(\s?%|\s?(?:ms|s|seconds|min|minutes|MB|GB)(?![\w-]))?(?![\w]|\.\d)")
"""A number; it is a figure when it has a decimal point, a percent sign or a unit of time or memory (a version
``0.2.0`` is not; ``24 ms`` is)."""

UNITS = {"ms": "ms", "s": "s", "seconds": "s", "min": "min", "minutes": "min", "MB": "MB", "GB": "GB"}
"""A figure's unit of time or memory, as it is printed -> the unit :func:`unit_values` gives values in."""

ALLOWED: dict[tuple[str, str], tuple[str, str]] = {
    ("docs/cluster.md", "## Overhead"): (
        "bench_cluster.py's printed wall and overhead seconds; that benchmark saves no JSON",
        "599.07 2.64 304.46 319.82 0.62 2.37 15.4 4.0 2.39",
    ),
    ("docs/cluster.md", "## History"): (
        "earlier bench_cluster.py runs, kept as history; never saved",
        "854.97 391.90 424.63 132.48 122.80 73.11 3.88 7.77 5.18 2.85 1.76 2.00 9",
    ),
    ("docs/decoding.md", "## History"): (
        "earlier bench_decoding.py runs, kept as history; never saved",
        "3.85 10.13 9.09",
    ),
    ("docs/following.md", "## SAIL (Table I)"): (
        "the full SAIL run before issue 34 closed the leaks (its halves were saved by hand as sail_single/paragraph, "
        "in git's history; today's code makes sail.json)",
        "59.99 21.41 59.32 18.89",
    ),
    ("docs/following.md", "## History"): (
        "office policy variants tried and not adopted, and the office runs before issue 34 closed the leaks (issue "
        "20-34 history); those runs were not saved",
        "60.89 37.11 48.89 58.71 58.38 17.65 51.88 3.28 47.11 51.78 47.78 64.22 51.11 44.89 9.83 8.15 96.67 44.44 46.44 52.44 11.05 50.67",
    ),
    ("docs/front-end.md", "## The CRF and its settings"): (
        "a one-off timing of OWL-QN (687 s, one job) against the 200-iteration L-BFGS cap (23 s, two jobs); not saved",
        "687 23",
    ),
    ("docs/front-end.md", "## CoNLL-2000"): (
        "conll_template_selection.py and `routekit segment eval --corpus conll` printed these (and differences of "
        "them: 0.16, 0.17); not saved as JSON; 90 % and c2 0.3: constants of the protocol; 80 s and 5 minutes: "
        "earlier timings",
        "94.95 93.73 93.38 93.56 93.5 214.02 94.43 94.25 94.34 134.07 94.61 94.44 94.52 249.28 94.35 94.26 94.30 106.99 94.46 94.47 143.03 94.55 94.40 94.48 474.10 94.83 94.66 94.75 648.01 94.84 94.69 94.77 454.18 94.92 187.66 94.94 245.85 94.53 94.62 736.45 94.74 94.65 259.00 94.19 94.13 94.16 262.92 94.38 80 90 0.3 94.71 5 0.17 0.16",
    ),
    ("docs/front-end.md", "## Speed"): (
        "a one-off timing of routekit's CRF fit against CRFsuite alone; not saved",
        "557.00 299.42",
    ),
    ("docs/front-end.md", "## History"): (
        "earlier front-end runs and timings (before BIOES, before the lexicon change), kept as history; never saved "
        "(0.3: a setting)",
        "71.50 37.11 35.33 93.88 93.96 93.97 94.38 72.47 0.3 1 0.32 0.27",
    ),
    ("docs/sail.md", "## Headline"): (
        "issue 14's fixed designs (72.39 told the heading, 32.70 paragraphs), history; never saved",
        "72.39 32.70",
    ),
    ("docs/sail.md", "## Protocol"): (
        "standing still under the turn-only metric, printed by sail eval's baseline; not in the saved JSON",
        "41.77",
    ),
    ("docs/sail.md", "### What each fold chooses on its training maps (`--design inner`, the default)"): (
        "whole-corpus start-heading counts the page's command prints; not in the saved JSON",
        "52.37 72.09",
    ),
    ("docs/sail.md", "## Results"): (
        "70.08 and 32.00: means over sail_eval_seeds.json's seeds (tests/test_sail_docs.py checks the mean row); 1.97: "
        "the standard error of a per-map mean at seed 0 (derived); 52.37 / 72.09 / 12.5: an earlier per-map gap, not "
        "saved",
        "70.08 32.00 1.97 52.37 72.09 12.5",
    ),
    ("docs/sail.md", "## History"): (
        "earlier SAIL designs and their runs (issues 11-34), kept as history; never saved",
        "61.02 58.46 64.73 66.21 29.11 64.69 27.54 27.69 32.70 31.71 67.64 67.87 67.74 32.55 32.99 28.82 12.54 17.39 9.59 10.65 41.77 56.53 54.58 67.75 55.61 56.17 63.42 56.36 71.08 66.45 73.64 16.44 22.54 35.02 71.95 72.09 72.39 71.85 73.63 71.68 75.04 31.30 31.22 18.10 27.55 323 30.42 32.73 29.26 54.00 22.13 26.2 50.0 35 32 44 16 8",
    ),
    ("docs/sdc.md", "## The floor as a map"): (
        "the free-space threshold on the grid's occupancy, a constant of the method",
        "0.09",
    ),
    ("docs/stata-decoder.md", "## The place graph (`backend/stata/places.py`)"): (
        "the place graph's spread distance printed by backend/stata/places.py's build; not saved",
        "4.47",
    ),
    (
        "docs/stata-decoder.md",
        "## Before issue 33: the perceptron decoder with a place at every region (floor 8, tagger SDCs unless the row says gold)",
    ): (
        "the mean of stata_loro.json's per-route gold-SDC figures over the five design routes, and the binomial "
        "standard error of a 150-direction success rate (derived); 52 ms and 18.8 minutes: the first stata_loro "
        "run's time (b53ce0a's file, in git's history)",
        "25.34 3.5 52 18.8",
    ),
    ("docs/stata-decoder.md", "## A model file and typed sentences (`follow/stata/model_file.py`)"): (
        "the --text timing before the WordNet memo and the space cache (history), and 3.31: an earlier run of today's "
        "command, superseded by the saved one; those runs were not saved",
        "7.46 6.46 3.88 16 2.39 1.3 0.002 0.8 0.44 1.03 3.31",
    ),
    ("docs/stata-policy.md", "## History: the decoder's sub-goals (issue 26)"): (
        "issue 26's DAgger run time, its run is in git's history only (commit 8737d23)",
        "52.9",
    ),
    ("docs/stata-policy.md", "## History: the shortest-path expert (issues 20-25)"): (
        "issues 20-25's runs of the shortest-path expert, kept as history; their JSON is in git's history only",
        "42.67 20.21 161.6 21.22 21.26 22.10 29.84 21.69 20.36 19.35 21.97 41.5 12.55 41.13 116.2 6.4 382.6 548.8 489.2 12.93 22.25 30.40 43.26 12.94 4.04 21.74 111.5 7.1 21.54 4.3 66.67 3.97 49 51.5 30.5 8.3 12.7 0.4 20 2.7 6.6",
    ),
    ("docs/benchmarks.md", "# Benchmarks and diagnostics"): (
        "constants: the CoNLL selection's 90 % training share and startup.py's 1.5 s target",
        "90 1.5",
    ),
    ("docs/cluster.md", "# Running on a cluster"): (
        "the Stata environment's size as bench_cluster.py scatters it; printed, not saved",
        "4",
    ),
    ("docs/stata-decoder.md", "### Results, floor 8"): (
        "3.5: the binomial standard error of a success rate near 25 % over 150 directions (derived); the before "
        "column: 8.0, the floor-1 figure issue 33 quoted (no run of it is kept), and 52 ms / 1130 s, the first "
        "stata_loro run's (b53ce0a's file, in git's history; the run made again is rendered below)",
        "3.5 8.0 52 1130",
    ),
    ("README.md", "## How it compares"): ("94.38 is Sha & Pereira's published CoNLL-2000 F1 (2003), quoted", "94.38"),
}
"""(page, section heading) -> (why these figures have no saved source, the figures): the known orphans, each group
with its reason. A figure not listed under its own section is still an orphan; saving the run that prints a group
(and registering it) is how a group leaves this list."""


PUBLISHED = (
    ("routekit.segment.corpus", "PAPER_TABLE3"),
    ("routekit.segment.corpus", "PAPER_CORPUS"),
    ("routekit.backend.comparison", "PAPER_TABLE4"),
    ("routekit.backend.sail_tables", "PUBLISHED"),
    ("routekit.follow.evaluation", "PAPER_TABLE1"),
    ("routekit.follow.stata.corpus_profile", "PAPER_CORPUS"),
)
"""The published figures the code records (module, name): a figure quoting one of them has that source."""


def _numbers(obj, out: list) -> None:
    if isinstance(obj, bool):
        return
    if isinstance(obj, (int, float)):
        out.append(float(obj))
    elif isinstance(obj, dict):
        for v in obj.values():
            _numbers(v, out)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            _numbers(v, out)


def _with_units(raw: list[float]) -> set[float]:
    out = set()
    for v in raw:
        v = abs(v)
        out.update((v, 100 * v, v / 60, 1000 * v, v / 1024, v / 1e6, v / 1024**2))
    return out


def _published() -> set[float]:
    import importlib

    out: set[float] = set()
    for module, name in PUBLISHED:
        published: list[float] = []
        _numbers(getattr(importlib.import_module(module), name), published)
        out.update(abs(v) for v in published)
    return out


_SAVED: dict = {}


def _saved(path: Path):
    """A saved JSON, read once per run of the check (keyed by path and modification time)."""
    key = (path, path.stat().st_mtime_ns)
    if key not in _SAVED:
        _SAVED[key] = json.loads(path.read_text())
    return _SAVED[key]


def saved_values(names=None) -> list[float]:
    """Every number of the saved JSON of ``names`` (default: every saved result), with the derived units the docs
    print them in, and the published figures the code records."""
    raw: list[float] = []
    for path in sorted(RESULTS.glob("*.json")):
        if names is None or path.stem in names:
            _numbers(_saved(path), raw)
    return sorted(_with_units(raw) | _published())


TIMING_KEY = re.compile(r"second|_s$|^s$|wall|time|elapsed", re.I)
MS_KEY = re.compile(r"_ms$|^ms$", re.I)
MEMORY_KEY = re.compile(r"rss|_kb$|memory|_mb$|bytes", re.I)


def _keyed(obj, path: tuple, out: dict) -> None:
    if isinstance(obj, bool):
        return
    if isinstance(obj, (int, float)):
        if any(MS_KEY.search(k) for k in path):
            out["ms"].append(abs(float(obj)))
        elif any(TIMING_KEY.search(k) for k in path):
            out["seconds"].append(abs(float(obj)))
        memory = [k for k in path if MEMORY_KEY.search(k)]
        if memory:
            kb = any(re.search(r"rss|_kb$", k, re.I) for k in memory)
            out["kb" if kb else "bytes_or_mb"].append(abs(float(obj)))
    elif isinstance(obj, dict):
        for k, v in obj.items():
            _keyed(v, (*path, str(k)), out)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            _keyed(v, path, out)


def unit_values(names) -> dict[str, list[float]]:
    """The saved values a figure printed with a unit of time or memory can be, in that unit: a time only from a
    key that says it is one (``wall_seconds``, ``decode_seconds``' median, ``stages_s``; ``*_ms`` in ms), in ms, s
    or minutes; a
    memory only from a memory key (``peak_rss_kb``) in MB or GB. ``24 ms`` is not a count of 24."""
    out: dict[str, list[float]] = {"seconds": [], "ms": [], "kb": [], "bytes_or_mb": []}
    for path in sorted(RESULTS.glob("*.json")):
        if path.stem in names:
            _keyed(_saved(path), (), out)
    t, ms, kb, other = out["seconds"], out["ms"], out["kb"], out["bytes_or_mb"]
    return {
        "ms": [1000 * v for v in t] + ms,
        "s": t + [v / 1000 for v in ms],
        "min": [v / 60 for v in t],
        "MB": [v / 1024 for v in kb] + [v / 1000 for v in kb] + other + [v / 1e6 for v in other],
        "GB": [v / 1024**2 for v in kb]
        + [v / 1e6 for v in kb]
        + other
        + [v / 1e9 for v in other]
        + [v / 1024 for v in other],
    }


PAGE_SOURCES: dict[str, tuple[str, ...]] = {
    "README.md": ("compare_office", "conll_test", "sail_eval_unknown", "sail_eval_given", "sdc_floor8", "office",
                  "sail", "stata", "stata_decoder_loro", "stata_policy_diagnosis_after"),
    "following.md": ("compare_office", "sail_eval_unknown"),
    "front-end.md": ("compare_office",),
    "install.md": (),
}  # fmt: skip
"""Saved results a page quotes without naming their file (the README's headline table, say), by page file name."""


def page_sources(text: str, name: str) -> set[str]:
    """The saved results a page's figures may come from: each one whose file (``NAME.json``) or ``--run NAME`` the
    page names, or whose table it renders, and its :data:`PAGE_SOURCES`. A figure that only some *other* page's
    source happens to hold is a coincidence, not a source."""
    out = set(PAGE_SOURCES.get(name, ()))
    for n, res in REGISTRY.items():
        if re.search(rf"(?<![\w-]){re.escape(n)}(?:\.json|\.predictions\.jsonl)", text) or re.search(
            rf"--run {re.escape(n)}(?![\w-])", text
        ):
            out.add(n)
        if any(f"<!-- results:{t} -->" in text for t in res.tables):
            out.add(n)
    return out


def _printed(values: list[float], decimals: int) -> set[str]:
    return {f"{v:.{decimals}f}" for v in values}


def prose(text: str) -> list[tuple[int, str]]:
    """(line number, text) of the lines outside code blocks and result markers, inline code and comments blanked."""
    out, fenced, marked = [], False, False
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if s.startswith("```"):
            fenced = not fenced
            continue
        if s.startswith("<!-- results:"):
            marked = True
        if s.startswith("<!-- /results -->"):
            marked = False
            continue
        if fenced or marked:
            continue
        line = re.sub(r"`[^`]*`", " ", line)
        line = re.sub(r"<!--.*?-->", " ", line)
        line = re.sub(r"\]\([^)]*\)", "]", line)  # link targets
        out.append((n, line))
    return out


NAMED = re.compile(r"(?:Algorithm|Table|Section|Fig\.|Figure|Eq\.|equation|version|Python|spaCy|networkx)\s$")
"""Words before a number that make it a name (Algorithm 4.1, Python 3.11), not a figure."""

TARGET = re.compile(r"(?:<=|>=|<|>|target(?:s)?(?: of| is)?:?)\s*$", re.I)
"""Words before a number that make it a target (``<= 250 ms``, ``target 94.0``): a goal the page states, not a
measured figure."""


def figures(text: str) -> list[tuple[int, str, str]]:
    """(line, figure as printed, its number) of every figure in ``text``'s prose and tables; :func:`figure_unit`
    tells a figure's unit from how it is printed."""
    found = []
    for n, line in prose(text):
        for m in FIGURE.finditer(line):
            before = line[max(0, m.start() - 16) : m.start()]
            if ("." in m.group(1) or m.group(2)) and not NAMED.search(before) and not TARGET.search(before):
                found.append((n, m.group(0).strip(), m.group(1)))
    return found


def figure_unit(shown: str) -> str | None:
    """The unit of time or memory a figure is printed in (:data:`UNITS`' value), or ``None`` (a plain figure or
    a percentage)."""
    m = re.search(r"[A-Za-z]+$", shown)
    return UNITS.get(m.group(0)) if m else None


def check_orphans(paths=None) -> list[str]:
    problems = []
    for path in paths or pages():
        where = _rel(path)
        text = path.read_text()
        sources = page_sources(text, path.name)
        values = {None: saved_values(sources), **unit_values(sources)}
        cache: dict[tuple, set[str]] = {}
        raw = text.splitlines()
        heads = [(n, raw[n - 1]) for n, line in prose(text) if line.startswith("#")]
        for line, shown, number in figures(text):
            head = next((h for n, h in reversed(heads) if n <= line), "(top)")
            if number in ALLOWED.get((where, head), ("", ""))[1].split():
                continue
            d = len(number.split(".")[1]) if "." in number else 0
            unit = figure_unit(shown)
            if (unit, d) not in cache:
                cache[unit, d] = _printed(values[unit], d)
            if number not in cache[unit, d]:
                problems.append(f"{where}:{line}: {shown} has no saved source")
    return problems


# -- commands --------------------------------------------------------------------------------------------------
def run(name: str) -> int:
    res = REGISTRY[name]
    if res.command is None:
        print(f"results: {name} has no command: {res.why}", file=sys.stderr)
        return 2
    reads = [x for path in res.reads for x in ("--reads", path)]
    if res.commit is None:
        cmd = [sys.executable, str(HERE / "save_result.py"), "-o", str(res.output(name)), *reads, "--", *res.command]
        status = subprocess.run(cmd, cwd=ROOT).returncode
        dec = decoder_tables()
        if status == 0 and name in dec.DECODER_RESULTS and (RESULTS / f"{name}.predictions.jsonl").exists():
            # the decoder rows' derived figures (the paired learned-minus-prior difference) from its predictions
            status = subprocess.run([sys.executable, str(HERE / "stata_decoder_tables.py"), "--rescore", name], cwd=ROOT,
                                    stdout=subprocess.DEVNULL).returncode  # fmt: skip
        return status
    import tempfile

    with tempfile.TemporaryDirectory(prefix="routekit-results-") as tmp:
        tree = Path(tmp) / res.commit
        subprocess.run(["git", "worktree", "add", "--quiet", "--detach", str(tree), res.commit], cwd=ROOT, check=True)
        try:
            cmd = [sys.executable, str(HERE / "save_result.py"), "-o", str(res.output(name)), "--checkout", str(tree)]
            if res.script_from:  # resolved here: "HEAD" is this checkout's, not the worktree's
                rev = ["git", "rev-parse", res.script_from]
                cmd += [
                    "--script-from",
                    subprocess.run(rev, cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip(),
                ]
            return subprocess.run([*cmd, *reads, "--", *res.command], cwd=ROOT).returncode
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False)


def render() -> int:
    for stale in stale_pictures():
        rel = stale.split(":", 1)[0]
        subprocess.run([sys.executable, *PICTURES[rel][1][1:]], cwd=ROOT, check=True)
    tables, problems = renderers(), []
    for path in pages():
        text = path.read_text()
        new = render_text(text, tables, problems, _rel(path))
        if new != text:
            path.write_text(new)
            print(f"rendered {_rel(path)}", file=sys.stderr)
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


def registry_commands() -> list[str]:
    """A saved file written with its argv (``save_result.py`` since issue 36) was made by its registered command."""
    problems = []
    for name, res in REGISTRY.items():
        path = res.output(name)
        if res.command is None or not path.exists():
            continue
        argv = json.loads(path.read_text()).get("argv")
        if argv is not None and tuple(argv) != res.command:
            problems.append(
                f"{_rel(path)}: saved by {shlex.join(argv)!r}, the registry says {shlex.join(res.command)!r}"
            )
    return problems


PROVENANCE_FIELDS = ("command", "argv", "routekit", "commit", "dirty", "started", "ended", "wall_seconds",
                     "peak_rss_kb", "cores", "jobs", "versions", "data_sha256")  # fmt: skip
"""The provenance block's fields (``routekit.segment.plumbing.provenance``): every saved result carries them all."""


def missing_provenance() -> list[str]:
    """Every registered saved result was made by its command through ``save_result.py``: it carries the full
    provenance block, made on a clean checkout."""
    problems = []
    for name, res in REGISTRY.items():
        path = res.output(name)
        if not path.exists():
            continue
        prov = json.loads(path.read_text()).get("provenance")
        if not isinstance(prov, dict):
            problems.append(f"{_rel(path)}: no provenance block (results.py --run {name} makes it again)")
            continue
        gone = [f for f in PROVENANCE_FIELDS if f not in prov]
        if gone:
            problems.append(f"{_rel(path)}: its provenance block lacks {', '.join(gone)}")
        elif prov["dirty"]:
            problems.append(f"{_rel(path)}: made on a checkout with uncommitted changes (commit {prov['commit']})")
    return problems


def check(paths=None) -> int:
    problems = check_tables(paths)
    rescored, notes = check_rescoring() if paths is None else ([], [])
    problems += rescored + check_orphans(paths)
    missing = [n for n in REGISTRY if not (RESULTS / f"{n}.json").exists()]
    unregistered = sorted(p.stem for p in RESULTS.glob("*.json") if p.stem not in REGISTRY)
    problems += [f"{n}: registered but notebooks/policy_results/{n}.json is not there" for n in missing]
    problems += [f"notebooks/policy_results/{n}.json is in no REGISTRY entry" for n in unregistered]
    problems += registry_commands() + stale_pictures() + (missing_provenance() if paths is None else [])
    for n in notes:
        print(f"note: {n}", file=sys.stderr)
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--list", action="store_true")
    g.add_argument("--run", metavar="NAME", choices=sorted(REGISTRY))
    g.add_argument("--render", action="store_true")
    g.add_argument("--check", action="store_true")
    ap.add_argument("pages", nargs="*", type=Path, help="with --check: these pages only (tables and figures)")
    args = ap.parse_args(argv)
    if args.list:
        for name, res in REGISTRY.items():
            cmd = " ".join(res.command) if res.command else f"(none: {res.why})"
            cmd += f" (on commit {res.commit[:7]})" if res.commit else ""
            print(f"{name}\t{', '.join(res.tables) or '-'}\t{cmd}")
        return 0
    if args.run:
        return run(args.run)
    if args.render:
        return render()
    return check([p.resolve() for p in args.pages] or None)


if __name__ == "__main__":
    sys.exit(main())
