"""The global decoder carries to a floor it was never trained on: nothing in it names a region, an object instance
or a coordinate of one floor; no region but the start's shapes a place; the sum over alignments is exact; the
transfer proxy's folds never train on a route that shares a region with the test route; each half of the swapped
control is scored against its own goal (hand-made floors, seconds)."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import test_follow_stata as hand
from test_stata_decoder import _paths, floor_dir  # noqa: F401  (the hand-made floor: R1 leads to R2 and R3)

from routekit.backend.occupancy import write_carmen_map
from routekit.follow.stata.decoder import GlobalDecoder
from routekit.follow.stata.decoder_evaluation import evaluate_global
from routekit.follow.stata.environment import route_name, stata_environment
from routekit.follow.stata.grounding import landmark_columns, sdc_inputs
from routekit.follow.stata.marginal import expected_features, forward_backward, goal_gradient
from routekit.follow.stata.prepared import stata_folds
from routekit.follow.stata.protocol import StataProtocol
from routekit.follow.stata.space import decoder_space
from routekit.segment.stata import load_stata_floor


def _fitted(floor_dir, **params):
    env = stata_environment(floor_dir)
    space = decoder_space(env)
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations["gold"]
    dirs = floor.directions
    dec = GlobalDecoder(**params).fit(space, [(gold[i], dirs[i].start_region, dirs[i].goal_region) for i in gold])
    return env, space, floor, gold, dec


def test_forward_backward_equals_the_sum_over_every_path(floor_dir):  # noqa: F811
    """log Z, log Z_goal and each SDC's transition marginals against brute-force enumeration of the paths."""
    env = stata_environment(floor_dir)
    space = decoder_space(env)
    rng = np.random.default_rng(0)
    starts = space.states_at(space.place_nodes[0])
    K = 2
    scores = [rng.normal(size=len(space.src)) for _ in range(K)]
    final = space.state_place == 1
    paths = _paths(space, starts, K)
    totals = np.array([sum(scores[k][t] for k, t in enumerate(p)) for p in paths])
    ends_in = np.array([final[space.dst[p[-1]]] for p in paths])
    logz, logz_goal, mu, mu_goal = forward_backward(space, scores, starts, final)
    assert logz == pytest.approx(math.log(np.exp(totals).sum()))
    assert logz_goal == pytest.approx(math.log(np.exp(totals[ends_in]).sum()))
    for k in range(K):
        want = np.zeros(len(space.src))
        want_goal = np.zeros(len(space.src))
        for p, tot, ok in zip(paths, totals, ends_in):
            want[p[k]] += math.exp(tot - logz)
            if ok:
                want_goal[p[k]] += math.exp(tot - logz_goal)
        assert np.allclose(mu[k], want) and np.allclose(mu_goal[k], want_goal)


def test_goal_gradient_is_the_derivative_of_log_p_goal(floor_dir):  # noqa: F811
    """Expected features without phi equal phi's, and the gradient matches finite differences."""
    env, space, floor, gold, dec = _fitted(floor_dir, epochs=0, lexicon=False)
    d = floor.directions[0]
    inputs = sdc_inputs(gold[0])
    grs = dec._groundings(space, inputs, {}, {})
    rows = [dec._rows(x) for x in inputs]
    starts, final = dec.start_states(space, d.start_region), dec.goal_states(space, d.goal_region)

    def logp(W):
        return goal_gradient(space, dec.scores(space, inputs, weights=W, groundings=grs), grs, starts, final)

    W = dec.weights_.copy()
    value, grads = logp(W)
    mu = np.random.default_rng(2).random(len(space.src))
    for gr in grs:
        phi = np.hstack([space.G, landmark_columns(space, gr)])
        assert np.allclose(phi.T @ mu, expected_features(space, gr, mu))
    total = np.zeros_like(W)
    for r, g in zip(rows, grads):
        total[r] += g
    rng = np.random.default_rng(3)
    for _ in range(5):
        r, c = int(rng.integers(W.shape[0])), int(rng.integers(W.shape[1]))
        W2 = W.copy()
        W2[r, c] += 1e-6
        assert (logp(W2)[0] - value) / 1e-6 == pytest.approx(total[r, c], abs=1e-4)


def test_marginal_learning_raises_the_probability_of_the_goal(floor_dir):  # noqa: F811
    env, space, floor, gold, dec = _fitted(floor_dir, learner="marginal", epochs=3, rate=0.2, l2=0.1)
    lls = [h["log_likelihood"] for h in dec.history_ if h["stage"] == dec.history_[-1]["stage"]]
    assert lls[-1] > lls[0]
    # a larger L2 keeps the weights nearer the prior
    _, _, _, _, stiff = _fitted(floor_dir, learner="marginal", epochs=3, rate=0.2, l2=50.0)
    prior = dec.prior_decoder().weights_
    assert np.abs(stiff.weights_ - prior).sum() < np.abs(dec.weights_ - prior).sum()


def _without_regions(src, dst, keep: set[str]):
    import shutil

    shutil.copytree(src, dst)
    lines = (src / "map" / "regions.tag").read_text().splitlines()
    kept = [ln for ln in lines if ln.split()[0][4:] in keep]
    (dst / "map" / "regions.tag").write_text("\n".join(kept) + "\n")
    return dst


def test_removing_every_region_but_the_start_leaves_every_decode_unchanged(floor_dir, tmp_path):  # noqa: F811
    env, space, floor, gold, dec = _fitted(floor_dir, epochs=2)
    doc = dec.to_json()
    for start in sorted({d.start_region for d in floor.directions}):
        other = _without_regions(floor_dir, tmp_path / f"only-{start}", {start})
        env2 = stata_environment_map_only(other)
        space2 = decoder_space(env2)
        dec2 = GlobalDecoder.from_json(doc)
        for i, d in enumerate(floor.directions):
            if d.start_region != start:
                continue
            a = dec.decode(space, gold[i], start)
            b = dec2.decode(space2, gold[i], start)
            assert (a.end, a.segments, a.start_heading) == (b.end, b.segments, b.start_heading)
    # the regions no longer make places: the place graph the decoder reads has no region anchors
    assert not any(p.regions for p in space.places.places.values())


def stata_environment_map_only(path):
    """The environment of a floor directory whose routes may name regions it no longer lists (the directions are
    not read: only the map)."""
    import shutil

    (path / "directions.csv").unlink(missing_ok=True)
    shutil.rmtree(path / "annotations", ignore_errors=True)
    return stata_environment(path)


def _transformed(src, dst, *, shift=(37, 11)):
    """The floor rotated 90 degrees counter-clockwise and shifted by ``shift`` cells, every region renamed, the
    object lines in reverse order (new instance ids). Returns the point map (metres -> metres)."""
    import shutil

    shutil.copytree(src, dst)
    cells = hand.floor_cells()
    W, H = cells.shape
    dx, dy = shift
    rot = np.ones((H + dx, W + dy), dtype=np.float32)
    rot[dx:, dy:] = np.rot90(cells)  # new[i, j] = old[j, H - 1 - i]: (x, y) -> (H - 1 - y, x)
    write_carmen_map(dst / "map" / "occupancy.cmf.gz", rot, hand.RES)

    def cell(x, y):
        return H - 1 - y + dx, x + dy

    def retag(text, rename=lambda n: n):
        out = []
        for line in text.strip().splitlines():
            name, geom = line.split(" ", 1)
            kind, coords = geom.split(":", 1)
            pts = [tuple(float(v) for v in p.split(",")) for p in coords.strip(":").split(":")]
            new = ":".join(f"{a:g},{b:g}" for a, b in (cell(x, y) for x, y in pts))
            out.append(f"tag:{rename(name[4:])} {kind}:{new}:")
        return "\n".join(out) + "\n"

    names = {f"R{k}": f"Zone{k}X" for k in range(1, 4)}
    (dst / "map" / "regions.tag").write_text(retag(hand.REGIONS, names.get))
    objects = retag(hand.OBJECTS).splitlines()
    (dst / "map" / "objects.tag").write_text("\n".join(reversed(objects)) + "\n")
    res = hand.RES

    def point(x, y):
        i, j = cell(x / res, y / res)
        return i * res, j * res

    return names, point


def test_translating_rotating_and_renaming_a_floor_gives_the_same_decode(floor_dir, tmp_path):  # noqa: F811
    env, space, floor, gold, dec = _fitted(floor_dir, epochs=2)
    names, point = _transformed(floor_dir, tmp_path / "turned")
    env2 = stata_environment_map_only(tmp_path / "turned")
    space2 = decoder_space(env2)
    dec2 = GlobalDecoder.from_json(dec.to_json())
    for i, d in enumerate(floor.directions):
        a = dec.decode(space, gold[i], d.start_region)
        b = dec2.decode(space2, gold[i], names[d.start_region])
        assert len(a.segments) == len(b.segments)
        ax, ay = point(*env.position(a.end))
        bx, by = env2.position(b.end)
        assert math.hypot(ax - bx, ay - by) <= 1.6, (i, a.end, b.end)  # one roadmap spacing
        assert [len(s) == 1 for s in a.segments] == [len(s) == 1 for s in b.segments]


def test_no_stored_parameter_names_a_region_an_instance_or_a_coordinate(floor_dir):  # noqa: F811
    env, space, floor, gold, dec = _fitted(floor_dir, epochs=2)
    text = json.dumps(dec.to_json())
    for name in env.floor.regions:
        assert f'"{name}"' not in text and f"{name}-" not in text
    for key in itertools.chain(dec.vocabulary_, (w for w, _ in dec.lexicon_)):
        assert key not in env.floor.regions
    labels = {t.name.lower() for t in env.floor.objects}
    assert dec.lexicon_ and all(t in labels for _, t in dec.lexicon_)  # words against labels, not instances
    assert "fitted_on" not in dec.to_json()


def test_unseen_regions_folds_never_train_on_a_route_sharing_a_region(floor_dir):  # noqa: F811
    data = stata_folds(floor_dir, sdc_folds=3, progress=False)
    dirs = data.floor.directions
    folds = data.folds(StataProtocol.UNSEEN_REGIONS)
    loro = {n: tr for n, tr, _ in data.folds(StataProtocol.LEAVE_ONE_ROUTE_OUT)}
    assert sorted(n for n, _, _ in folds) == sorted({route_name(d) for d in dirs})
    for name, tr, te in folds:
        regions = {dirs[i].start_region for i in te} | {dirs[i].goal_region for i in te}
        assert {route_name(dirs[i]) for i in te} == {name}
        assert all(not ({dirs[i].start_region, dirs[i].goal_region} & regions) for i in tr)
        assert set(tr) <= set(loro[name])  # never more than leave-one-route-out trains on
    # on this floor every route shares a region with another: R1-R2 and R1-R3 share R1, R3-R2 and R1-R2 share R2
    assert all(len(tr) < len(loro[n]) for n, tr, _ in folds)


def test_each_half_of_the_swapped_control_is_scored_against_its_own_goal(floor_dir):  # noqa: F811
    data = stata_folds(floor_dir, sdc_folds=3, progress=False)
    out = evaluate_global(
        data,
        protocol="leave-one-route-out",
        progress=False,
        predictions=True,
        receding=False,
        decoder_params={"epoch_candidates": (0,)},
    )
    env, floor = data.env, data.floor
    preds = out["predictions"]
    rows = {r["config"]: r for r in out["rows"]}
    for row in ("global-decoder", "global-decoder+gold-sdcs", "global-decoder+prior"):
        sw = [p for p in preds if p["swapped:" + row] is not None]
        assert sw
        for p in sw:  # the pair shares the start and differs in the goal
            a, b = floor.directions[p["id"]], floor.directions[p["partner"]]
            assert a.start_region == b.start_region and a.goal_region != b.goal_region
            assert p["partner_goal"] == b.goal_region
        own = [env.region_distance(floor.directions[p["id"]].goal_region, p["swapped:" + row]) <= 5 for p in sw]
        theirs = [env.region_distance(p["partner_goal"], p["swapped:" + row]) <= 5 for p in sw]
        assert rows[row]["swapped_words_success"] == round(100 * float(np.mean(own)), 2)
        assert rows[row]["swapped_words_partner_goal"] == round(100 * float(np.mean(theirs)), 2)
    assert rows["random-destination"]["swapped_words_partner_goal"] is None
