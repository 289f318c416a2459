"""Error analysis of ``crf+grounded`` paragraph failures (docs/sail.md, "Error analysis"): for each failing
paragraph, the first sentence whose end place differs from the human path's sentence end, put in one category; 30
drawn with ``random.seed(7)``. Same folds, training and search as ``routekit sail eval --task paragraph`` (start heading
unknown). Usage: ``python tests/benchmarks/sail_paragraph_failures.py OUT.json`` (needs ../shared/data/sail).
"""

import json
import random
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from routekit.backend import sail_eval as se
from routekit.backend.crf_scores import crf_arrays
from routekit.backend.decoding import LabelStructure, PoseTable
from routekit.backend.sail import SAIL_MAPS, go, load_sail_maps, read_sail_examples
from routekit.backend.sail_lexicon import learn_lexicon
from routekit.segment.crf import CrfChunker
from routekit.segment.labels import chunk_labels

D = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "sail"


def traced(item, feats, arrays, floor, table, starts, lexicon, reranker):
    beam = [(0.0, [], start, []) for start in starts]
    for tokens, f in zip(item.sentences, feats):
        grown = []
        for total, labels, pose, ends in beam:
            cands = se._candidates(tokens, f, arrays, floor, table, pose, lexicon)
            if not cands:
                continue
            scores = reranker.score(np.array([x for _, _, x in cands]))
            grown.extend(
                (total + float(sc), labels + [chunk_labels(tags)], end, ends + [end])
                for (tags, end, _), sc in zip(cands, scores)
            )
        if not grown:
            return beam[0][0], None, []
        grown.sort(key=lambda e: -e[0])
        beam, seen = [], set()
        for e in grown:
            if e[2] not in seen and (se.BEAM is None or len(beam) < se.BEAM):
                seen.add(e[2])
                beam.append(e)
    return beam[0][1], beam[0][2], beam[0][3]


def alone(tokens, f, arrays, floor, table, start, lexicon, reranker):
    cands = se._candidates(tokens, f, arrays, floor, table, start, lexicon)
    if not cands:
        return None, None
    scores = reranker.score(np.array([x for _, _, x in cands]))
    i = int(np.argmax(scores))
    return cands[i][1], chunk_labels(cands[i][0])


def run(m, sentences, paragraphs, maps):
    train = [e for e in sentences if e.tags and e.map != m]
    model = CrfChunker().fit([e.sequence() for e in train], [list(e.tags) for e in train])
    arrays = crf_arrays(model)
    floor = maps[m]
    table = PoseTable(lambda l, p: go(l, p, floor), LabelStructure.of(arrays.labels).actions)
    lexicon = learn_lexicon(train, maps)
    rr = se._grounded_training(train, maps, CrfChunker, "unknown", lexicon)
    items, _ = se.data_segmentation([p for p in paragraphs if p.map == m], [s for s in sentences if s.map == m])
    own = {}
    for s in sentences:
        p, _, k = s.id.partition("-")
        own.setdefault(p, []).append((int(k), s))
    out = []
    for it in items:
        starts = se.start_poses(it.path, "unknown")
        feats = [model.features(list(s)) for s in it.sentences]
        labels, end, ends = traced(it, feats, arrays, floor, table, starts, lexicon, rr)
        if se.succeeds(end, it.path, "place"):
            continue
        sents = [s for _, s in sorted(own.get(it.id, []), key=lambda t: t[0])]
        rec = {"id": it.id, "map": m, "n": len(sents)}
        if not sents:
            rec["cat"] = "no sentences"
            out.append(rec)
            continue
        if end is None or len(ends) < len(sents):
            rec["cat"] = "no legal path"
            out.append(rec)
            continue
        k = next((i for i, (e, s) in enumerate(zip(ends, sents)) if e.place != "{},{}".format(*s.path[-1][:2])), None)
        if k is None:
            rec["cat"] = "every sentence end right, paragraph path ends elsewhere"
            out.append(rec)
            continue
        s = sents[k]
        rec.update(k=k + 1, sid=s.id, text=s.text, gold=list(s.labels), got=labels[k])
        true_start = se.start_poses(s.path, "given")
        a_end, a_lab = alone(s.tokens, feats[k], arrays, floor, table, true_start[0], lexicon, rr)
        rec["alone_from_true_pose_ok_place"] = se.succeeds(a_end, s.path, "place")
        rec["alone_labels"] = a_lab
        moves = len({(x, y) for x, y, _ in s.path}) > 1
        rec["gold_moves"] = moves
        rec["entry_heading_right"] = None if k == 0 else ends[k - 1].heading == true_start[0].heading
        if not rec["alone_from_true_pose_ok_place"]:
            rec["cat"] = (
                "descriptive: gold stays, decoder moves" if not moves else "sentence fails alone from the true pose"
            )
        elif k == 0:
            rec["cat"] = "first sentence: right alone from the true heading, wrong start heading chosen"
        elif not rec["entry_heading_right"]:
            rec["cat"] = "compounding: previous sentence left the wrong heading"
        else:
            rec["cat"] = "right alone from the same pose, the paragraph's total score chose another"
        out.append(rec)
    return out


if __name__ == "__main__":
    maps = load_sail_maps(D)
    sentences = read_sail_examples(D / "SingleSentence.xml", maps)
    paragraphs = read_sail_examples(D / "Paragraph.xml", maps)
    res = Parallel(n_jobs=2)(delayed(run)(m, sentences, paragraphs, maps) for m in SAIL_MAPS)
    fails = [r for rr in res for r in rr]
    json.dump(fails, open(sys.argv[1], "w"), indent=1, default=str)
    print(len(fails), "failures")
    print(Counter(r["cat"] for r in fails).most_common())
    random.seed(7)
    sample = random.sample(fails, 30)
    print(Counter(r["cat"] for r in sample).most_common())
    for r in sample:
        print(
            r["id"],
            r.get("sid"),
            r["cat"],
            "|",
            r.get("text", "")[:110],
            "| gold",
            r.get("gold"),
            "got",
            r.get("got"),
            "alone",
            r.get("alone_labels"),
        )
