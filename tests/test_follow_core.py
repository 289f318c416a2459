"""The DAgger policy's parts on hand-made maps: perception, frontiers, features, the expert, the hinge
subgradient, aggregation, the policy file, STOP, and the success measure."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from routekit.backend.maps import Pose
from routekit.follow.actions import candidate_moves, with_landmarks
from routekit.follow.dagger import DaggerTrainer, canonical_paths, expert_demonstrations
from routekit.follow.environments import Episode, OfficeEnvironment, SubGoal
from routekit.follow.evaluation import random_destination, score_rollouts
from routekit.follow.features import BASE_NAMES, GROUPS, FeatureSpace, full_rows
from routekit.follow.geometry import landmark_geometry, path_geometry
from routekit.follow.policy import Decisions, LinearPolicy, hinge_subgradient, subgradient_step
from routekit.follow.rollout import expert_choice, follow_dir
from routekit.segment.plumbing.errors import ModelError
from routekit.segment.sdc import Sdc, Span

NORTH = 90.0


@pytest.fixture
def env(corridor):
    return OfficeEnvironment(corridor, elevator_places=["S"])


def _sdc(verb=None, rel=None, landmark=None) -> Sdc:
    mk = lambda t: None if t is None else Span(None, None, t)  # noqa: E731
    return Sdc(verb=mk(verb), spatial_relation=mk(rel), landmark=mk(landmark))


def _episode(sdcs, subgoals, goal="105", start=Pose("S", NORTH)) -> Episode:
    return Episode("t", "corridor", start, tuple(sdcs), tuple(subgoals) if subgoals else None, goal)


# -- perception and frontiers --------------------------------------------------------------------------------


def test_perception_sees_down_the_hallway_not_round_corners(env):
    obs = env.perceive(Pose("S", NORTH))
    # straight up the spine to 25 m: the intersections, the doors off it (1 m aside), the junction at y = 25
    assert {"S", "X1", "X2", "J.D106", "D101", "D102", "D105", "D110"} <= obs.places
    # not round the corner at X1, not beyond 25 m (E at 30 m, door 106 at 25.02 m)
    assert not {"L1", "R1", "R2", "E", "D106"} & obs.places
    names = {env.landmarks[i].name for i in obs.objects}
    assert "office 101 door" in names and "office 106 door" not in names


def test_frontier_places_are_known_places_with_unexplored_neighbours(env):
    m = env.new_map(Pose("S", NORTH))
    assert m.frontier() == ["S"]  # only the start is known
    m.observe(env.perceive(Pose("S", NORTH)))
    assert m.frontier() == ["J.D106", "X1", "X2"]
    m.observe(env.perceive(Pose("X1", 0.0)))  # standing at X1 the robot sees down the cross hall
    assert "X1" not in m.frontier() and {"L1", "R1"} <= m.places


def test_full_map_mode_knows_everything(env):
    m = env.new_map(Pose("S", NORTH), full_map=True)
    assert m.places == set(env.graph.nodes) and m.frontier() == []
    assert len(m.objects) == len(env.landmarks)


# -- features ------------------------------------------------------------------------------------------------


def test_right_turn_has_negative_net_turn_and_left_positive(env):
    col = BASE_NAMES.index
    right = path_geometry(env, ["S", "J.D101", "J.D102", "J.D103", "X1", "R1"], NORTH, None)
    left = path_geometry(env, ["S", "J.D101", "J.D102", "J.D103", "X1", "L1"], NORTH, None)
    assert right[col("net_turn")] == pytest.approx(-1.0) and right[col("final_right")] == 1
    assert left[col("net_turn")] == pytest.approx(1.0) and left[col("final_left")] == 1
    # doors passed on each side: 101 and 103 on the left, 102 on the right
    assert right[col("doors_left")] == pytest.approx(2 / 3) and right[col("doors_right")] == pytest.approx(1 / 3)


def test_second_door_on_the_left_counts_the_first(env):
    col = BASE_NAMES.index
    f = path_geometry(env, ["S", "J.D101", "J.D102", "J.D103", "D103"], NORTH, None)
    assert f[col("ends_door")] == 1 and f[col("door_left")] == 1 and f[col("door_nth_1")] == 1
    first = path_geometry(env, ["S", "J.D101", "D101"], NORTH, None)
    assert first[col("door_nth_0")] == 1 and first[col("door_left")] == 1


def test_edge_and_intersection_counts_are_one_hot(env):
    import networkx as nx

    names = [n for n in BASE_NAMES if n.startswith(("edges_", "inter_"))]

    def active(path):
        f = path_geometry(env, path, NORTH, None)
        assert set(f[[BASE_NAMES.index(n) for n in names]]) <= {0.0, 1.0}
        return [n for n in names if f[BASE_NAMES.index(n)] == 1.0]

    assert active(["S"]) == []  # no move, no count
    assert active(["S", "J.D101"]) == ["edges_1"]
    spine = ["S", "J.D101", "J.D102", "J.D103", "X1"]  # the door junctions split S-X1 into 4 edges
    assert active(spine + ["J.D104"]) == ["edges_4_or_more", "inter_1"]  # X1 passed
    assert active(spine + nx.shortest_path(env.graph, "X1", "E")[1:]) == ["edges_4_or_more", "inter_2"]  # X1, X2


def test_past_versus_towards_a_landmark(env):
    names = GROUPS["landmark"][1:]
    k = next(i for i, o in enumerate(env.landmarks) if o.name == "office 102 door")  # at (1, 5), right of the spine
    past = landmark_geometry(env, ["S", "J.D101", "J.D102", "J.D103", "X1", "J.D104"], NORTH, NORTH, k)
    towards = landmark_geometry(env, ["S", "J.D101"], NORTH, NORTH, k)
    assert past[names.index("lm_past")] == 1 and towards[names.index("lm_past")] == 0
    assert towards[names.index("lm_towards")] > 0 > past[names.index("lm_towards")]
    assert past[names.index("lm_end_behind")] == 1 and towards[names.index("lm_end_front")] == 1


def test_full_rows_are_the_indicator_products():
    B = np.array([[1.0, 0.0, 2.0], [0.0, 3.0, 0.0]])
    phi = full_rows(B, np.array([0, 2]), 3).toarray()
    assert phi.shape == (2, 12)
    np.testing.assert_array_equal(phi[:, 3:6], B)
    np.testing.assert_array_equal(phi[:, 6:9], 0)
    np.testing.assert_array_equal(phi[:, 9:12], B)


# -- the expert ----------------------------------------------------------------------------------------------


def test_expert_off_its_path_heads_back_towards_the_subgoal(env):
    fs = FeatureSpace()
    m = env.new_map(Pose("S", NORTH))
    for where in (Pose("S", NORTH), Pose("X1", 0.0)):
        m.observe(env.perceive(where))
    # the robot took the wrong branch to R1; the sub-goal is door 104 up the spine
    pose, subgoal = Pose("R1", 0.0), SubGoal("D104")
    actions = with_landmarks(env, m, candidate_moves(env, m, pose, Pose("S", NORTH)))
    a = actions[expert_choice(env, fs, actions, pose, subgoal, ("door",))]
    assert a.kind == "path" and a.end.place == "D104" and a.move[:2] == ("R1", "X1")
    # at the sub-goal it stops
    at = Pose("D104", 90.0)
    acts = with_landmarks(env, m, candidate_moves(env, m, at, Pose("S", NORTH)))
    assert acts[expert_choice(env, fs, acts, at, subgoal, ())].is_stop


def test_expert_turns_in_place_when_only_the_heading_is_wrong(env):
    fs = FeatureSpace()
    m = env.new_map(Pose("S", NORTH))
    m.observe(env.perceive(Pose("S", NORTH)))
    pose = Pose("X1", NORTH)
    acts = with_landmarks(env, m, candidate_moves(env, m, pose, Pose("S", NORTH)))
    a = acts[expert_choice(env, fs, acts, pose, SubGoal("X1", 0.0), ())]
    assert a.kind == "turn" and a.end == Pose("X1", 0.0)


# -- learning ------------------------------------------------------------------------------------------------


def test_hinge_subgradient_on_three_actions():
    fs = FeatureSpace()
    pol = LinearPolicy(fs)
    pol.w[:3] = [1.0, -1.0, 0.5]
    B = np.zeros((3, fs.n_base))
    B[0, :3] = [1.0, 0.0, 0.0]  # expert: cost 1
    B[1, :3] = [0.0, 0.0, 1.0]  # cost 0.5, augmented -0.5  <- a'
    B[2, :3] = [0.0, 0.0, 2.0]  # cost 1.0, augmented 0
    loss, a, d = hinge_subgradient(pol, B, np.zeros(0, dtype=int), 0)
    assert a == 1
    assert loss == pytest.approx(1.0 - (0.5 - 1.0))  # Eq. 7
    np.testing.assert_allclose(d[:3], [1.0, 0.0, -1.0])  # phi(a*) - phi(a')
    # the step of Eq. 11 with lambda: w <- w - alpha (lambda w + d)
    data = Decisions()
    data.add(None, B, np.zeros(0, dtype=int), 0)
    w0 = pol.w.copy()
    subgradient_step(pol, data, alpha0=0.1, gamma=0.5, lam=0.01)
    np.testing.assert_allclose(pol.w[:3], (1 - 0.1 * 0.01) * w0[:3] - 0.1 * np.array([1.0, 0.0, -1.0]))
    assert pol.t == 1


def test_no_update_when_the_expert_wins_by_the_margin():
    fs = FeatureSpace()
    pol = LinearPolicy(fs)
    pol.w[0] = 1.0
    B = np.zeros((2, fs.n_base))
    B[1, 0] = 2.0  # other action costs 2, expert 0: margin 2 > 1
    loss, a, _ = hinge_subgradient(pol, B, np.zeros(0, dtype=int), 0)
    assert a == 0 and loss == 0.0


def _tiny_training(env):
    ep = Episode("a", "corridor", Pose("S", NORTH), (_sdc("enter", "left", "second door"),), (SubGoal("D103"),), "103")
    ep2 = Episode("b", "corridor", Pose("S", NORTH), (_sdc("enter", "right", "first door"),), (SubGoal("D102"),), "102")
    return {"corridor": env}, [ep, ep2]


def test_dagger_aggregates_every_round(env):
    envs, eps = _tiny_training(env)
    one = DaggerTrainer(rounds=1, seed=3).fit(envs, eps)
    two = DaggerTrainer(rounds=2, seed=3).fit(envs, eps)
    h = two.history_
    # the aggregate holds every visit of both rounds (duplicates as counts) ...
    assert two.data_.visits() == h[0]["decisions"] + h[1]["decisions"]
    # ... and round 1's states are still in it after round 2
    assert set(one.data_.index) <= set(two.data_.index)
    assert len(two.data_) >= len(one.data_)


def test_supervised_keeps_to_expert_states_and_dagger_does_not(env):
    envs, eps = _tiny_training(env)
    sup = DaggerTrainer(rounds=2, config="supervised", seed=0).fit(envs, eps)
    dag = DaggerTrainer(rounds=2, seed=0).fit(envs, eps)
    # expert-driven rollouts revisit the same states: round 2 adds nothing new
    assert sup.history_[1]["aggregate"] == sup.history_[0]["aggregate"]
    assert all(h["agreement"] == 1.0 for h in sup.history_)
    assert dag.history_[0]["agreement"] == 1.0  # beta_1 = 1: the expert drives round 1
    cold = DaggerTrainer(rounds=1, schedule="dagger-cold", seed=0).fit(envs, eps)
    assert cold.history_[0]["agreement"] < 1.0


def test_a_worker_keeps_a_bounded_number_of_environments_warm(env, corridor, monkeypatch):
    from routekit.follow import dagger

    envs, eps = _tiny_training(env)
    features = DaggerTrainer(rounds=1, seed=0).fit(envs, eps).features_
    monkeypatch.setattr(dagger, "_WORKER_ENVS", dagger.OrderedDict())
    monkeypatch.setattr(dagger, "_WORKER_ENVS_KEPT", 2)
    fresh = [OfficeEnvironment(corridor, elevator_places=["S"]) for _ in range(3)]
    for e in fresh:  # three trainings, each with its own environment, in one process
        ends = dagger.rollout_many({"corridor": e}, eps, features, None, seed=0)
    assert list(dagger._WORKER_ENVS.values()) == fresh[1:]  # the two most recent; the first was dropped
    again = dagger.rollout_many({"corridor": fresh[0]}, eps, features, None, seed=0)
    assert [r[1] for r in again] == [r[1] for r in ends]  # a dropped environment is simply taken afresh
    assert list(dagger._WORKER_ENVS.values()) == [fresh[2], fresh[0]]


def test_unknown_start_headings_face_along_the_starts_edges(env, monkeypatch):
    from routekit.follow import evaluation

    # S is a hall end whose one hallway runs north; X1 has hallways to all four sides
    assert env.start_headings("S") == [90.0]
    assert env.start_headings("X1") == [0.0, 90.0, 180.0, 270.0]
    tried = []

    def recording(envs, episodes, *a, **kw):
        tried.extend((e.start.place, e.start.heading) for e in episodes)
        return [(k, e.start, [], [], float(e.start.heading)) for k, e in enumerate(episodes)]

    monkeypatch.setattr(evaluation, "rollout_many", recording)
    at_s, at_x1 = (
        replace(_episode([_sdc("go")], None, start=Pose(p, 45.0)), group="heading-unknown") for p in ("S", "X1")
    )
    known = _episode([_sdc("go")], None, start=Pose("S", 45.0))
    ends = evaluation.follow_all({"corridor": env}, [at_s, at_x1, known], None, None)
    # each edge heading once (never the recorded 45 degrees, nor a grid heading no edge has); a known heading as given
    assert tried == [("S", 90.0), ("X1", 0.0), ("X1", 90.0), ("X1", 180.0), ("X1", 270.0), ("S", 45.0)]
    assert ends == [Pose("S", 90.0), Pose("X1", 0.0), Pose("S", 45.0)]  # the lowest mean cost wins
    env.heading_step = 90.0  # a grid: the four grid headings wherever the follower stands
    assert env.start_headings("S") == [0.0, 90.0, 180.0, 270.0]


def test_same_seed_same_policy(env):
    envs, eps = _tiny_training(env)
    a = DaggerTrainer(rounds=2, seed=5).fit(envs, eps).policy_.flat()
    b = DaggerTrainer(rounds=2, seed=5).fit(envs, eps).policy_.flat()
    np.testing.assert_array_equal(a, b)


def test_shared_expert_demonstrations_train_the_same_policy(env):
    envs, eps = _tiny_training(env)
    own = DaggerTrainer(rounds=2, seed=1).fit(envs, eps)
    # the canonical path of "enter|left" is the expert's completed path to D103: S up past the first door
    demos = expert_demonstrations(envs, eps, **own._rollout_params())
    ((cls, geo),) = demos.of(eps[0])
    assert cls == "enter|left"
    np.testing.assert_array_equal(own.features_.canonical["enter|left"], geo)
    np.testing.assert_array_equal(canonical_paths([demos.of(e) for e in eps])["*"], own.features_.canonical["*"])
    # passes made once for a larger set (and an environment with warm caches) give the same training
    extra = Episode(
        "c", "corridor", Pose("S", NORTH), (_sdc("enter", "left", "first door"),), (SubGoal("D101"),), "101"
    )
    shared = expert_demonstrations(envs, [extra] + eps, **own._rollout_params())
    again = DaggerTrainer(rounds=2, seed=1).fit(envs, eps, demonstrations=shared)
    np.testing.assert_array_equal(again.policy_.flat(), own.policy_.flat())
    # an episode the passes do not hold, or passes under other step limits, are not used silently
    with pytest.raises(ValueError, match="no expert demonstration"):
        demos.of(extra)
    other = expert_demonstrations(envs, eps, **{**own._rollout_params(), "max_sdc_steps": 1})
    cut = DaggerTrainer(rounds=2, seed=1).fit(envs, eps, demonstrations=other)
    np.testing.assert_array_equal(cut.policy_.flat(), own.policy_.flat())


def test_a_feature_row_does_not_depend_on_the_other_actions(env):
    # rows() builds the block column group by column group; each row must be what that action alone gives
    fs = FeatureSpace(indicators=("last_sdc",), canonical={"*": np.full(len(GROUPS["path"]), 0.5)})
    smap = env.new_map(Pose("S", NORTH), full_map=True)
    moves = candidate_moves(env, smap, Pose("X1", NORTH), Pose("S", NORTH))
    actions = with_landmarks(env, smap, moves, object_radius=50.0)
    assert any(a.landmark >= 0 for a in actions) and any(a.landmark < 0 for a in actions)
    sdc = _sdc("enter", "left", "door 103")
    B = fs.rows(env, sdc, NORTH, actions)
    for r, a in enumerate(actions):
        np.testing.assert_array_equal(B[r], fs.rows(env, sdc, NORTH, [a])[0])
    assert B[:, BASE_NAMES.index("sim_exact")].max() == 1.0  # some landmark is door 103


def test_environments_pickle_without_their_caches(env):
    import pickle

    path_geometry(env, ["S", "J.D101", "D101"], NORTH, None)
    assert env.cache
    copy = pickle.loads(pickle.dumps(env))
    assert copy.cache == {} and env.cache
    np.testing.assert_array_equal(
        path_geometry(copy, ["S", "J.D101", "D101"], NORTH, None),
        path_geometry(env, ["S", "J.D101", "D101"], NORTH, None),
    )


def test_weights_favouring_stop_stop_at_once(env):
    fs = FeatureSpace(indicators=("last_sdc",))
    pol = LinearPolicy(fs)
    pol.w[BASE_NAMES.index("stop")] = -10.0
    ep = _episode([_sdc("go"), _sdc("enter", "right", "door")], None)
    trace = follow_dir(env, ep, fs, lambda B, active, actions, expert: int(np.argmin(pol.costs(B, active))))
    assert [s.action.kind for s in trace.steps] == ["stop", "stop"]
    assert trace.end == ep.start and trace.route == ["S"]


def test_policy_file_round_trip_and_tampering(tmp_path, env):
    envs, eps = _tiny_training(env)
    pol = DaggerTrainer(rounds=1).fit(envs, eps).policy_
    path = tmp_path / "p.json"
    pol.save(path, "office")
    back, name = LinearPolicy.load(path)
    assert name == "office"
    np.testing.assert_array_equal(back.flat(), pol.flat())
    assert back.features.names() == pol.features.names()
    doc = json.loads(path.read_text())
    doc["weights"][0] += 1.0
    path.write_text(json.dumps(doc))
    with pytest.raises(ModelError, match="checksum"):
        LinearPolicy.load(path)
    path.write_text('{"format": "something-else"}')
    with pytest.raises(ModelError, match="not a routekit policy file"):
        LinearPolicy.load(path)
    path.write_text(path.read_text()[:10])
    with pytest.raises(ModelError):
        LinearPolicy.load(path)


# -- measures ------------------------------------------------------------------------------------------------


def test_success_depends_on_the_goal(env):
    end = Pose("D105", 0.0)
    right, wrong = _episode([], None, goal="105"), _episode([], None, goal="104")
    ok, err = score_rollouts({"corridor": env}, [right, wrong], [end, end])
    assert ok == [True, False]
    assert err[0] == 0.0 and err[1] == pytest.approx(np.hypot(2.0, 1.0))  # D105 (1, 15) to D104 (-1, 14)


def test_random_destination_is_one_place_in_all(env):
    s, e = random_destination({"corridor": env}, [_episode([], None, goal="105")])
    assert s == pytest.approx(1 / env.graph.number_of_nodes())
    # the expected error, derived: the mean distance of every place of the floor to office 105's door
    goal = env.position("D105")
    assert e == pytest.approx(np.mean([np.hypot(*(env.position(n) - goal)) for n in env.graph.nodes]))
