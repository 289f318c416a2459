"""The global decoder over a known Stata-style floor: exact Viterbi and k-best against brute force, the fast scores
against phi, learning from training directions only (recording stand-ins), the criteria recomputed from positions,
the swapped-words pairs, and the protocol end to end on a hand-made floor."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import test_follow_stata as hand

from routekit.backend.stata.places import place_graph
from routekit.follow.stata.criteria import criteria, score_ends
from routekit.follow.stata.decoder import GlobalDecoder
from routekit.follow.stata.decoder_evaluation import evaluate_global
from routekit.follow.stata.environment import route_name, stata_environment
from routekit.follow.stata.feature_names import FEATURES
from routekit.follow.stata.grounding import grounding, sdc_inputs, transition_features, transition_scores
from routekit.follow.stata.lexicon import learn_lexicon
from routekit.follow.stata.prepared import stata_folds
from routekit.follow.stata.protocol import StataProtocol
from routekit.follow.stata.space import decoder_space
from routekit.follow.stata.swapped_words import swapped_pairs
from routekit.follow.stata.viterbi import kbest, viterbi
from routekit.segment.plumbing.cli import main
from routekit.segment.sdc_tagger import SdcTagger
from routekit.segment.stata import load_stata_floor

ROUTES = ("R1 to R2", "R3 to R2", "R1 to R3")
TEXTS = {
    **hand.TEXTS,
    "R1 to R3": (
        "{w} down the hall past the door to the trash.",
        [("{w}", "down", "the hall"), ("", "past", "the door"), ("", "to", "the trash")],
    ),
}


@pytest.fixture
def floor_dir(tmp_path, monkeypatch):
    """The hand-made floor of test_follow_stata with a third route, so that a start region leads to two goals."""
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(hand, "ROUTES", ROUTES)
    monkeypatch.setattr(hand, "TEXTS", TEXTS)
    return hand.make_floor(tmp_path / "floor")


@pytest.fixture
def space(floor_dir):
    return decoder_space(stata_environment(floor_dir))


def _paths(space, starts, K):
    """Every sequence of K transitions that chains from a start state (brute force)."""
    out = []
    by_src = {}
    for t, s in enumerate(space.src):
        by_src.setdefault(int(s), []).append(t)

    def extend(prefix, state):
        if len(prefix) == K:
            out.append(tuple(prefix))
            return
        for t in by_src.get(state, []):
            extend(prefix + [t], int(space.dst[t]))

    for s in starts:
        extend([], int(s))
    return out


def test_place_graph_names_doors_intersections_and_ends(floor_dir):
    env = stata_environment(floor_dir)
    pg = place_graph(env.floor)
    kinds = {p.kind for p in pg.places.values()}
    assert {"door", "end"} <= kinds
    assert sorted(r for p in pg.places.values() for r in p.regions) == sorted(env.floor.regions)
    door = next(k for k, t in enumerate(env.floor.objects) if t.name == "door")
    assert door in pg.door_node  # the door object is a place the language can name
    node = pg.door_node[door]
    assert abs(env.position(node)[0] - 15.0) < 1.6
    # the closet's doorway makes a T-junction at x = 8 m; the corridor's ends are dead ends
    inter = [p for p in pg.places.values() if p.intersection]
    assert inter and all(p.y < 3.0 for p in inter)
    assert pg.segments.number_of_edges() >= len(pg.places) - 1


def test_viterbi_and_kbest_equal_brute_force(space):
    rng = np.random.default_rng(0)
    starts = space.states_at(space.place_nodes[0])
    K = 2
    scores = [rng.normal(size=len(space.src)) for _ in range(K)]
    paths = _paths(space, starts, K)
    assert 10 < len(paths) < 2_000_000
    totals = np.array([sum(scores[k][t] for k, t in enumerate(p)) for p in paths])
    best = viterbi(space, scores, starts)
    assert best.transitions == paths[int(np.argmax(totals))]
    assert best.score == pytest.approx(totals.max())
    top = kbest(space, scores, starts, 5)
    assert [round(d.score, 9) for d in top] == [round(x, 9) for x in np.sort(totals)[::-1][:5]]
    assert top[0].transitions == best.transitions
    # with the end restricted to one place's states
    final = space.state_place == len(space.place_nodes) - 1
    ok = [j for j, p in enumerate(paths) if final[space.dst[p[-1]]]]
    constrained = viterbi(space, scores, starts, final=final)
    assert constrained.transitions == paths[ok[int(np.argmax(totals[ok]))]]
    assert [round(d.score, 9) for d in kbest(space, scores, starts, 3, final=final)] == [
        round(x, 9) for x in np.sort(totals[ok])[::-1][:3]
    ]


def test_fast_scores_equal_phi_times_weights(space, floor_dir):
    floor = load_stata_floor(floor_dir)
    sdcs = floor.annotations["gold"][0]
    sim = GlobalDecoder._similarity()
    rng = np.random.default_rng(1)
    for inp in sdc_inputs(sdcs):
        u = rng.normal(size=len(FEATURES))
        phi = transition_features(space, inp, similarity=sim, lexicon={("sofa", "sofa"): 1.0})
        gr = grounding(space, inp, similarity=sim, lexicon={("sofa", "sofa"): 1.0})
        assert np.allclose(phi @ u, transition_scores(space, gr, u))


def test_segments_chain_and_start_at_the_start_region(space, floor_dir):
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations["gold"]
    dirs = floor.directions
    dec = GlobalDecoder(epochs=2).fit(space, [(gold[i], dirs[i].start_region, dirs[i].goal_region) for i in gold])
    assert dec.weights_.shape == (1 + len(dec.vocabulary_), len(FEATURES))
    d = dec.decode(space, gold[0], dirs[0].start_region)
    assert len(d.segments) == len(gold[0])
    assert space.env.floor.regions[dirs[0].start_region].shape.covers(
        __import__("shapely").geometry.Point(*space.env.position(d.start))
    )
    here = d.start
    for seg in d.segments:
        assert seg[0] == here  # each SDC's segment starts where the last ended
        here = seg[-1]
    assert here == d.end
    assert len(dec.decode(space, gold[0], dirs[0].start_region, k=3)) == 3


def test_lexicon_counts_cooccurrence_not_frequency():
    pairs = [(["couch"], ["sofa", "door"])] * 3 + [(["exit"], ["door"])] * 3 + [(["couch"], ["door"])]
    lex = learn_lexicon(pairs)
    assert lex[("couch", "sofa")] > 0
    assert ("couch", "door") not in lex  # the door is seen everywhere: no association


def _polygon_distance(poly, p):
    """Distance from a point to a polygon (0 inside): ray casting and segment distances, no shapely."""
    x, y = p
    inside = False
    n = len(poly)
    best = np.inf
    for k in range(n):
        (x1, y1), (x2, y2) = poly[k], poly[(k + 1) % n]
        if (y1 > y) != (y2 > y) and x < (x2 - x1) * (y - y1) / (y2 - y1) + x1:
            inside = not inside
        d = np.array([x2 - x1, y2 - y1])
        t = np.clip(np.dot([x - x1, y - y1], d) / max(np.dot(d, d), 1e-12), 0, 1)
        best = min(best, float(np.hypot(x - (x1 + t * d[0]), y - (y1 + t * d[1]))))
    return 0.0 if inside else best


def test_criteria_recomputed_from_positions(floor_dir):
    env = stata_environment(floor_dir)
    for goal in ("R1", "R2", "R3"):
        tag = env.floor.regions[goal]
        poly = [tuple(c * hand.RES) for c in tag.cells]
        cx, cy = np.mean(poly, axis=0)  # a rectangle's centroid is its vertices' mean
        for node in env.nodes[::5]:
            p = tuple(env.position(node))
            err = _polygon_distance(poly, p)
            got = criteria(env, goal, node)
            assert got["error"] == pytest.approx(err, abs=1e-6)
            assert got["success"] == (err <= 5.0)
            assert got["inside_region"] == (err == 0.0)
            assert got["within_10m"] == (err <= 10.0) and got["within_15m"] == (err <= 15.0)
            assert got["success_centroid"] == (np.hypot(p[0] - cx, p[1] - cy) <= 5.0)
    far = max(env.nodes, key=lambda n: env.position(n)[0])
    near = min(env.nodes, key=lambda n: env.position(n)[0])
    row = score_ends(env, ["R1", "R1"], [near, far])
    assert row["success"] == 50.0 and row["n"] == 2  # success reads the goal: one end there, one 25 m away


def test_swapped_pairs_keep_the_start_and_change_the_goal(floor_dir):
    floor = load_stata_floor(floor_dir)
    pairs = swapped_pairs(floor, range(len(floor.directions)))
    assert pairs
    for i, j in pairs.items():
        a, b = floor.directions[i], floor.directions[j]
        assert a.goal_region != b.goal_region
        if a.start_region == "R1":  # R1 leads to R2 and R3: the partner leaves from R1 too, same subject
            assert b.start_region == "R1" and b.subject == a.subject


class _RecordingTagger(SdcTagger):
    seen: list = []

    def fit(self, token_lists, sdcs):
        type(self).seen.append([" ".join(t) for t in token_lists])
        return super().fit(token_lists, sdcs)


def test_leave_one_route_out_never_trains_on_the_held_out_route(floor_dir, monkeypatch):
    """Recording stand-ins for the decoder's fit and the tagger: no held-out route's direction reaches either."""
    fits = []
    original = GlobalDecoder.fit

    def recording_fit(self, space, directions):
        fits.append([(a, b) for _, a, b in directions])
        return original(self, space, directions)

    monkeypatch.setattr(GlobalDecoder, "fit", recording_fit)
    _RecordingTagger.seen = []
    data = stata_folds(floor_dir, sdc_folds=3, progress=False)
    folds = data.folds(StataProtocol.LEAVE_ONE_ROUTE_OUT)
    assert sorted(name for name, _, _ in folds) == sorted({route_name(d) for d in data.floor.directions})
    out = evaluate_global(
        data,
        protocol="leave-one-route-out",
        progress=False,
        tagger_factory=_RecordingTagger,
        decoder_params={"epoch_candidates": (0, 1)},
    )
    from routekit.follow.stata.training import L2_CANDIDATES

    # passes and L2 strength chosen together (the marginal learner): every pair scored inside, the choice recorded
    assert all(
        set(f["inner_selection"]["inner_success"]) == {f"{e}@{l2:g}" for e in (0, 1) for l2 in L2_CANDIDATES}
        and f["inner_selection"]["l2"] in L2_CANDIDATES
        for f in out["folds"]
    )
    dirs = data.floor.directions
    # per fold (run in order here): the inner selection's fits (one per group of training routes) and the final one
    per_fold = len(fits) // len(folds)  # two groups per L2 strength, then the final fit
    assert per_fold == 2 * len(L2_CANDIDATES) + 1 and len(fits) == per_fold * len(folds)
    assert len(_RecordingTagger.seen) == len(folds)
    for k, ((name, tr, te), texts) in enumerate(zip(folds, _RecordingTagger.seen)):
        held = {(dirs[i].start_region, dirs[i].goal_region) for i in te}
        allowed = {(dirs[i].start_region, dirs[i].goal_region) for i in tr}
        for routes in fits[k * per_fold : (k + 1) * per_fold]:
            assert not held & set(routes) and set(routes) <= allowed, name
        assert len(fits[(k + 1) * per_fold - 1]) == len(tr)  # the final fit reads the whole training part
        assert not {dirs[i].text for i in te} & set(texts) and not {" ".join(dirs[i].tokens) for i in te} & set(texts)
        assert set(tr).isdisjoint(te)
    rows = {r["config"]: r for r in out["rows"]}
    assert rows["global-decoder"]["n"] == len(dirs)
    # every decoder row follows the swapped control (the gold row with the partner's gold SDCs); random has none
    assert rows["global-decoder+gold-sdcs"]["swapped_words_success"] is not None
    assert rows["global-decoder+prior"]["swapped_words_partner_goal"] is not None
    assert rows["random-destination"]["swapped_words_success"] is None
    for key in ("success", "success_centroid", "inside_region", "within_10m", "within_15m", "mean_error_m"):
        assert key in rows["global-decoder"]


def test_policy_eval_leave_one_route_out_and_decode_cli(floor_dir, tmp_path, capsys):
    preds = tmp_path / "pred.jsonl"
    assert (
        main(
            [
                "policy",
                "eval",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--protocol",
                "leave-one-route-out",
                "--predictions",
                str(preds),
                "--json",
                "--quiet",
            ]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    assert result["protocol_name"] == "leave-one-route-out"
    configs = [r["config"] for r in result["rows"]]
    assert {"global-decoder", "global-decoder+gold-sdcs", "random-destination"} <= set(configs)
    lines = [json.loads(x) for x in preds.read_text().splitlines()]
    assert len(lines) == result["rows"][configs.index("global-decoder")]["n"]
    # rescored from the predictions file alone, the row's success is the same
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    ok = [env.region_distance(floor.directions[p["id"]].goal_region, p["global-decoder"]) <= 5.0 for p in lines]
    assert round(100 * np.mean(ok), 2) == result["rows"][configs.index("global-decoder")]["success"]
    png = tmp_path / "decoded.png"
    assert (
        main(
            [
                "policy",
                "decode",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--direction",
                "0",
                "-o",
                str(png),
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert png.stat().st_size > 10_000 and out["route"] == "R1-R2" and len(out["segments"]) == 4


DOCS = hand.ROOT / "docs" / "stata-decoder.md"
LORO = hand.ROOT / "notebooks" / "policy_results" / "stata_loro.json"
START = hand.ROOT / "notebooks" / "policy_results" / "stata.json"
_KEYS = (
    "success",
    "within_10m",
    "within_15m",
    "success_centroid",
    "inside_region",
    "mean_error_m",
    "n",
    "swapped_words_success",
)


def _table(path, marker: str) -> dict:
    """Rows of the first markdown table after ``marker``: first cell (up to " (") -> the other cells."""
    text = path.read_text()
    start = text.index(marker)
    block = text[start : text.index("\n\n", text.index("|---", start))]
    rows = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) > 1 and re.fullmatch(r"[\d.]+", cells[1]):
            rows[cells[0].split(" (")[0]] = cells[1:]
    return rows


def _saved_rows(path) -> dict:
    saved = json.loads(path.read_text())
    assert saved["command"].startswith("routekit policy eval --env stata")
    return {r["config"]: r for r in saved["result"]["rows"]}


def _cells(row) -> list[str]:
    return ["-" if row.get(k) is None else f"{row[k]:.2f}" if k != "n" else str(row[k]) for k in _KEYS]


@pytest.mark.parametrize("marker,path", [("**Leave-one-route-out**", LORO), ("**Start split**", START)])
def test_docs_decoder_tables_are_the_saved_command_output(marker, path):
    docs = _table(DOCS, marker)
    saved = _saved_rows(path)
    assert docs and set(docs) <= set(saved)
    for config, cells in docs.items():
        assert cells[: len(_KEYS)] == _cells(saved[config]), config


def test_docs_blind_and_design_route_figures_are_the_saved_per_route_output():
    """The docs' split of leave-one-route-out into the five design routes (the start split's training routes) and
    the other five is pooled from the saved per-route figures."""
    saved = json.loads(LORO.read_text())["result"]
    design = set(json.loads(START.read_text())["result"]["split"]["train_starts"])
    text = DOCS.read_text()
    for row, blind_text, design_text in (
        ("global-decoder", "**21.33 %**", "28.00 %"),
        ("global-decoder+gold-sdcs", "16.00 %", "25.34 %"),
    ):
        per = saved["per_route"][row]

        def pooled(keep):
            rs = [r for r in per if keep(r.split("-")[0] in design)]
            return round(sum(per[r]["success"] * per[r]["n"] for r in rs) / sum(per[r]["n"] for r in rs), 2)

        assert f"{pooled(lambda d: not d):.2f}" in blind_text and f"{pooled(lambda d: d):.2f}" in design_text
        assert blind_text in text and design_text in text
