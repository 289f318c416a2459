"""What Fig. 6 (:func:`routekit.follow.draw.rollout_figure`, drawn by ``policy show`` and ``routekit demo``) shows,
checked on the drawn artists (issue 28, item 7): axes in the environment's unit, the goal drawn as its region, a
title that says reached / missed and the error, legend entries only for what is drawn and written as words (no
Python reprs), backtracks dashed and set aside, labels that do not overlap."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import shared_data

from routekit.backend.maps import Pose
from routekit.follow.draw import draw_rollout, goal_region, rollout_figure, sdc_text
from routekit.follow.environments import Episode, OfficeEnvironment
from routekit.follow.features import FeatureSpace
from routekit.follow.rollout import follow_dir
from routekit.segment.sdc import Sdc, Span

plt = pytest.importorskip("matplotlib.pyplot")


@pytest.fixture(scope="module")
def floor_c():
    """Floor c of the embedded corpus and its episodes (gold chunks, expert sub-goals)."""
    from routekit.backend.cli import default_corpus
    from routekit.follow.environments import office_environments, office_episodes
    from routekit.segment.corpus import read_corpus

    instructions = [i for i in read_corpus(default_corpus()) if i.map == "floor-c"]
    envs = office_environments(instructions=instructions)
    return envs["floor-c"], {e.id: e for e in office_episodes(instructions, envs)}


def _expert(B, active, actions, expert):
    return expert


def _stop(B, active, actions, expert):
    return next(k for k, a in enumerate(actions) if a.is_stop)


def _legend(fig) -> list[str]:
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def _region_patches(fig) -> list:
    from matplotlib.patches import Polygon

    return [p for p in fig.axes[0].patches if isinstance(p, Polygon)]


def _label_boxes(fig) -> list:
    """The window extents of the labels on the map (step numbers, landmark and office names; not the caption)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    return [
        (t.get_text(), t.get_window_extent(renderer))
        for t in fig.axes[0].texts
        if t.get_text().strip() and len(t.get_text()) < 40
    ]


def _no_overlap(boxes) -> None:
    for i, (a, box_a) in enumerate(boxes):
        for b, box_b in boxes[i + 1 :]:
            assert not box_a.overlaps(box_b), (a, b)


def _plain(text: str) -> bool:
    """No Python repr of an SDC or a span: no ``field='...'``, no ``SDC(``, no ``Span(``."""
    return not re.search(r"\w+=['\"]|SDC\(|Span\(", text)


def test_office_rollout_that_reaches_the_goal(floor_c):
    env, episodes = floor_c
    ep = episodes["c1-002"]
    trace = follow_dir(env, ep, FeatureSpace(), _expert, label=True)
    assert env.success(ep, trace.end)
    fig = rollout_figure(env, trace, title="floor-c: c1-002", caption=ep.text)
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
        title = ax.get_title()
        assert title.startswith("floor-c: c1-002\nreached goal office 170: end 0.0 m from its door")
        # the goal office as its box, visible beside the end marker: larger than the marker
        (box,) = _region_patches(fig)
        assert box.get_label() == "" and "goal: office 170" in _legend(fig)
        corners = box.get_xy()
        assert np.ptp(corners[:, 0]) >= 2.5 and np.ptp(corners[:, 1]) >= 2.5
        legend = _legend(fig)
        assert all(_plain(t) for t in legend), legend
        moved = sorted({s.sdc for s in trace.steps if len(s.action.move) > 1})
        first_use = {}
        for s in trace.steps:  # a landmark is drawn in the colour of the first SDC whose action was about it
            if s.action.landmark >= 0:
                first_use.setdefault(s.action.landmark, s.sdc)
        coloured = set(first_use.values())
        sdc_entries = [t for t in legend if t.startswith("SDC ")]
        assert [int(t.split(":")[0][4:]) - 1 for t in sdc_entries] == sorted(set(moved) | coloured)
        for t in sdc_entries:
            k = int(t.split(":")[0][4:]) - 1
            assert " ".join(t.split(": ", 1)[1].split()).removesuffix(" (no move)") == sdc_text(ep.sdcs[k])
            assert t.endswith("(no move)") == (k not in moved)
        # every move is forward: no backtrack entry, no dashed line
        assert not any("dashed" in t for t in legend)
        assert not any(ln.get_linestyle() not in ("-", "None") for ln in ax.lines)
        _no_overlap(_label_boxes(fig))
    finally:
        plt.close(fig)


def test_office_rollout_that_stops_at_once_is_titled_missed_and_lists_no_sdc(floor_c):
    env, episodes = floor_c
    ep = episodes["c1-002"]
    trace = follow_dir(env, ep, FeatureSpace(), _stop)
    fig = rollout_figure(env, trace)
    try:
        err = env.error(ep, trace.end)
        assert fig.axes[0].get_title() == (
            f"c1-002\nmissed goal office 170: end {err:.1f} m from its door; 0 of {len(ep.sdcs)} SDCs move"
        )
        legend = _legend(fig)
        assert not any(t.startswith("SDC ") or "dashed" in t or "action was about" in t for t in legend)
        assert "goal: office 170" in legend and len(_region_patches(fig)) == 1
    finally:
        plt.close(fig)


def test_a_move_back_is_dashed_set_aside_and_in_the_legend(corridor):
    env = OfficeEnvironment(corridor, elevator_places=["S"])
    go = Sdc(verb=Span(0, 1, "go"), landmark=Span(1, 3, "the intersection"))
    back = Sdc(verb=Span(3, 4, "return"), spatial_relation=Span(4, 5, "to"), landmark=Span(5, 7, "the start"))
    ep = Episode("t", "corridor", Pose("S", 90.0), (go, back), None, "105")
    script = ["X1", "stop", "S", "stop"]

    def actor(B, active, actions, expert):
        step = script.pop(0)
        return next(
            k
            for k, a in enumerate(actions)
            if (a.is_stop if step == "stop" else a.kind == "path" and a.end.place == step)
        )

    trace = follow_dir(env, ep, FeatureSpace(), actor)
    assert [s.action.end.place for s in trace.steps if s.action.kind == "path"] == ["X1", "S"]
    fig = rollout_figure(env, trace)
    try:
        ax = fig.axes[0]
        dashed = [ln for ln in ax.lines if ln.get_linestyle() not in ("-", "None")]
        solid = [ln for ln in ax.lines if ln.get_linestyle() == "-" and ln.get_linewidth() == 2.6]
        assert len(dashed) == 1 and len(solid) == 1
        # set aside: the same data, drawn through an offset transform
        np.testing.assert_allclose(dashed[0].get_xydata()[::-1], solid[0].get_xydata())
        assert dashed[0].get_transform() != ax.transData
        legend = _legend(fig)
        assert "dashed, set aside: a move back over travelled places" in legend
        assert "SDC 1: go the intersection" in legend and "SDC 2: return to the start" in legend
        # the known map is a band wider than any route line, in its own colour
        assert "known map M at the end (places, edges)" in legend
    finally:
        plt.close(fig)


def test_sdc_text_is_words_in_reading_order():
    take = Sdc(
        verb=Span(0, 1, "take"),
        spatial_relation=Span(None, None, "on left"),
        landmark=Span(None, None, "first hallway"),
    )
    assert sdc_text(take) == "take first hallway on the left"
    enter = Sdc(
        verb=Span(None, None, "enter"),
        spatial_relation=Span(None, None, "on right"),
        landmark=Span(None, None, "second door"),
    )
    assert sdc_text(enter) == "enter second door on the right"
    assert sdc_text(Sdc()) == "(empty)"


def test_sail_rollout_in_grid_steps_with_the_goal_cell(tmp_path):
    from routekit.follow.environments import sail_environments, sail_episodes
    from routekit.segment.sdc import RuleSdcExtractor, group_fields, spans_from_tags

    data = shared_data("sail")

    class Rules:
        def predict(self, token_lists):
            rules = RuleSdcExtractor()
            return [group_fields(spans_from_tags(t, rules.predict_one(t))) or [Sdc()] for t in token_lists]

    envs = sail_environments(data)
    ep = sail_episodes(data, envs, Rules())[5]
    env = envs[ep.env]
    trace = follow_dir(env, ep, FeatureSpace(), _expert, label=True)
    fig = rollout_figure(env, trace)
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel() == "x (steps)" and ax.get_ylabel() == "y (steps)"
        assert re.search(r"\n(reached|missed) the goal: end \d+\.\d steps from it;", ax.get_title())
        (cell,) = _region_patches(fig)
        np.testing.assert_allclose(cell.get_xy()[:4].mean(0), env.position(ep.goal.place))
        legend = _legend(fig)
        assert any(t.startswith(f"goal: place {ep.goal.place}") for t in legend)
        assert all(_plain(t) for t in legend)
        _no_overlap(_label_boxes(fig))
    finally:
        plt.close(fig)


def test_draw_rollout_writes_the_picture_and_closes_it(floor_c, tmp_path):
    env, episodes = floor_c
    ep = episodes["c1-002"]
    trace = follow_dir(env, ep, FeatureSpace(), _expert, label=True)
    before = len(plt.get_fignums())
    out = draw_rollout(env, trace, tmp_path / "fig6.png", caption=ep.text)
    assert out.stat().st_size > 10_000 and len(plt.get_fignums()) == before
    assert goal_region(env, ep)[1] == "goal: office 170"


def test_stata_rollout_with_the_goal_region_polygon(tmp_path, monkeypatch):
    from test_follow_stata import _bare_features, make_floor

    from routekit.follow.stata.environment import stata_environment, stata_episodes
    from routekit.segment.stata import load_stata_floor

    monkeypatch.setenv("ROUTEKIT_CACHE_DIR", str(tmp_path / "cache"))
    floor_dir = make_floor(tmp_path / "floor")
    env = stata_environment(floor_dir)
    floor = load_stata_floor(floor_dir)
    ep = stata_episodes(env, floor, floor.annotations["gold"])[0]
    trace = follow_dir(env, ep, _bare_features(), _expert, label=True, max_steps=60)
    fig = rollout_figure(env, trace)
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
        err = env.error(ep, trace.end)
        word = "reached" if env.success(ep, trace.end) else "missed"
        assert f"\n{word} goal region {ep.goal}: end {err:.1f} m from it (success within 5 m)" in ax.get_title()
        (poly,) = _region_patches(fig)
        ring = np.column_stack(env.floor.regions[ep.goal].shape.exterior.xy)
        np.testing.assert_allclose(poly.get_xy()[:-1], ring[:-1])
        legend = _legend(fig)
        assert f"goal region {ep.goal}" in legend and all(_plain(t) for t in legend)
        _no_overlap(_label_boxes(fig))
    finally:
        plt.close(fig)


def test_a_strip_of_panels_over_the_decisions(floor_c):
    from routekit.follow.draw import panel_cuts

    env, episodes = floor_c
    ep = episodes["c1-003"]
    trace = follow_dir(env, ep, FeatureSpace(), _expert, label=True)
    cuts = panel_cuts(trace, 3)
    assert 1 < len(cuts) <= 3 and cuts == sorted(set(cuts)) and cuts[-1] == len(trace.steps)
    for c in cuts[:-1]:  # each panel ends an SDC
        assert trace.steps[c].sdc != trace.steps[c - 1].sdc
    fig = rollout_figure(env, trace, title="floor-c: c1-003", caption=ep.text, panels=3)
    try:
        assert len(fig.axes) == len(cuts)
        assert fig._suptitle.get_text().startswith("floor-c: c1-003\nreached goal office 121")
        known = []
        for k, (ax, c) in enumerate(zip(fig.axes, cuts)):
            assert ax.get_title().startswith(f"({'abc'[k]}) decisions 1-{c}, to the end of SDC ")
            assert ax.get_xlabel() == "x (m)" and len(_region_patches_of(ax)) == 1
            assert (ax.get_legend() is not None) == (k == len(cuts) - 1)  # one legend, by the last panel
            known.append(len(ax.collections[0].get_offsets()))  # the known places drawn then
            _no_overlap(_label_boxes_of(ax))
        assert known == sorted(known) and known[0] < known[-1]  # the map M grows from panel to panel
        assert all(_plain(t.get_text()) for t in fig.axes[-1].get_legend().get_texts())
    finally:
        plt.close(fig)


def _region_patches_of(ax) -> list:
    from matplotlib.patches import Polygon

    return [p for p in ax.patches if isinstance(p, Polygon)]


def _label_boxes_of(ax) -> list:
    ax.figure.canvas.draw()
    renderer = ax.figure.canvas.get_renderer()
    return [
        (t.get_text(), t.get_window_extent(renderer))
        for t in ax.texts
        if t.get_text().strip() and len(t.get_text()) < 40
    ]


def test_policy_show_panels_option(capsys):
    from routekit.segment.plumbing.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["policy", "show", "--env", "office", "--model", "x.json", "--panels", "9", "-o", "x.png"])
    assert exit_.value.code == 2
    assert "expected a number of panels from 0 to 8" in capsys.readouterr().err
