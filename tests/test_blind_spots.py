"""Blind spots of follow/ and its evaluations (issue 28, item 9): each test fails when the evaluation or the learning
code is changed in a way that changes a published figure.

(a) an unknown-map row reading places it has not perceived; (b) an ablation row still computing what it drops;
(c) a changed success radius or goal distance; (d) a baseline seeing the true goal; (e) DAgger rounds driven by the
expert throughout or forgetting earlier rounds; (f) the choice among tried start headings; (g) overlapping
training and test sets (the office, SAIL, start-split, leave-one-route-out and random-split folds are checked in
test_follow_protocol.py, test_follow_stata.py and test_stata_decoder.py; here the Stata SDC tagger's folds by
subject). Expected values are derived by hand on small fixture maps, never read from what the code prints.
Everything here runs on fixtures in seconds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import test_follow_stata as hand
from test_follow_sail import _grid

from routekit.backend.maps import Pose
from routekit.follow import dagger, evaluation
from routekit.follow.dagger import DaggerTrainer, beta_schedule, rollout_many
from routekit.follow.environments import Episode, OfficeEnvironment, SailEnvironment, SubGoal
from routekit.follow.evaluation import fold_config, follow_all, random_destination, score_rollouts
from routekit.follow.features import ABLATIONS, BASE_NAMES, GROUPS, FeatureSpace
from routekit.follow.policy import LinearPolicy, choose
from routekit.follow.rollout import follow_dir
from routekit.follow.stata.planner import DecoderPlanner
from routekit.segment.sdc import Sdc, Span

NORTH, EAST, WEST, SOUTH = 90.0, 0.0, 180.0, 270.0


def _sdc(verb=None, rel=None, landmark=None) -> Sdc:
    mk = lambda t: None if t is None else Span(None, None, t)  # noqa: E731
    return Sdc(verb=mk(verb), spatial_relation=mk(rel), landmark=mk(landmark))


@pytest.fixture
def office(corridor):
    return OfficeEnvironment(corridor, elevator_places=["S"])


@pytest.fixture
def sail():
    return SailEnvironment(_grid())


def _office_training():
    """Three directions from S on the corridor floor (conftest.corridor_doc), with gold sub-goals."""
    return [
        Episode("a", "corridor", Pose("S", NORTH), (_sdc("enter", "left", "second door"),), (SubGoal("D103"),), "103"),
        Episode("b", "corridor", Pose("S", NORTH), (_sdc("enter", "right", "first door"),), (SubGoal("D102"),), "102"),
        Episode(
            "c",
            "corridor",
            Pose("S", NORTH),
            (_sdc("go", "to", "the hallway intersection"), _sdc("turn", "right", "the hall end")),
            (SubGoal("X1"), SubGoal("R1")),
            "none",
        ),
    ]


def _sail_training():
    """Two sentences on the plus-shaped SAIL grid of test_follow_sail.py (start 0,0 facing east)."""
    go = Episode(
        "1-1",
        "plus",
        Pose("0,0", EAST),
        (_sdc("walk", "to", "the easel"),),
        (SubGoal("4,0", EAST),),
        SubGoal("4,0", EAST),
    )
    turn = Episode(
        "1-2",
        "plus",
        Pose("0,0", EAST),
        (_sdc("walk", "to", "the intersection"), _sdc("turn", "left", "the lamp")),
        (SubGoal("0,0"), SubGoal("2,0", NORTH)),
        SubGoal("2,0", NORTH),
        units=(0, 0),
    )
    return [go, turn]


def _tests(episodes):
    """The training directions as held-out ones: no sub-goals, as Table I's test sets."""
    return [replace(e, subgoals=None) for e in episodes]


# -- (a) unknown-map rows read only what they perceived ------------------------------------------------------


class _Watch:
    """Attached to an environment as its ``planner`` (follow_dir calls ``planner.fill`` at every decision with
    the semantic map and A_s; this one writes nothing), and wrapping ``perceive`` and ``new_map``: records, per
    rollout, what perception reported, and at every decision the semantic map and the actions."""

    def __init__(self, env):
        self.env = env
        self.perceived: set = set()
        self.objects: set = set()
        self.decisions: list = []
        perceive, new_map = env.perceive, env.new_map

        def watched_perceive(pose):
            obs = perceive(pose)
            self.perceived |= obs.places
            self.objects |= obs.objects
            return obs

        def watched_new_map(start, *, full_map=False):
            self.perceived, self.objects = {start.place}, set()
            return new_map(start, full_map=full_map)

        env.perceive, env.new_map = watched_perceive, watched_new_map
        env.planner = self

    def fill(self, B, env, episode, k, sdc_start, pose, smap, actions, mask=None):
        self.decisions.append(
            (set(self.perceived), set(self.objects), set(smap.places), set(smap.objects), list(actions))
        )


def _unknown_map_checks(watch: _Watch, env) -> None:
    assert watch.decisions
    for perceived, objects, places, known_objects, actions in watch.decisions:
        assert places <= perceived and known_objects <= objects  # M holds only what perception reported
        for a in actions:
            assert set(a.move) <= places and set(a.path) <= places and a.end.place in places, a
            assert a.landmark < 0 or a.landmark in objects, (a, env.landmarks[a.landmark])
    # the fixture is not trivial: at the first decision part of the floor is still unknown
    assert len(watch.decisions[0][2]) < env.graph.number_of_nodes()


@pytest.fixture
def stata_world(tmp_path, monkeypatch):
    """The hand-made Stata floor of test_follow_stata.py: its directions with the goal as sub-goal for training,
    and as Table I's test directions (start heading unknown)."""
    from routekit.follow.stata.environment import stata_environment, stata_episodes
    from routekit.segment.stata import load_stata_floor

    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    root = hand.make_floor(tmp_path / "floor")
    env, floor = stata_environment(root), load_stata_floor(root)
    gold = floor.annotations["gold"]
    train = stata_episodes(env, floor, gold, indices=[0, 1])
    tests = stata_episodes(env, floor, gold, indices=[2, 3], expert=False, heading_unknown=True)
    return env, train, tests


def _world(name, request):
    if name == "stata":
        return request.getfixturevalue("stata_world") + ({"max_steps": 60},)
    env = request.getfixturevalue(name)
    train = _office_training() if name == "office" else _sail_training()
    return env, train, _tests(train), {}


@pytest.mark.parametrize("world", ["office", "sail", "stata"])
def test_unknown_map_rows_read_only_what_they_perceived(world, request):
    """Every Table I row but ``full-map`` follows (and trains) with M = what perception reported: every action's
    move and feature path run over perceived places, every landmark paired with an action was perceived.
    ``full-map`` knows the whole floor from the first decision -- the distinction the rows are about."""
    env, train, tests, params = _world(world, request)
    envs = {env.name: env}
    watch = _Watch(env)
    configs = ("complete", "no-similarity", "no-stop", "no-verbs-relations", "supervised")
    for config in configs if world != "stata" else ("complete", "supervised"):
        watch.decisions = []
        fold_config("f", config, envs, train, {"main": tests}, {"rounds": 2, "seed": 0, **params})
        _unknown_map_checks(watch, env)
    watch.decisions = []
    fold_config("f", "full-map", envs, train, {"main": tests}, {"rounds": 1, "seed": 0, **params})
    assert watch.decisions
    assert all(places == set(env.graph.nodes) for _, _, places, _, _ in watch.decisions)
    assert all(known == set(range(len(env.landmarks))) for _, _, _, known, _ in watch.decisions)


@pytest.mark.parametrize("world", ["office", "sail"])
def test_actions_pair_only_perceived_landmarks(world, request):
    """However wide the landmark search (radius and count), A_s pairs movements only with landmarks in M."""
    from routekit.follow.actions import candidate_moves, with_landmarks

    env = request.getfixturevalue(world)
    start = Pose("S", NORTH) if world == "office" else Pose("0,0", EAST)
    smap = env.new_map(start)
    smap.observe(env.perceive(start))
    assert 0 < len(smap.objects) < len(env.landmarks)
    actions = with_landmarks(
        env, smap, candidate_moves(env, smap, start, start), object_radius=1e6, max_objects=len(env.landmarks)
    )
    paired = {a.landmark for a in actions if a.landmark >= 0}
    assert paired == smap.objects


def test_only_full_map_rolls_out_on_the_full_map():
    for config in ABLATIONS:
        assert DaggerTrainer(config=config)._rollout_params()["full_map"] == (config == "full-map"), config


# -- (b) ablations drop what they claim ------------------------------------------------------------------------


def _columns(groups, keep=("stop",)):
    return [BASE_NAMES.index(n) for g in groups for n in GROUPS[g] if n not in keep]


DROPPED = {
    "no-similarity": _columns(("similarity", "similarity_x_landmark")),
    "no-stop": _columns(("stop",)),
    "no-decoder": _columns(("decoder",)),
}


class _Advice(DecoderPlanner):
    """A stand-in for the Stata planner: its plan always ends the current SDC at ``place``, so the ``decoder``
    columns are filled (and masked) by :meth:`DecoderPlanner.fill` itself."""

    def __init__(self, place):
        self.place = place

    def plan_end(self, episode, k, sdc_start, smap):
        return self.place if self.place in smap.places else None


def _train(env, config, *, rounds=2):
    return DaggerTrainer(config=config, rounds=rounds, seed=0).fit({env.name: env}, _office_training())


def _ends(env, trainer, episodes):
    return follow_all(
        {env.name: env}, episodes, trainer.features_, trainer.policy_, seed=0, **trainer._rollout_params()
    )


@pytest.mark.parametrize("config", ["no-similarity", "no-stop", "no-decoder"])
def test_an_ablation_drops_its_columns_and_they_do_not_steer(office, config, monkeypatch):
    """The dropped base columns are 0 in every aggregated decision and carry no weight; perturbing what they are
    computed from (the lexical similarity, the canonical paths, the planner's advice) changes nothing the ablated
    policy learns or does, while the complete policy sees the perturbation."""
    office.planner = _Advice("X1")
    cols = DROPPED[config]
    original_similarity = FeatureSpace.similarity
    complete = _train(office, "complete")
    assert np.abs(np.vstack(complete.data_.blocks)[:, cols]).max() > 0  # the fixture exercises those columns
    ablated = _train(office, config)
    assert np.vstack(ablated.data_.blocks)[:, cols].max() == 0 and np.vstack(ablated.data_.blocks)[:, cols].min() == 0
    assert not ablated.policy_.w[cols].any() and not ablated.policy_.W[:, cols].any()
    tests = _tests(_office_training())
    ends = _ends(office, ablated, tests)

    if config == "no-similarity":  # the policy's similarity columns, not the expert's choice of landmark
        from routekit.follow import rollout

        unperturbed, expert = FeatureSpace(), rollout.expert_choice
        monkeypatch.setattr(rollout, "expert_choice", lambda env, features, *a: expert(env, unperturbed, *a))
        monkeypatch.setattr(
            FeatureSpace,
            "similarity",
            lambda self, words, name: (
                np.array([1.0, 1.0, 0.9, 0.8]) if self is not unperturbed else original_similarity(self, words, name)
            ),
        )
    elif config == "no-stop":
        original = dagger.canonical_paths
        monkeypatch.setattr(dagger, "canonical_paths", lambda demos: {k: v + 1.0 for k, v in original(demos).items()})
    else:
        office.planner = _Advice("D101")
    office.cache.clear()
    again = _train(office, config)
    np.testing.assert_array_equal(again.policy_.flat(), ablated.policy_.flat())
    assert _ends(office, again, tests) == ends
    perturbed = _train(office, "complete")
    assert not np.array_equal(np.vstack(perturbed.data_.blocks)[:, cols], np.vstack(complete.data_.blocks)[:, cols])


def test_no_verbs_relations_has_no_indicator_products(office, monkeypatch):
    """``no-verbs-relations``: no decision has an active indicator and the products carry no weight, so the
    costs are the base block times ``w``; the complete row does use them (the fixture's SDCs have verbs)."""
    complete = _train(office, "complete")
    assert any(len(a) for a in complete.data_.actives) and complete.policy_.W.any()
    ablated = _train(office, "no-verbs-relations")
    assert all(len(a) == 0 for a in ablated.data_.actives)
    assert not ablated.policy_.W.any()
    sdc = _office_training()[0].sdcs[0]
    assert len(ablated.features_.active(sdc, last=True, unit=[sdc])) == 0


# -- (c) success radius and goal distance ---------------------------------------------------------------------


def test_office_success_is_the_goal_door_and_error_the_straight_line(office):
    """Corridor floor: door 105 at (1, 15), its junction on the spine at (0, 15), X2 at (0, 20), door 104 at
    (-1, 14). Only the door of the goal office succeeds -- not its junction 1 m away."""
    ep = Episode("t", "corridor", Pose("S", NORTH), (), None, "105")
    ends = [Pose("D105", EAST), Pose("J.D105", NORTH), Pose("X2", NORTH), Pose("D104", WEST), Pose("S", NORTH)]
    ok, err = score_rollouts({"corridor": office}, [ep] * len(ends), ends)
    assert ok == [True, False, False, False, False]
    expected = [0.0, 1.0, math.hypot(1, 5), math.hypot(2, 1), math.hypot(1, 15)]
    assert err == pytest.approx(expected)


def test_sail_error_is_straight_line_grid_steps_and_success_the_full_pose(sail):
    """Plus grid: 0,0 at (0, 0), 2,-1 at (2, 1), 4,0 at (4, 0). The error is the straight line (sqrt 5 from 0,0 to
    2,-1; along the grid it is 3); a single sentence succeeds only at its place *and* heading, a paragraph at its
    place, never one step away."""
    single = Episode("1-1", "plus", Pose("0,0", EAST), (), None, SubGoal("2,-1", NORTH))
    para = Episode("1", "plus", Pose("0,0", EAST), (), None, SubGoal("2,-1"))
    ends = [Pose("0,0", EAST), Pose("2,-1", NORTH), Pose("2,-1", EAST), Pose("2,0", NORTH), Pose("4,0", EAST)]
    ok, err = score_rollouts({"plus": sail}, [single] * len(ends), ends)
    assert ok == [False, True, False, False, False]
    assert err == pytest.approx([math.sqrt(5), 0.0, 0.0, 1.0, math.sqrt(5)])
    ok, _ = score_rollouts({"plus": sail}, [para] * len(ends), ends)
    assert ok == [False, True, True, False, False]


def test_stata_within_fractions_are_closed_at_10_and_15_metres():
    from routekit.follow.stata.criteria import within_fractions

    assert within_fractions([9.9, 10.0, 10.1, 15.0, 15.1]) == {"within_10m": 40.0, "within_15m": 80.0}


def test_stata_policy_and_table_criteria_agree_at_five_metres(tmp_path, monkeypatch):
    """The policy rows' success (``env.success``, used for the own-training and swapped figures) and the table's
    (``criteria``) are one criterion: 5 m from the goal region's polygon, on every node of a hand-made floor."""
    from routekit.follow.stata.criteria import criteria
    from routekit.follow.stata.environment import stata_environment

    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    env = stata_environment(hand.make_floor(tmp_path / "floor"))
    assert env.success_radius == 5.0
    seen = set()
    for goal in ("R1", "R2", "R3"):
        poly = np.array(env.floor.regions[goal].cells, dtype=float) * hand.RES
        x0, y0 = poly.min(axis=0)
        x1, y1 = poly.max(axis=0)  # the fixture's regions are axis-aligned rectangles
        ep = Episode("x", env.name, Pose(env.nodes[0], 0.0), (), None, goal)
        for n in env.nodes:
            x, y = env.position(n)
            d = math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))
            assert env.error(ep, Pose(n, 0.0)) == pytest.approx(d, abs=1e-6)
            assert env.success(ep, Pose(n, 0.0)) == (d <= 5.0) == criteria(env, goal, n)["success"]
            seen.add(d <= 5.0)
    assert seen == {True, False}


# -- (d) the random-destination baseline never sees the goal ---------------------------------------------------


def _recorded_poses(env, monkeypatch):
    calls: list = []
    for name in ("success", "error"):
        original = getattr(env, name)
        monkeypatch.setattr(
            env, name, lambda ep, pose, _o=original, _n=name: calls.append((_n, ep.goal, pose)) or _o(ep, pose)
        )
    return calls


def test_office_random_destination_is_uniform_whatever_the_goal(office, monkeypatch):
    """Expected figures by hand: success 1/N (one place is office 105's door), error the mean straight-line
    distance of the N places to it; and the places it scores are the same N for every goal."""
    xy = {n: (d["x"], d["y"]) for n, d in office.graph.nodes(data=True)}
    door = next(n for n, o in office.floor.doors().items() if o == "105")
    n = len(xy)
    s, e = random_destination({"corridor": office}, [Episode("t", "corridor", Pose("S", NORTH), (), None, "105")])
    assert s == pytest.approx(1 / n)
    assert e == pytest.approx(np.mean([math.dist(p, xy[door]) for p in xy.values()]))
    calls = _recorded_poses(office, monkeypatch)
    goals = ["105", "101", "109", "110"]
    random_destination({"corridor": office}, [Episode("t", "corridor", Pose("S", NORTH), (), None, g) for g in goals])
    for g in goals:
        for what in ("success", "error"):
            scored = [p for w, gg, p in calls if gg == g and w == what]
            assert sorted(p.place for p in scored) == sorted(xy)  # each place once, whatever the goal


def test_sail_random_destination_is_uniform_over_places_and_headings(sail, monkeypatch):
    """Seven places x four headings: a single sentence's goal pose is 1 of 28, a paragraph's place 1 of 7; the
    error is the mean straight-line distance of the seven places to the goal place."""
    xy = {n: (d["x"], d["y"]) for n, d in sail.graph.nodes(data=True)}
    single = Episode("1-1", "plus", Pose("0,0", EAST), (), None, SubGoal("2,-1", NORTH))
    para = Episode("1", "plus", Pose("0,0", EAST), (), None, SubGoal("2,-1"))
    s, e = random_destination({"plus": sail}, [single])
    assert s == pytest.approx(1 / 28)
    assert e == pytest.approx(np.mean([math.dist(p, xy["2,-1"]) for p in xy.values()]))
    assert random_destination({"plus": sail}, [para])[0] == pytest.approx(1 / 7)
    calls = _recorded_poses(sail, monkeypatch)
    random_destination({"plus": sail}, [single, replace(single, goal=SubGoal("4,0", WEST))])
    by_goal = {}
    for w, g, p in calls:
        by_goal.setdefault((w, g), []).append((p.place, p.heading))
    expected = sorted((n, h) for n in xy for h in (0.0, 90.0, 180.0, 270.0))
    assert len(by_goal) == 4 and all(sorted(v) == expected for v in by_goal.values())


def test_stata_random_destination_is_uniform_over_nodes(tmp_path, monkeypatch):
    """By hand on the hand-made floor: the share of roadmap nodes within 5 m of the goal region and their mean
    distance to it; the nodes it scores do not depend on the goal."""
    from routekit.follow.stata import criteria as stata_criteria
    from routekit.follow.stata.environment import stata_environment

    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    env = stata_environment(hand.make_floor(tmp_path / "floor"))

    def by_hand(goal):
        poly = np.array(env.floor.regions[goal].cells, dtype=float) * hand.RES
        (x0, y0), (x1, y1) = poly.min(axis=0), poly.max(axis=0)
        d = np.array(
            [
                math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))
                for x, y in (env.position(n) for n in env.nodes)
            ]
        )
        return 100.0 * float((d <= 5.0).mean()), float(d.mean())

    for goal in ("R1", "R2", "R3"):
        got = stata_criteria.random_destination_criteria(env, [goal])
        s, e = by_hand(goal)
        assert (got["success"], got["mean_error_m"], got["n"]) == pytest.approx((s, e, 1), abs=0.006)
    scored: dict = {}
    original = stata_criteria.criteria
    monkeypatch.setattr(
        stata_criteria, "criteria", lambda env_, g, n: scored.setdefault(g, []).append(n) or original(env_, g, n)
    )
    stata_criteria.random_destination_criteria(env, ["R2", "R1", "R3", "R2"])
    assert set(scored) == {"R1", "R2", "R3"} and all(sorted(v) == sorted(env.nodes) for v in scored.values())


@pytest.mark.parametrize("world", ["office", "sail", "stata"])
def test_policy_rows_end_where_they_end_whatever_the_goal(world, request):
    """The trained rows follow the words and what they perceive, never the goal: with the test directions' goals
    rotated among themselves (and one not on the floor's doors) every end pose is the same."""
    env, train, tests, params = _world(world, request)
    envs = {env.name: env}
    trainer = DaggerTrainer(rounds=2, seed=0, **params).fit(envs, train)
    goals = [e.goal for e in tests]
    other = {"office": "999", "sail": SubGoal("2,1", SOUTH), "stata": "R1"}[world]
    moved = [replace(e, goal=g) for e, g in zip(tests, goals[1:] + [other])]
    assert [e.goal for e in moved] != goals
    ends = follow_all(envs, tests, trainer.features_, trainer.policy_, seed=0, **trainer._rollout_params())
    assert follow_all(envs, moved, trainer.features_, trainer.policy_, seed=0, **trainer._rollout_params()) == ends


# -- (e) DAgger: the learner drives after round 1, and D aggregates every round ---------------------------------


def test_beta_schedules_in_closed_form():
    rounds = range(1, 8)
    assert [beta_schedule("dagger")(t) for t in rounds] == [1.0] + [0.0] * 6
    assert [beta_schedule("dagger-cold")(t) for t in rounds] == [0.0] * 7
    assert [beta_schedule("supervised")(t) for t in rounds] == [1.0] * 7


@pytest.mark.parametrize(
    "config, schedule, betas",
    [
        ("complete", "dagger", [1.0, 0.0, 0.0]),
        ("complete", "supervised", [1.0, 1.0, 1.0]),
        ("complete", "dagger-cold", [0.0, 0.0, 0.0]),
        ("supervised", "dagger", [1.0, 1.0, 1.0]),
        ("full-map", "dagger", [1.0, 0.0, 0.0]),
    ],
)
def test_each_round_rolls_out_the_current_policy_and_learns_from_all_of_d(office, monkeypatch, config, schedule, betas):
    """Round t's rollouts get beta_t and, from round 2 on, the policy being trained (round 1: w = 0); every pass of
    subgradient steps runs over the whole aggregate so far (all rounds' decisions, duplicates as counts). The
    ``supervised`` row is the expert-driven schedule whatever ``schedule`` says; the other rows are DAgger."""
    rollouts, passes = [], []
    original_rollouts, original_step = dagger.rollout_many, dagger.subgradient_step

    def recording_rollouts(envs, episodes, features, policy, **kw):
        rollouts.append((policy, kw["beta"], kw["round_"]))
        return original_rollouts(envs, episodes, features, policy, **kw)

    def recording_step(policy, data, **kw):
        passes.append((len(data), data.visits()))
        return original_step(policy, data, **kw)

    monkeypatch.setattr(dagger, "rollout_many", recording_rollouts)
    monkeypatch.setattr(dagger, "subgradient_step", recording_step)
    trainer = DaggerTrainer(rounds=3, epochs=2, config=config, schedule=schedule, seed=0).fit(
        {"corridor": office}, _office_training()
    )
    assert [b for _, b, _ in rollouts] == betas and [t for _, _, t in rollouts] == [1, 2, 3]
    assert rollouts[0][0] is None and all(p is trainer.policy_ for p, _, _ in rollouts[1:])
    added = np.cumsum([h["decisions"] for h in trainer.history_])
    assert passes == [(h["aggregate"], int(v)) for h, v in zip(trainer.history_, added) for _ in range(2)]


def test_with_beta_zero_the_learner_drives_and_with_beta_one_the_expert(office):
    """A policy that always STOPs, rolled out as DAgger's later rounds do (beta = 0), stops at once on every SDC;
    with beta = 1 the expert drives and every move is the expert's."""
    fs = FeatureSpace(indicators=("last_sdc",))
    pol = LinearPolicy(fs)
    pol.w[BASE_NAMES.index("stop")] = -10.0
    episodes = _office_training()
    learner = rollout_many({"corridor": office}, episodes, fs, pol, beta=0.0, label=True, round_=2)
    expert = rollout_many({"corridor": office}, episodes, fs, pol, beta=1.0, label=True, round_=2)
    for ep, (_, end, decisions, steps, _) in zip(episodes, learner):
        assert end == ep.start and all(stop for _, stop, _ in steps) and len(steps) == len(ep.sdcs)
        assert len(decisions) == len(steps)  # every visited state labelled by the expert, whoever chose
    for ep, (_, end, _, steps, _) in zip(episodes, expert):
        assert all(agree for _, _, agree in steps) and end.place == ep.subgoals[-1].place


# -- (f) the choice among tried start headings ------------------------------------------------------------------


def test_start_heading_choice_is_the_least_mean_cost_never_the_goal(sail, monkeypatch):
    """SAIL's unknown start heading: the four grid headings are tried; the kept end is that of the rollout with
    the lowest mean decision cost, here the one farthest from the goal, and it stays when the goal moves."""
    ends = {0.0: Pose("4,0", EAST), 90.0: Pose("2,-1", NORTH), 180.0: Pose("0,0", WEST), 270.0: Pose("2,1", SOUTH)}
    costs = {0.0: 0.5, 90.0: 0.9, 180.0: -0.2, 270.0: 0.1}

    def fake(envs, episodes, *a, **kw):
        return [(k, ends[e.start.heading], [], [], costs[e.start.heading]) for k, e in enumerate(episodes)]

    monkeypatch.setattr(evaluation, "rollout_many", fake)
    base = Episode(
        "1-1", "plus", Pose("2,0", 0.0), (_sdc("go"),), None, SubGoal("2,-1", NORTH), group="heading-unknown"
    )
    for goal in (SubGoal("2,-1", NORTH), SubGoal("4,0", EAST), SubGoal("2,1", SOUTH), SubGoal("0,0", WEST)):
        assert follow_all({"plus": sail}, [replace(base, goal=goal)], None, None) == [Pose("0,0", WEST)]


def test_rollout_cost_is_the_mean_cost_of_the_chosen_actions(office):
    """The score :func:`follow_all` compares is the mean, over the rollout's decisions, of the chosen action's
    cost (a replay with the same policy computes it independently)."""
    trainer = _train(office, "complete")
    pol, fs = trainer.policy_, trainer.features_
    episodes = _tests(_office_training())
    got = rollout_many({"corridor": office}, episodes, fs, pol, cost=True, round_=10_000, **trainer._rollout_params())
    for i, (ep, r) in enumerate(zip(episodes, got)):
        chosen = []
        rng = np.random.default_rng([0, 10_000, i])  # the rollout's tie-breaking generator, as _rollout_chunk seeds it
        rng.random()  # (its first draw decides whether the expert drives)

        def actor(B, active, actions, expert):
            c = pol.costs(B, active)
            k = choose(c, rng)
            chosen.append(float(c[k]))
            return k

        trace = follow_dir(office, ep, fs, actor, **trainer._rollout_params())
        assert trace.end == r[1] and len(chosen) > 1 and sum(chosen) != pytest.approx(r[4])
        assert r[4] == pytest.approx(sum(chosen) / len(chosen))


# -- (g) the SDC tagger's folds never hold a test direction's subject ----------------------------------------


def test_predicted_sdcs_come_from_taggers_that_never_saw_the_subject(tmp_path):
    """Each direction's predicted SDCs come from a tagger fitted on other subjects' directions only (a recording
    factory sees what each fold is fitted on)."""
    from routekit.follow.stata.prepared import predicted_sdcs
    from routekit.segment.stata import load_stata_floor

    floor = load_stata_floor(hand.make_floor(tmp_path / "floor"))
    fitted = []

    class Recording:
        def fit(self, token_lists, sdcs):
            self.seen = {" ".join(t) for t in token_lists}
            fitted.append(self.seen)
            return self

        def predict(self, token_lists):
            return [[(self, " ".join(t))] for t in token_lists]

    # two folds of three subjects: folds of whole subjects differ from any split of the six directions in halves
    out = predicted_sdcs(floor, folds=2, factory=Recording, progress=False)
    assert sorted(out) == list(range(len(floor.directions))) and len(fitted) == 2
    everything = {" ".join(d.tokens) for d in floor.directions}
    tested: dict = {}
    for i, ((model, text),) in out.items():
        d = floor.directions[i]
        assert text == " ".join(d.tokens)
        tested.setdefault(model, set()).add(text)
        assert not model.seen & {" ".join(e.tokens) for e in floor.directions if e.subject == d.subject}
    for model, texts in tested.items():
        assert not texts & model.seen and texts | model.seen == everything


def test_every_deliberate_break_still_applies():
    """tests/benchmarks/deliberate_breaks.py breaks the code on purpose and checks a test catches each break; every
    edit must still find the text it replaces exactly once, and name a test that exists, or the script checks
    nothing."""
    import importlib.util
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("deliberate_breaks", root / "tests/benchmarks/deliberate_breaks.py")
    breaks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(breaks)
    assert len(breaks.BREAKS) >= 7
    for _cls, what, rel, old, new, test in breaks.BREAKS:
        assert (root / rel).read_text().count(old) == 1, (rel, what)
        assert old != new
        file, name = test.split("::")
        assert f"def {name}(" in (root / file).read_text(), test
