"""SAIL under the published protocol: leave one map out, train on the other two, average the three.

Single-sentence task: success when the final position equals the path's last position. Paragraph task: the same
for whole paragraphs from the paragraph's start. The chunker is always trained on the single sentences of the two
training maps (with labels derived from their paths, :mod:`routekit.backend.sail`). A paragraph is cut into sentences by
spaCy's sentencizer (not by the corpus's own segmentation), each sentence is tagged on its own, and the decoders
run sentence after sentence, each from the pose the previous one ended in.

Unknown start heading (every paragraph's first pose, and each paragraph's first sentence, has heading -1): the
decoder is run from each of the four headings and the best-scoring legal result is kept; for plain Viterbi, whose
labels do not depend on the heading, the first heading (in SAIL's order 0, 90, 180, 270) from which the labels
execute is used.

The rule baseline is not run on SAIL: System 2's rules look for doors, hallways and ordinals of side branches, and
SAIL's directions are about turns, counts of intersections, floor colours and objects; an honest adaptation would
be a new rule system, not the paper's baseline.
"""

from __future__ import annotations

import sys
from typing import Sequence

import pycrfsuite
from joblib import delayed

from routekit.segment.cross_validation import run_parallel
from routekit.segment.crf import CrfChunker
from routekit.segment.errors import UsageError
from routekit.segment.labels import chunk_labels
from routekit.segment.tokenize import sentence_index

from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable, constrained_viterbi, paper_viterbi
from .maps import Map, Pose
from .sail import SAIL_MAPS, SailExample, execute_labels, go, load_sail_maps, read_sail_examples, sail_pose

__all__ = ["FRONT_ENDS", "PUBLISHED", "evaluate_sail", "format_sail_table", "sail_markdown"]
# Rows: "stand-still" (never move: a floor for the position-only success measure), then each front end.

FRONT_ENDS = ("crf", "crf+paper-viterbi", "crf+constrained")
PUBLISHED = {
    "Chen & Mooney 2011": (54.40, 16.18), "Chen 2012": (57.28, 19.18), "Kim & Mooney 2012": (57.22, 20.17),
    "Kim & Mooney 2013": (62.81, 26.57), "Artzi & Zettlemoyer 2013": (65.28, 31.93),
    "Artzi et al. 2014": (64.36, 35.44), "Andreas & Klein 2015": (59.6, None), "Mei et al. 2016": (71.05, 30.34),
}
"""Published accuracies (single sentence, paragraph; %) as NOTES.md tabulates them (Mei et al.: test)."""


def _starts(example: SailExample) -> list[Pose]:
    x, y, h = example.start
    if h != -1:
        return [sail_pose(x, y, h)]
    return [sail_pose(x, y, hh) for hh in (0, 90, 180, 270)]


def _sentences(example: SailExample) -> list[list[str]]:
    """The example's tokens cut into sentences by spaCy's sentencizer (a single sentence stays whole)."""
    tokens = list(example.tokens)
    if not tokens:
        return [[]]
    index = sentence_index(tokens)
    return [[t for t, i in zip(tokens, index) if i == k] for k in range(int(index[-1]) + 1)]


def _decode(example: SailExample, model: CrfChunker, arrays, floor: Map, table: PoseTable) -> dict:
    """Each front end's labels and end pose for one example, decoding sentence by sentence from the start.

    Each sentence is tagged on its own (the chunker was trained on single sentences) and decoded from the
    pose the previous sentence ended in; with an unknown start heading every heading is tried (see the module
    docstring).
    """
    bound = lambda label, pose: go(label, pose, floor)  # noqa: E731
    feats = [model.features(sent) for sent in _sentences(example)]
    plain = [model.tagger_.tag(pycrfsuite.ItemSequence(f)) if f else [] for f in feats]
    states = [arrays.state_scores(f) for f in feats]
    tags = [t for sent in plain for t in sent]
    out = {}
    end = None
    for start in _starts(example):
        end = execute_labels(chunk_labels(tags), start, floor)
        if end is not None:
            break
    out["crf"] = (tags, end)
    for name, decoder in (("crf+paper-viterbi", paper_viterbi), ("crf+constrained", constrained_viterbi)):
        best = None
        for start in _starts(example):
            pose, total, got_tags = start, 0.0, []
            for state in states:
                got = decoder(state, arrays.transitions, arrays.labels, pose, bound, table=table)
                got = (got[0] if got else None) if isinstance(got, list) else got
                if got is None:
                    pose = None
                    break
                pose, total = got.end, total + got.score
                got_tags.extend(got.tags)
            if pose is not None and (best is None or total > best[0]):
                best = (total, got_tags, pose)
        out[name] = (best[1], best[2]) if best is not None else (tags, None)
    return out


def _run_map(test_map: str, train: Sequence[SailExample], test: Sequence[SailExample], floor: Map,
             crf_params: dict) -> dict:
    model = CrfChunker(**crf_params).fit([e.sequence() for e in train], [list(e.tags) for e in train])
    arrays = crf_arrays(model)
    table = PoseTable(lambda label, pose: go(label, pose, floor), LabelStructure.of(arrays.labels).actions)
    results = {f: [] for f in FRONT_ENDS}
    for ex in test:
        decoded = _decode(ex, model, arrays, floor, table)
        for f in FRONT_ENDS:
            tags, end = decoded[f]
            ok = end is not None and end.place == "{},{}".format(*ex.goal)
            results[f].append({"id": ex.id, "ok": ok, "labels": chunk_labels(tags), "gold": list(ex.labels),
                               "end": None if end is None else end.place, "text": ex.text})
    return {"map": test_map, "results": results}


def evaluate_sail(data_dir, task: str = "single", *, jobs: int = 1, progress: bool = True,
                  **crf_params) -> dict:
    """Leave-one-map-out accuracy of each front end; the ``routekit sail eval --json`` result (plus ``failures``)."""
    if task not in ("single", "paragraph"):
        raise UsageError(f"task must be 'single' or 'paragraph', got {task!r}")
    from pathlib import Path

    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    sentences = read_sail_examples(data_dir / "SingleSentence.xml", maps)
    tests = sentences if task == "single" else read_sail_examples(data_dir / "Paragraph.xml", maps)
    trainable = [e for e in sentences if e.tags]
    jobs_list = []
    for m in SAIL_MAPS:
        train = [e for e in trainable if e.map != m]
        test = [e for e in tests if e.map == m]
        jobs_list.append(delayed(_run_map)(m, train, test, maps[m], crf_params))
    done = run_parallel(jobs_list, jobs=jobs, progress=progress, name="sail: map",
                        describe=lambda r: f"tested on {r['map']}, {len(r['results']['crf'])} examples")
    per_map = {res["map"]: res["results"] for res in done}
    rows, failures = [], {}
    still = {m: round(100.0 * sum(e.path[0][:2] == e.goal for e in tests if e.map == m)
                      / sum(e.map == m for e in tests), 2) for m in SAIL_MAPS}
    rows.append({"front_end": "stand-still", "accuracy": round(sum(still.values()) / 3, 2), "per_map": still})
    for f in FRONT_ENDS:
        accs = {m: round(100.0 * sum(r["ok"] for r in per_map[m][f]) / len(per_map[m][f]), 2) for m in SAIL_MAPS}
        rows.append({"front_end": f, "accuracy": round(sum(accs.values()) / len(accs), 2), "per_map": accs})
        failures[f] = [r | {"map": m} for m in SAIL_MAPS for r in per_map[m][f] if not r["ok"]]
    return {"task": task, "protocol": "leave-one-map-out", "rows": rows, "failures": failures,
            "examples": {m: len(per_map[m]["crf"]) for m in SAIL_MAPS}}


def format_sail_table(result: dict) -> str:
    """Plain-text table of one task next to the published numbers."""
    col = 0 if result["task"] == "single" else 1
    lines = [f"SAIL {result['task']} task, leave-one-map-out (examples per map: "
             + ", ".join(f"{m} {n}" for m, n in result["examples"].items()) + ")", "",
             f"{'':26} {'accuracy':>9} {'grid':>8} {'jelly':>8} {'l':>8}"]
    for r in result["rows"]:
        pm = r["per_map"]
        lines.append(f"{'routekit ' + r['front_end']:26} {r['accuracy']:9.2f} {pm['grid']:8.2f} {pm['jelly']:8.2f} {pm['l']:8.2f}")
    lines.append("")
    for name, figures in PUBLISHED.items():
        v = figures[col]
        lines.append(f"{name:26} {'-' if v is None else f'{v:.2f}':>9}")
    return "\n".join(lines)


def sail_markdown(result: dict) -> str:
    """A markdown table of one task next to the published numbers (for the README)."""
    col = 0 if result["task"] == "single" else 1
    lines = [f"| {result['task']} ({result['protocol']}) | accuracy | grid | jelly | l |", "|---|---|---|---|---|"]
    for r in result["rows"]:
        pm = r["per_map"]
        lines.append(f"| routekit {r['front_end']} | **{r['accuracy']:.2f}** | {pm['grid']:.2f} | {pm['jelly']:.2f} | "
                     f"{pm['l']:.2f} |")
    for name, figures in PUBLISHED.items():
        v = figures[col]
        if v is not None:
            lines.append(f"| {name} | {v:.2f} | | | |")
    return "\n".join(lines)
