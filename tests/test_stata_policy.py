"""The Stata policy SDC by SDC: the expert's sub-goals from the global decoder's alignment (training directions
only), the expert alone under the policy's decision limits, per-SDC motion on a hand-made floor, and the
receding-horizon row reading nothing it has not perceived (a recording environment and a renamed unseen floor)."""

from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import test_follow_stata as hand
from conftest import shared_data
from test_stata_decoder import floor_dir  # noqa: F401  (the hand-made floor with a third route)

from routekit.backend.maps import Pose
from routekit.follow.features import FeatureSpace
from routekit.follow.rollout import follow_dir
from routekit.follow.stata import decoder as stata_decoder
from routekit.follow.stata import decoder_evaluation, planner, protocol, receding, space_cache, swapped_words
from routekit.follow.stata.decoder import GlobalDecoder, goal_alignment
from routekit.follow.stata.environment import route_name, stata_environment
from routekit.follow.stata.evaluation import evaluate_stata
from routekit.follow.stata.expert_reach import expert_reach
from routekit.follow.stata.planner import decoder_episodes
from routekit.follow.stata.prepared import stata_folds
from routekit.follow.stata.receding import follow_receding, learned_unknown_cost
from routekit.follow.stata.space import decoder_space
from routekit.segment.plumbing.cli import main
from routekit.segment.stata import gold_annotator, load_stata_floor


def _fitted(floor_dir, train=None):
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    gold = floor.annotations[gold_annotator(floor)]
    space = decoder_space(env)
    train = sorted(gold) if train is None else train
    dec = GlobalDecoder(epochs=1).fit(
        space, [(gold[i], floor.directions[i].start_region, floor.directions[i].goal_region) for i in train]
    )
    return env, floor, gold, space, dec


def test_decoder_subgoals_end_in_the_goal_and_the_expert_reaches_every_one(floor_dir):
    env, floor, gold, space, dec = _fitted(floor_dir)
    eps = decoder_episodes(env, floor, gold, sorted(gold), dec, space)
    assert len(eps) == len(gold)
    for ep in eps:
        assert len(ep.subgoals) == len(ep.sdcs) and not ep.units
        assert env.region_distance(ep.goal, ep.subgoals[-1].place) <= env.success_radius  # the goal alignment
        assert all(env.is_target(g.place) for g in ep.subgoals)  # places the policy's path actions may end at
    reach = expert_reach(env, eps, max_steps=250, max_sdc_steps=8)
    assert reach["subgoals"] == 100.0 and reach["goal"] == 100.0
    # the same expert with one decision per SDC cannot both move and STOP: the report must see it
    assert expert_reach(env, eps, max_steps=250, max_sdc_steps=1)["subgoals"] < 100.0


def test_expert_rollout_moves_sdc_by_sdc(floor_dir):
    """Per-SDC motion: with the decoder's sub-goals the expert's moves fall under several SDCs, not all under the
    last (as with the goal-only expert), and each SDC ends at its own sub-goal."""
    env, floor, gold, space, dec = _fitted(floor_dir)
    moving = []
    for ep in decoder_episodes(env, floor, gold, sorted(gold), dec, space):
        trace = follow_dir(env, ep, FeatureSpace(), lambda B, a, actions, e: e, label=True, max_steps=250)
        stops = [s for s in trace.steps if s.action.is_stop]
        assert [s.action.end.place for s in stops] == [g.place for g in ep.subgoals]
        moving.append(len({s.sdc for s in trace.steps if len(s.action.move) > 1}))
    assert max(moving) >= 2


def test_fold_subgoals_come_from_a_decoder_of_the_folds_training_directions(floor_dir, monkeypatch):
    calls = []
    original = planner.decoder_episodes

    def recording(env, floor, gold, indices, decoder, space, **kw):
        calls.append((list(indices), decoder.fitted_on_))
        return original(env, floor, gold, indices, decoder, space, **kw)

    monkeypatch.setattr(planner, "decoder_episodes", recording)
    data = stata_folds(floor_dir, sdc_folds=3, progress=False, cuts="decoder")
    result = evaluate_stata(
        floor_dir,
        prepared=data,
        rounds=1,
        configs=["complete", "random-destination"],
        protocol="leave-one-route-out",
        splits=0,
        progress=False,
        decoder_params={"epoch_candidates": (0,)},
    )
    dirs = data.floor.directions
    folds = data.folds(protocol.StataProtocol.LEAVE_ONE_ROUTE_OUT)
    assert len(calls) == len(folds)
    for (_name, tr, te), (indices, fitted_on) in zip(folds, calls):
        held = {(dirs[i].start_region, dirs[i].goal_region) for i in te}
        assert sorted(indices) == sorted(tr) and set(indices).isdisjoint(te)
        assert len(fitted_on) == len(tr) and not held & set(fitted_on)
    assert result["expert_alone"]["n"] == sum(len(tr) for _, tr, _ in folds)
    row = {r["config"]: r for r in result["rows"]}["complete"]
    assert "own_training_success" in row and row["n"] == len(dirs)


def test_start_split_decoder_rows_beside_the_policies_are_the_decoders_own(floor_dir):
    """On one fold the decoder rows run as one more task of the policy batch (longest task first): the rows are
    those of :func:`evaluate_global` run on its own, and one worker or two print the same table."""
    data = stata_folds(floor_dir, sdc_folds=3, progress=False, cuts="decoder")
    params = {
        "prepared": data,
        "rounds": 1,
        "configs": ["random-destination", "supervised", "global-decoder"],
        "splits": 0,
        "progress": False,
        "decoder_params": {"epoch_candidates": (0,)},
    }
    one = evaluate_stata(floor_dir, jobs=1, **params)
    two = evaluate_stata(floor_dir, jobs=2, **params)
    assert one["rows"] == two["rows"]
    assert [r["config"] for r in one["rows"]] == [
        "random-destination",
        "supervised",
        "global-decoder",
        "global-decoder+gold-sdcs",
        "global-decoder+prior",
    ]
    alone = decoder_evaluation.evaluate_global(
        data, progress=False, decoder_params={"epoch_candidates": (0,)}, receding=False
    )
    expected = {r["config"]: r for r in alone["rows"]}["global-decoder"]
    got = {r["config"]: r for r in one["rows"]}["global-decoder"]
    assert {k: got[k] for k in expected if k != "per_route"} == {k: v for k, v in expected.items() if k != "per_route"}


class _Recording:
    """Wraps an environment: remembers every node and object perceived, in order."""

    def __init__(self, env):
        self.env = env
        self.places, self.objects = set(), set()

    def __getattr__(self, name):
        return getattr(self.env, name)

    def perceive(self, pose):
        obs = self.env.perceive(pose)
        self.places |= obs.places
        self.objects |= obs.objects
        return obs


def test_receding_horizon_reads_only_what_it_has_perceived(floor_dir, monkeypatch):
    env, floor, gold, space, dec = _fitted(floor_dir)
    rec = _Recording(env)
    index = list(env.graph)
    masks, grounded = [], []
    original_mask, original_grounding = receding.perceived_transitions, receding.grounding

    def mask(space_, known):
        out = original_mask(space_, known)
        # every transition the planner may use lies on perceived roadmap nodes
        for t in np.flatnonzero(out):
            assert set(space_.path_of(int(t))) <= rec.places, space_.path_of(int(t))
        assert {index[j] for j in np.flatnonzero(known)} <= rec.places
        masks.append(int(out.sum()))
        return out

    def ground(space_, inp, *, objects=None, **kw):
        assert objects is not None and set(np.flatnonzero(objects)) <= rec.objects
        grounded.append(inp.landmark)
        return original_grounding(space_, inp, objects=objects, **kw)

    monkeypatch.setattr(receding, "perceived_transitions", mask)
    monkeypatch.setattr(receding, "grounding", ground)
    for i in sorted(gold):
        d = floor.directions[i]
        trace = follow_receding(rec, space, dec, gold[i], d.start_region, unknown_cost=1.0)
        assert set(trace.route) <= rec.places and len(trace.sdc_ends) == len(gold[i])
        assert trace.route[0] == space.place_of_state(int(dec.start_states(space, d.start_region)[0]))
        # the route is walked edge by edge
        assert all(env.graph.has_edge(a, b) for a, b in zip(trace.route, trace.route[1:]))
    assert masks and grounded


def test_receding_horizon_ignores_renamed_unseen_objects():
    """Rename every object the rollout never perceived to the direction's own landmark words: a follower that
    reads only what it perceived decodes the same route."""
    data_dir = shared_data("stata8")
    env = stata_environment(data_dir)
    floor = load_stata_floor(data_dir)
    gold = floor.annotations[gold_annotator(floor)]
    space = space_cache.space_of(env)
    train = [i for i in sorted(gold) if route_name(floor.directions[i]) != route_name(floor.directions[0])][:40]
    dec = GlobalDecoder(epochs=0, lexicon=False).fit(
        space, [(gold[i], floor.directions[i].start_region, floor.directions[i].goal_region) for i in train]
    )
    for i in (0, 20):
        d = floor.directions[i]
        before = follow_receding(env, space, dec, gold[i], d.start_region, unknown_cost=1.0)
        words = [w for s in gold[i] if s.landmark is not None for w in s.landmark.text.split()] or ["door"]
        names = tuple(" ".join(words) if k not in before.objects else n for k, n in enumerate(space.object_names))
        assert names != space.object_names
        after = follow_receding(env, replace(space, object_names=names), dec, gold[i], d.start_region, unknown_cost=1.0)
        assert after.route == before.route and after.sdc_ends == before.sdc_ends


def test_learned_unknown_cost_reads_training_directions_only(floor_dir, monkeypatch):
    env, floor, gold, space, dec = _fitted(floor_dir)
    train = [i for i in sorted(gold) if floor.directions[i].goal_region != "R3"]
    seen = []
    original = stata_decoder.goal_alignment

    def recording(decoder, space_, sdcs, a, b):
        seen.append((a, b))
        return original(decoder, space_, sdcs, a, b)

    monkeypatch.setattr(stata_decoder, "goal_alignment", recording)
    learned_unknown_cost(dec, space, floor, gold, train)
    assert len(seen) == len(train) and all(b != "R3" for _, b in seen)


def test_planner_features_read_only_the_policys_map(floor_dir, monkeypatch):
    """The policy's decoder features come from a plan over its semantic map: every transition the planner may use
    lies on places the rollout perceived; the advice marks the actions ending at one place."""
    from routekit.follow.features import BASE_NAMES
    from routekit.follow.stata.planner import DecoderPlanner, with_planner

    env, floor, gold, space, dec = _fitted(floor_dir)
    rec = _Recording(with_planner(env, DecoderPlanner(space, dec, 1.0)))
    original = planner.perceived_transitions

    def mask(space_, known):
        out = original(space_, known)
        for t in np.flatnonzero(out):
            assert set(space_.path_of(int(t))) <= rec.places
        return out

    monkeypatch.setattr(planner, "perceived_transitions", mask)
    seen = []

    def actor(B, active, actions, expert):
        ends = {actions[r].end.place for r in np.flatnonzero(B[:, BASE_NAMES.index("dec_end")])}
        seen.append(len(ends))
        return expert

    for ep in decoder_episodes(env, floor, gold, sorted(gold), dec, space):
        follow_dir(rec, ep, FeatureSpace(), actor, label=True, max_steps=250)
    assert seen and max(seen) == 1 and sum(seen) > 0


def test_policy_file_keeps_its_planner(floor_dir, tmp_path, capsys):
    """`policy train --env stata` saves the decoder its features read; `policy eval --model` rebuilds the planner
    from the file and follows every direction; the decoder read back decodes as the saved one."""
    from routekit.follow.policy import LinearPolicy

    model = tmp_path / "stata.policy.json"
    assert (
        main(
            [
                "policy",
                "train",
                "--env",
                "stata",
                "--data",
                str(floor_dir),
                "--rounds",
                "1",
                "-o",
                str(model),
                "--stata-expert",
                "decoder",
                "--quiet",
            ]
        )
        == 0
    )
    policy, _ = LinearPolicy.load(model)
    assert policy.planner and "decoder" in policy.planner and policy.params["stata_expert"] == "decoder"
    back = GlobalDecoder.from_json(policy.planner["decoder"])
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    space = decoder_space(env)
    gold = floor.annotations[gold_annotator(floor)]
    assert back.decode(space, gold[0], floor.directions[0].start_region).segments
    assert (
        main(["policy", "eval", "--env", "stata", "--data", str(floor_dir), "--model", str(model), "--json", "--quiet"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["rows"][0]["n"] == len(floor.directions)
    png = tmp_path / "fig6.png"
    assert (
        main(["policy", "show", "--env", "stata", "--data", str(floor_dir), "--model", str(model), "-o", str(png)]) == 0
    )
    assert png.stat().st_size > 10_000


def test_goal_alignment_ends_in_the_goal_whatever_the_weights(floor_dir):
    """The expert's sub-goals come from the best alignment that *ends in the goal region*: with random weights the
    unconstrained decode misses some goals, the goal alignment none."""
    env, floor, gold, space, dec = _fitted(floor_dir)
    rng = np.random.default_rng(0)
    missed = 0
    for _trial in range(5):
        dec.weights_ = rng.normal(size=dec.weights_.shape)
        for i in sorted(gold):
            d = floor.directions[i]
            al = goal_alignment(dec, space, gold[i], d.start_region, d.goal_region)
            assert env.region_distance(d.goal_region, al.end) <= env.success_radius
            missed += env.region_distance(d.goal_region, dec.decode(space, gold[i], d.start_region).end) > 5.0
    assert missed > 0


def _benchmark_module(name: str):
    """``tests/benchmarks/NAME.py`` imported as a module (the benchmark scripts are not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, hand.ROOT / "tests" / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _tables():
    return _benchmark_module("stata_policy_tables")


def _follow_tables():
    return _benchmark_module("follow_tables")


def test_docs_stata_tables_are_the_saved_command_output():
    """docs/stata-policy.md's tables and docs/following.md's Stata headline are the saved JSON, cell for cell
    (``stata_policy_tables.py --check``), and the saved runs are the commands and protocols the docs say."""
    mod = _tables()
    for path in mod.DOCS:
        text = path.read_text()
        assert mod.render(text) == text, f"{path.name}: a table differs from its saved JSON (run --render)"
        # following.md's office and SAIL tables, and its policy speed (bench_tables.py)
        others = set(_follow_tables().TABLES) | {"policy_speed"} if path.name == "following.md" else set()
        assert set(re.findall(r"<!-- results:([\w-]+) -->", text)) <= set(mod.TABLES) | others
    start, loro, unseen = mod.load("stata"), mod.load("stata_loro_dagger"), mod.load("stata_unseen_dagger")
    assert start["command"].startswith("routekit policy eval --env stata")
    assert "--protocol leave-one-route-out" in loro["command"] and "--protocol unseen-regions" in unseen["command"]
    for doc in (start, loro, unseen):
        assert doc["provenance"]["commit"] and not doc["provenance"]["dirty"]
    # every test direction of each protocol, pooled over its folds
    for doc, n in ((loro, 150), (unseen, 150)):
        rows = {r["config"]: r for r in doc["result"]["rows"]}
        assert rows["complete"]["n"] == rows["random-destination"]["n"] == n
        assert all(r["n"] == n for r in rows.values())
        folds = doc["result"]["split"]["folds"]
        assert sum(f["test"] for f in folds) == n
    decoder_loro = mod.load("stata_decoder_loro")["result"]["split"]["folds"]
    assert [f["route"] for f in loro["result"]["split"]["folds"]] == [f["route"] for f in decoder_loro]


def test_policy_swapped_words_are_scored_against_the_original_goal(floor_dir, monkeypatch):
    """The swapped-words control of a policy row: a stand-in that ends every swapped rollout where the partner's
    words lead (the anchor of the partner's goal region) scores 100 % against the partner's goal and, since the
    partners' goals lie far from the originals', 0 % against the original goal; scoring the control against the
    partner's goal would print 100 for both."""
    import routekit.follow.stata.evaluation as stata_evaluation

    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    partner = swapped_words.swapped_pairs(floor, range(len(floor.directions)))
    assert partner
    seen = []

    def stand_in(fold, config, envs, train, tests, params, keep_ends=False):
        out = {k: ([False] * len(v), [9.0] * len(v), [e.start for e in v]) for k, v in tests.items()}
        sw = tests.get("task:swapped", [])
        ends = [Pose(env.start_node(floor.directions[partner[int(e.id.split("/")[1])]].goal_region), 0.0) for e in sw]
        seen.extend(sw)
        if sw:
            out["task:swapped"] = ([env.success(e, p) for e, p in zip(sw, ends)], [0.0] * len(sw), ends)
        return fold, config, out, [], False

    monkeypatch.setattr(stata_evaluation, "fold_config", stand_in)
    result = evaluate_stata(
        floor_dir, rounds=1, splits=0, progress=False, configs=["complete"], protocol="leave-one-route-out"
    )
    row = {r["config"]: r for r in result["rows"]}["complete"]
    assert seen and row["swapped_words_partner_goal"] == 100.0
    for e in seen:  # the originals' goals are far from the partners'
        i = int(e.id.split("/")[1])
        far = floor.directions[partner[i]].goal_region
        assert env.region_distance(floor.directions[i].goal_region, env.start_node(far)) > env.success_radius
    assert row["swapped_words_success"] == 0.0
