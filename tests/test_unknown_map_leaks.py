"""What the unknown-map policy reads is what it has observed (issue 34, item 3): a door object beyond range, a
region of ``regions.tag``, a corridor beyond the frontier, a side branch out of sight and a junction's unseen arm
change no feature and no action; a policy's rollout computes no distance on the full graph. Each test fails when
its leak is reopened (checked by breaking the code: ``tests/benchmarks/deliberate_breaks.py``)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from test_follow_stata import OBJECTS, REGIONS, make_floor

from routekit.backend.maps import Pose
from routekit.follow.actions import candidate_moves, with_landmarks
from routekit.follow.environments import Environment, Episode, SubGoal
from routekit.follow.features import BASE_NAMES, FeatureSpace
from routekit.follow.rollout import follow_dir
from routekit.follow.semantic_map import Observation
from routekit.follow.stata.environment import stata_environment
from routekit.segment.sdc import Sdc, Span

SDC = Sdc(
    verb=Span(None, None, "walk"), spatial_relation=Span(None, None, "down"), landmark=Span(None, None, "the door")
)


def _node_near(env, x, y):
    return min(env.nodes, key=lambda n: float(np.hypot(*(env.position(n) - (x, y)))))


def _view(env, pose):
    """The actions and feature rows of the first decision from ``pose``, after one look."""
    smap = env.new_map(pose)
    smap.observe(env.perceive(pose))
    acts = with_landmarks(env, smap, candidate_moves(env, smap, pose, pose))
    B = FeatureSpace().rows(env, SDC, pose.heading, acts, smap)
    return [(a.kind, a.end, a.move, a.landmark) for a in acts], B, smap


def _same_view(a, b):
    assert a[0] == b[0]
    np.testing.assert_array_equal(a[1], b[1])


@pytest.fixture
def floors(tmp_path, monkeypatch):
    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path


def test_a_door_object_beyond_sight_range_changes_no_feature_or_action(floors):
    plain = stata_environment(make_floor(floors / "plain"))
    extra = make_floor(floors / "extra")
    (extra / "map" / "objects.tag").write_text(OBJECTS + "tag:door point:65,20:\n")  # 5 m along the corridor
    extra = stata_environment(extra)
    pose = Pose(_node_near(plain, 1.0, 1.5), 0.0)
    door_place = _node_near(extra, 6.5, 1.5)
    assert door_place in extra.door_objects  # the new door makes a door place ...
    view = _view(extra, pose)
    assert door_place in view[2].places  # ... whose node is seen (10 m) ...
    assert len(extra.landmarks) - 1 not in view[2].objects  # ... but not its door (5 m)
    _same_view(_view(plain, pose), view)


def test_regions_other_than_the_start_shape_no_feature_or_action(floors):
    plain = stata_environment(make_floor(floors / "plain"))
    more = make_floor(floors / "more")  # one more region, in the middle of the corridor (its anchor no other place)
    (more / "map" / "regions.tag").write_text(REGIONS + "tag:R4 polygon:100,10:120,10:120,20:100,20:\n")
    more = stata_environment(more)
    assert set(more.places.places) == set(plain.places.places)  # a region makes no place ...
    for x in (4.0, 15.0, 22.0):
        pose = Pose(_node_near(plain, x, 1.5), 0.0)
        _same_view(_view(plain, pose), _view(more, pose))  # ... and no feature or action
    anchor = _node_near(more, 11.0, 1.5)
    assert anchor in _view(more, Pose(_node_near(more, 4.0, 1.5), 0.0))[2].places  # the anchor was in sight


class _Toy(Environment):
    """A hand-made graph whose perception is given: ``seen`` places and the edges among them."""

    def __init__(self, g, seen):
        self.name, self.graph, self.landmarks = "toy", g, ()
        self.seen = frozenset(seen)
        self._setup()

    def perceive(self, pose):
        edges = frozenset(frozenset(e) for e in self.graph.edges if set(e) <= self.seen)
        return Observation(self.seen, edges, frozenset())


def _toy(extra_edges, extra_nodes):
    g = nx.Graph()
    for n, (x, y) in {"S": (0, 0), "X": (0, 10), "F": (0, 20), **extra_nodes}.items():
        g.add_node(n, x=float(x), y=float(y))
    for u, v in [("S", "X"), ("X", "F"), *extra_edges]:
        g.add_edge(u, v, length=float(np.hypot(g.nodes[u]["x"] - g.nodes[v]["x"], g.nodes[u]["y"] - g.nodes[v]["y"])))
    return _Toy(g, {"S", "X", "F"})


def _row_to(env, place):
    acts, B, _ = _view(env, Pose("S", 90.0))
    return B[next(r for r, a in enumerate(acts) if a[0] == "path" and a[1].place == place and a[3] < 0)]


def test_a_corridor_beyond_the_frontier_changes_no_feature():
    # F's unseen neighbour lies straight ahead in one floor, to the left in the other: the robot at S sees F
    # and not U, so whether the corridor goes on ahead of F is not something it knows
    ahead = _toy([("F", "U")], {"U": (0, 30)})
    turning = _toy([("F", "U")], {"U": (-10, 20)})
    a, b = _row_to(ahead, "F"), _row_to(turning, "F")
    np.testing.assert_array_equal(a, b)
    assert a[BASE_NAMES.index("dead_end")] == 0.0  # a frontier place: the corridor may go on


def test_a_side_branch_out_of_sight_is_not_counted():
    plain = _toy([], {})
    branch = _toy([("X", "B")], {"B": (10, 10)})  # a hallway off X to the right, its far end unseen
    a, b = _row_to(plain, "F"), _row_to(branch, "F")
    np.testing.assert_array_equal(a, b)
    assert a[BASE_NAMES.index("halls_right")] == 0.0


def test_a_junction_whose_third_arm_is_unseen_is_no_intersection(floors):
    env = stata_environment(make_floor(floors / "f"))
    junctions = [n for n in env.intersection_nodes]
    assert junctions, "the fixture floor has an intersection (the closet's junction)"
    j = junctions[0]
    arms = env.places.arms[j]
    assert len(arms) >= 3
    smap = env.new_map(Pose(j, 0.0))
    known = set().union(*arms) | {j}
    smap.observe(Observation(frozenset(known), frozenset(arms[:2]), frozenset()))  # two arms seen, one not
    assert j not in env.observed_crossings(smap)
    assert not env.places.places[j].doors and not env.places.places[j].open_area
    assert not env.is_target(j, smap)
    smap.observe(Observation(frozenset(known), frozenset(arms), frozenset()))
    assert env.is_target(j, smap) and j in env.observed_crossings(smap)


def test_a_policy_rollout_computes_no_distance_on_the_full_graph(floors, monkeypatch):
    env = stata_environment(make_floor(floors / "f"))
    start = Pose(_node_near(env, 1.5, 1.5), 0.0)
    ep = Episode("e", env.name, start, (SDC, SDC), (SubGoal(start.place),) * 2, "R2")

    def refuse(*a, **k):
        raise AssertionError("a full-graph distance was computed while the policy followed")

    monkeypatch.setattr(type(env), "distance", refuse)
    rng = np.random.default_rng(0)
    trace = follow_dir(
        env, ep, FeatureSpace(), lambda B, active, actions, expert: int(rng.integers(len(actions))), max_steps=12
    )
    assert len(trace.steps) > 2
