"""The SAIL environment on a hand-made grid: perception down the faced hallway, turn actions, landmarks on edges,
the full-pose success measure; and the expert on real SAIL sentences (shared data)."""

from __future__ import annotations

import networkx as nx
import pytest
from conftest import shared_data

from routekit.backend.maps import Map, Pose
from routekit.follow.actions import candidate_moves
from routekit.follow.environments import Episode, SailEnvironment, SubGoal
from routekit.follow.features import FeatureSpace
from routekit.follow.rollout import follow_dir


def _grid() -> Map:
    """A plus-shaped grid: a hallway 0,0 .. 4,0 (SAIL x grows east) crossed at 2,0 by 2,-1 .. 2,1.

    SAIL's y grows downward, so place "2,1" lies at y = -1 (south)."""
    g = nx.Graph()
    for x, y, item in [
        (0, 0, "sofa"),
        (1, 0, ""),
        (2, 0, ""),
        (3, 0, ""),
        (4, 0, "easel"),
        (2, -1, "lamp"),
        (2, 1, ""),
    ]:
        g.add_node(f"{x},{y}", kind="place", x=float(x), y=float(-y), objects=(item,) if item else ())
    for a, b, floor in [
        ("0,0", "1,0", "blue"),
        ("1,0", "2,0", "blue"),
        ("2,0", "3,0", "brick"),
        ("3,0", "4,0", "brick"),
        ("2,0", "2,-1", "wood"),
        ("2,0", "2,1", "grass"),
    ]:
        g.add_edge(a, b, kind="hallway", length=1.0, floor=floor, wall="fish" if b == "4,0" else "")
    return Map("plus", g)


@pytest.fixture
def env():
    return SailEnvironment(_grid())


EAST, NORTH = 0.0, 90.0


def test_sees_down_the_hallway_it_faces(env):
    obs = env.perceive(Pose("0,0", EAST))
    assert obs.places == {"0,0", "1,0", "2,0", "3,0", "4,0"}
    names = {env.landmarks[i].name for i in obs.objects}
    assert {"sofa", "easel", "blue floor", "brick floor", "fish painting"} <= names
    assert "lamp" not in names and "wood floor" not in names  # round the corner at 2,0
    # facing north from the start: only the openings around it
    assert env.perceive(Pose("0,0", NORTH)).places == {"0,0", "1,0"}


def test_turning_in_place_is_an_action(env):
    m = env.new_map(Pose("2,0", EAST))
    m.observe(env.perceive(Pose("2,0", EAST)))
    acts = candidate_moves(env, m, Pose("2,0", EAST), Pose("2,0", EAST))
    turns = sorted(a.end.heading for a in acts if a.kind == "turn")
    assert turns == [90.0, 180.0, 270.0]
    assert all(a.move == ("2,0",) for a in acts if a.kind == "turn")


def test_single_sentence_success_needs_the_heading(env):
    ep = Episode("1-1", "plus", Pose("0,0", EAST), (), None, SubGoal("2,0", NORTH))
    assert env.success(ep, Pose("2,0", NORTH))
    assert not env.success(ep, Pose("2,0", EAST))
    para = Episode("1", "plus", Pose("0,0", EAST), (), None, SubGoal("2,0"))
    assert env.success(para, Pose("2,0", EAST))


def test_expert_walks_then_turns(env):
    from routekit.segment.sdc import Sdc, Span

    sdc = Sdc(verb=Span(None, None, "turn"), spatial_relation=Span(None, None, "left"))
    ep = Episode("1-1", "plus", Pose("0,0", EAST), (sdc,), (SubGoal("2,0", NORTH),), SubGoal("2,0", NORTH))
    trace = follow_dir(env, ep, FeatureSpace(), lambda B, active, actions, expert: expert, label=True)
    assert [s.action.kind for s in trace.steps] == ["path", "turn", "stop"]
    assert env.success(ep, trace.end)


def test_expert_follows_real_sail_sentences():
    data = shared_data("sail")
    from routekit.follow.environments import sail_environments, sail_episodes

    class Rules:  # the rule extractor stands in for the trained tagger: the expert does not read the words
        def predict(self, token_lists):
            from routekit.segment.sdc import RuleSdcExtractor, group_fields, spans_from_tags

            rules = RuleSdcExtractor()
            return [group_fields(spans_from_tags(t, rules.predict_one(t))) or [Sdc()] for t in token_lists]

    from routekit.segment.sdc import Sdc

    envs = sail_environments(data)
    eps = sail_episodes(data, envs, Rules())[::97]
    for ep in eps:
        trace = follow_dir(envs[ep.env], ep, FeatureSpace(), lambda B, active, actions, expert: expert, label=True)
        assert envs[ep.env].success(ep, trace.end), ep.id


def test_table_rows_average_the_maps_for_sail_and_pool_for_the_office():
    """SAIL's published figure is the mean of the three maps' accuracies, not the pooled share; the office's is
    pooled. One map with 1 of 1 right and one with 0 of 3: averaged 50 %, pooled 25 %."""
    from routekit.follow.evaluation import table_row

    per_fold = {"a": (1.0, 0.0, 1), "b": (0.0, 2.0, 3)}
    averaged, pooled = table_row("complete", per_fold, average=True), table_row("complete", per_fold, average=False)
    assert (averaged["success"], averaged["mean_error_m"], averaged["n"]) == (50.0, 1.0, 4)
    assert (pooled["success"], pooled["mean_error_m"], pooled["n"]) == (25.0, 1.5, 4)
    assert averaged["per_fold"]["b"] == {"success": 0.0, "mean_error_m": 2.0, "n": 3}


def test_paragraphs_without_sentences_stay_in_the_denominator():
    """Every paragraph of Paragraph.xml is an episode, also the 4 with no single sentences (no SDCs: they stay
    at their start), so the paragraph figure's denominator is the corpus's."""
    import xml.etree.ElementTree as ET

    from routekit.follow.environments import sail_environments, sail_episodes

    data = shared_data("sail")

    class NoSdcs:  # the SDCs do not matter for the count
        def predict(self, token_lists):
            return [[] for _ in token_lists]

    episodes = sail_episodes(data, sail_environments(data), NoSdcs(), task="paragraph")
    paragraphs = ET.parse(data / "Paragraph.xml").getroot().findall(".//example")
    assert len(episodes) == len(paragraphs)
    singles = {e.get("id").rpartition("-")[0] for e in ET.parse(data / "SingleSentence.xml").getroot().iter("example")}
    empty = [e for e in episodes if e.id not in singles]
    assert empty and all(not e.sdcs for e in empty)


def test_both_tasks_from_one_training_equal_the_separate_runs(monkeypatch):
    """``task="both"`` trains once per fold and follows both tasks: each task's rows must equal its own run's
    (the trainings do not depend on the task), so the shortcut cannot change a reported figure."""
    import functools

    import routekit.follow.environments as environments
    import routekit.follow.evaluation as evaluation
    from routekit.follow.evaluation import evaluate_sail

    data, stata = shared_data("sail"), shared_data("stata8")
    # keep it quick: every 25th episode, and the SDC tagger and each task's episodes built once for the three runs
    # (both are deterministic and the same in every run; what differs is the training and following compared here)
    full, built = environments.sail_episodes, {}

    def episodes(*a, task="single", **k):
        if task not in built:
            built[task] = full(*a, task=task, **k)[::25]
        return list(built[task])

    monkeypatch.setattr(environments, "sail_episodes", episodes)
    monkeypatch.setattr(evaluation, "sail_tagger", functools.cache(evaluation.sail_tagger))
    kw = dict(stata_dir=stata, rounds=1, configs=("complete", "random-destination"), train_limit=40, progress=False)
    both = evaluate_sail(data, task="both", **kw)
    single, paragraph = evaluate_sail(data, task="single", **kw), evaluate_sail(data, task="paragraph", **kw)
    assert both["single"]["rows"] == single["rows"] and both["paragraph"]["rows"] == paragraph["rows"]
    assert [r["config"] for r in both["paragraph"]["rows"]] == ["complete", "random-destination"]
    assert both["paragraph"]["task"] == "paragraph" and both["paragraph"]["rows"][0]["n"] < single["rows"][0]["n"]
