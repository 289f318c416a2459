"""Compare front ends end to end: exact match, overlap match and follow-through (the CRF paper's Table 4).

Every front end is cross-validated on the same folds. In each fold one CRF is
trained on the other folds and decoded three ways:

* ``crf``: plain Viterbi (CRFsuite's tagger), then executed; a labelling with
  a chunk that cannot execute fails;
* ``crf+paper-viterbi``: Algorithm 4.1 (:func:`routekit.backend.decoding.paper_viterbi`);
* ``crf+constrained``: the exact map-constrained decoder
  (:func:`routekit.backend.decoding.constrained_viterbi`);

and the rule baseline is executed the same way. *Follow-through success*: the
labelling, executed from the instruction's start, ends at its goal office.
Figures are percentages.
"""

from __future__ import annotations

import sys
from typing import Sequence

import numpy as np
import pycrfsuite
from joblib import delayed

from routekit.segment.baseline import RuleBaseline
from routekit.segment.corpus import Instruction
from routekit.segment.cross_validation import complement, fold_indices, run_parallel
from routekit.segment.crf import CrfChunker
from routekit.segment.errors import CorpusError
from routekit.segment.metrics import exact_match, overlap_match

from .actions import bind
from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable, constrained_viterbi, execute_tags, paper_viterbi
from .gold_paths import start_pose
from .maps import Map

__all__ = ["FRONT_ENDS", "decode_fold", "compare_front_ends", "format_table4", "PAPER_TABLE4"]

FRONT_ENDS = ("baseline", "crf", "crf+paper-viterbi", "crf+constrained")
PAPER_TABLE4 = {
    "baseline": {"exact": None, "overlap": {"precision": 49.9, "recall": 62.8, "f1": 55.6}, "follow_through": 39.5},
    "crf": {"exact": {"precision": 67.0, "recall": 66.0, "f1": 66.5},
            "overlap": {"precision": 87.0, "recall": 85.7, "f1": 86.3}, "follow_through": 73.7},
}
"""The paper's Table 4 (its CRF row decodes with Algorithm 4.1, "CRFs")."""


def _reaches_goal(floor: Map, end, goal: str) -> bool:
    return end is not None and floor.office_of(end.place) == goal


def decode_fold(k: int, test: np.ndarray, instructions: Sequence[Instruction], maps: dict[str, Map],
                crf_params: dict) -> dict:
    """Train on the fold's complement, then tag and execute its test instructions with every front end.

    Returns ``{"test": indices, front end: [(tags, success), ...]}``.
    """
    train = [instructions[i] for i in complement(len(instructions), test)]
    model = CrfChunker(**crf_params).fit([i.sequence() for i in train], [list(i.labels) for i in train])
    arrays = crf_arrays(model)
    structure = LabelStructure.of(arrays.labels)
    gos = {name: bind(floor) for name, floor in maps.items()}
    tables = {name: PoseTable(gos[name], structure.actions) for name in maps}
    baseline = RuleBaseline()
    out = {"test": test, **{f: [] for f in FRONT_ENDS}}
    for i in test:
        inst = instructions[i]
        floor, go, start = maps[inst.map], gos[inst.map], start_pose(inst)
        feats = model.features(inst.sequence())
        tags = baseline.predict_one(list(inst.tokens))
        out["baseline"].append((tags, _reaches_goal(floor, execute_tags(tags, start, go), inst.goal)))
        tags = model.tagger_.tag(pycrfsuite.ItemSequence(feats))
        out["crf"].append((tags, _reaches_goal(floor, execute_tags(tags, start, go), inst.goal)))
        state = arrays.state_scores(feats)
        paper = paper_viterbi(state, arrays.transitions, arrays.labels, start, go, table=tables[inst.map])
        if paper is None:
            out["crf+paper-viterbi"].append((list(tags), False))
        else:
            out["crf+paper-viterbi"].append((list(paper.tags), _reaches_goal(floor, paper.end, inst.goal)))
        best = constrained_viterbi(state, arrays.transitions, arrays.labels, start, go, table=tables[inst.map])
        if not best:
            out["crf+constrained"].append((list(tags), False))
        else:
            out["crf+constrained"].append((list(best[0].tags), _reaches_goal(floor, best[0].end, inst.goal)))
    return out


def compare_front_ends(instructions: Sequence[Instruction], maps: dict[str, Map], *, folds: int = 6, seed: int = 0,
                       jobs: int = 1, progress: bool = True, **crf_params) -> dict:
    """Cross-validate every front end on the same folds; the ``routekit compare --json`` result.

    Returns ``{"folds", "seed", "instructions", "rows": [{"front_end", "exact", "overlap", "follow_through"}]}``;
    ``exact`` is None for the baseline, which marks no chunk boundaries.
    """
    missing = [i.id for i in instructions if i.map is None or i.start is None or i.goal is None]
    if missing:
        raise CorpusError(f"follow-through needs a map, start and goal; {len(missing)} instructions lack them "
                          f"(first: {missing[0]})")
    parts = fold_indices(len(instructions), folds, seed=seed)
    tasks = (delayed(decode_fold)(k, test, instructions, maps, crf_params) for k, test in enumerate(parts))
    results = run_parallel(tasks, jobs=jobs, progress=progress, name="compare: fold")
    rows = []
    for front_end in FRONT_ENDS:
        gold, pred, ok = [], [], 0
        for res in results:
            for i, (tags, success) in zip(res["test"], res[front_end]):
                gold.append(list(instructions[i].labels))
                pred.append(list(tags))
                ok += success
        rows.append({
            "front_end": front_end,
            "exact": None if front_end == "baseline" else exact_match(gold, pred).to_json(),
            "overlap": overlap_match(gold, pred).to_json(),
            "follow_through": round(100.0 * ok / len(gold), 2),
        })
    return {"folds": len(parts), "seed": seed, "instructions": len(instructions), "rows": rows}


def format_table4(result: dict) -> str:
    """The comparison in the shape of the paper's Table 4, with the paper's figures beside ours."""
    def prf(d):
        return "     -      -      -" if d is None else f"{d['recall']:6.2f} {d['precision']:6.2f} {d['f1']:6.2f}"

    lines = [
        f"{result['folds']}-fold cross-validation on {result['instructions']} instructions (seed {result['seed']})",
        "",
        f"{'':20} {'Exact match':^20}   {'Overlap match':^20}   {'Follow-through':>14}",
        f"{'':20} {'R':>6} {'P':>6} {'F-1':>6}   {'R':>6} {'P':>6} {'F-1':>6}   {'success %':>14}",
    ]
    for row in result["rows"]:
        lines.append(f"{row['front_end']:20} {prf(row['exact'])}   {prf(row['overlap'])}   {row['follow_through']:14.2f}")
    lines.append("")
    lines.append("the paper (its 427 instructions; its CRFs row decodes with Algorithm 4.1):")
    for name, label in (("baseline", "Baseline"), ("crf", "CRFs")):
        row = PAPER_TABLE4[name]
        lines.append(f"{label:20} {prf(row['exact'])}   {prf(row['overlap'])}   {row['follow_through']:14.2f}")
    return "\n".join(lines)
