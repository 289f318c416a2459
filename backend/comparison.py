"""Compare front ends end to end: exact match, overlap match and follow-through (the CRF paper's Table 4).

Every front end is cross-validated on the same folds. In each fold one CRF is
trained on the other folds and decoded three ways:

* ``crf``: plain Viterbi (CRFsuite's tagger), then executed; a labelling with
  a chunk that cannot execute fails;
* ``crf+paper-viterbi``: Algorithm 4.1 (:func:`routekit.backend.decoding.paper_viterbi`);
* ``crf+constrained``: the exact map-constrained decoder
  (:func:`routekit.backend.decoding.constrained_viterbi`);

and the rule baseline is executed the same way. *Follow-through success*: the
labelling, executed from the instruction's start, ends at its goal office
(:func:`follows_through`; every row's labellings are judged by it). Figures
are percentages.

``front_end=`` replaces routekit's CRF by any estimator with scikit-learn's
``fit`` / ``predict`` over token sequences, cloned for each fold: its own
``predict`` gives the plain row, and if its weights can be read as CRF arrays
(a :class:`~routekit.segment.crf.CrfChunker` or
:class:`~routekit.segment.crf.DictFeatureChunker`) the two map-constrained rows
decode them too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from joblib import delayed

from routekit.segment.baseline import RuleBaseline
from routekit.segment.corpus import Instruction
from routekit.segment.crf import CrfChunker
from routekit.segment.cross_validation import complement, fold_indices, front_end_factory
from routekit.segment.metrics import exact_match, overlap_match
from routekit.segment.plumbing.errors import CorpusError, ModelError, ParameterError
from routekit.segment.plumbing.parallel import run_parallel

from .actions import GoFunction, bind
from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable, constrained_viterbi, execute_tags, paper_viterbi
from .gold_paths import start_pose
from .maps import Map

__all__ = ["FRONT_ENDS", "follows_through", "decode_fold", "compare_front_ends", "format_table4", "PAPER_TABLE4"]

FRONT_ENDS = ("baseline", "crf", "crf+paper-viterbi", "crf+constrained")
PAPER_TABLE4 = {
    "baseline": {"exact": None, "overlap": {"precision": 49.9, "recall": 62.8, "f1": 55.6}, "follow_through": 39.5},
    "crf": {
        "exact": {"precision": 67.0, "recall": 66.0, "f1": 66.5},
        "overlap": {"precision": 87.0, "recall": 85.7, "f1": 86.3},
        "follow_through": 73.7,
    },
}
"""The paper's Table 4 (its CRF row decodes with Algorithm 4.1, "CRFs")."""


def follows_through(tags: Sequence[str], inst: Instruction, floor: Map, go: GoFunction | None = None) -> bool:
    """Follow-through success: ``tags``, executed from the instruction's start, end in its goal office.

    A labelling with a chunk that cannot execute fails, and so does one that ends anywhere else (another
    office, a hallway, or in front of the goal's door without entering it).
    """
    return _followed(tags, inst, floor, go)[0]


def _followed(tags: Sequence[str], inst: Instruction, floor: Map, go: GoFunction | None = None) -> tuple:
    """``(follow-through success, end place or None when a chunk cannot execute)``."""
    end = execute_tags(tags, start_pose(inst), go or bind(floor))
    return end is not None and floor.office_of(end.place) == inst.goal, None if end is None else end.place


def _readable_crf(model):
    """The model's CRF arrays, or None for a front end whose weights routekit cannot read."""
    try:
        return crf_arrays(model)
    except (TypeError, ModelError):
        return None


def decode_fold(
    k: int,
    test: np.ndarray,
    instructions: Sequence[Instruction],
    maps: dict[str, Map],
    crf_params: dict | None = None,
    front_end=None,
) -> dict:
    """Train on the fold's complement, then tag and execute its test instructions with every front end.

    ``front_end`` (a function returning an unfitted estimator) replaces ``CrfChunker(**crf_params)``.
    Returns ``{"test": indices, front end: [(tags, success), ...], "ends": {front end: [end place or None,
    ...]}}``; the map-constrained rows are present only when the front end's CRF weights can be read.
    """
    train = [instructions[i] for i in complement(len(instructions), test)]
    model = front_end() if front_end is not None else CrfChunker(**(crf_params or {}))
    model.fit([i.sequence() for i in train], [list(i.labels) for i in train])
    arrays = _readable_crf(model)
    gos = {name: bind(floor) for name, floor in maps.items()}
    rows = FRONT_ENDS if arrays is not None else FRONT_ENDS[:2]
    out = {"test": test, **{f: [] for f in rows}, "ends": {f: [] for f in rows}}
    tested = [instructions[i] for i in test]
    labellings = {
        "baseline": RuleBaseline().predict([list(inst.tokens) for inst in tested]),
        "crf": [list(t) for t in model.predict([inst.sequence() for inst in tested])],
    }
    if arrays is not None:
        structure = LabelStructure.of(arrays.labels)
        tables = {name: PoseTable(gos[name], structure.actions) for name in maps}
        labellings["crf+paper-viterbi"], labellings["crf+constrained"] = [], []
        for inst, plain in zip(tested, labellings["crf"]):
            start, go, table = start_pose(inst), gos[inst.map], tables[inst.map]
            state = arrays.state_scores(model.features(inst.sequence()))
            paper = paper_viterbi(state, arrays.transitions, arrays.labels, start, go, table=table)
            best = constrained_viterbi(state, arrays.transitions, arrays.labels, start, go, table=table)
            # no legal labelling found: the decoder falls back to the plain one (which then cannot execute)
            labellings["crf+paper-viterbi"].append(list(paper.tags) if paper is not None else plain)
            labellings["crf+constrained"].append(list(best[0].tags) if best else plain)
    for row in rows:
        for inst, tags in zip(tested, labellings[row]):
            success, end = _followed(tags, inst, maps[inst.map], gos[inst.map])
            out[row].append((tags, success))
            out["ends"][row].append(end)
    return out


def compare_front_ends(
    instructions: Sequence[Instruction],
    maps: dict[str, Map],
    *,
    folds: int = 6,
    seed: int = 0,
    jobs: int = 1,
    progress: bool = True,
    front_end=None,
    predictions: bool = False,
    **crf_params,
) -> dict:
    """Cross-validate every front end on the same folds; the ``routekit compare --json`` result.

    ``front_end``: an estimator with ``fit`` / ``predict`` over token sequences (cloned per fold) or a function
    returning one, instead of ``CrfChunker(**crf_params)``.

    Returns ``{"folds", "seed", "instructions", "rows": [{"front_end", "exact", "overlap", "follow_through"}]}``;
    ``exact`` is None for the baseline, which marks no chunk boundaries. With ``predictions`` the result's
    ``predictions`` has one record per (front end, instruction): its ``front_end``, ``fold``, ``id``, ``map``, the
    ``end`` place its labelling reached (None when a chunk cannot execute) and the ``goal`` office.
    """
    missing = [i.id for i in instructions if i.map is None or i.start is None or i.goal is None]
    if missing:
        raise CorpusError(
            f"follow-through needs a map, start and goal; {len(missing)} instructions lack them (first: {missing[0]})"
        )
    if front_end is not None and crf_params:
        raise ParameterError(f"parameters {', '.join(sorted(crf_params))} apply to routekit's CRF, not to front_end=")
    factory = front_end_factory(front_end) if front_end is not None else None
    parts = fold_indices(len(instructions), folds, seed=seed)
    tasks = (delayed(decode_fold)(k, test, instructions, maps, crf_params, factory) for k, test in enumerate(parts))
    results = run_parallel(tasks, jobs=jobs, progress=progress, name="compare: fold")
    rows, records = [], []
    for front_end_row in [f for f in FRONT_ENDS if all(f in res for res in results)]:
        gold, pred, ok = [], [], 0
        for k, res in enumerate(results):
            for i, (tags, success), end in zip(res["test"], res[front_end_row], res["ends"][front_end_row]):
                gold.append(list(instructions[i].labels))
                pred.append(list(tags))
                ok += success
                inst = instructions[i]
                records.append(
                    {
                        "front_end": front_end_row,
                        "fold": k,
                        "id": inst.id,
                        "map": inst.map,
                        "end": end,
                        "goal": inst.goal,
                    }
                )
        rows.append(
            {
                "front_end": front_end_row,
                "exact": None if front_end_row == "baseline" else exact_match(gold, pred).to_json(),
                "overlap": overlap_match(gold, pred).to_json(),
                "follow_through": round(100.0 * ok / len(gold), 2),
            }
        )
    out = {"folds": len(parts), "seed": seed, "instructions": len(instructions), "rows": rows}
    return {**out, "predictions": records} if predictions else out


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
        lines.append(
            f"{row['front_end']:20} {prf(row['exact'])}   {prf(row['overlap'])}   {row['follow_through']:14.2f}"
        )
    lines.append("")
    lines.append("the paper (its 427 instructions; its CRFs row decodes with Algorithm 4.1):")
    for name, label in (("baseline", "Baseline"), ("crf", "CRFs")):
        row = PAPER_TABLE4[name]
        lines.append(f"{label:20} {prf(row['exact'])}   {prf(row['overlap'])}   {row['follow_through']:14.2f}")
    return "\n".join(lines)
