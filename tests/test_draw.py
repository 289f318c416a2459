"""The map picture: a legend that says what each step means and where the path starts and ends, a plain-text
caption, and no wide empty margins (issue 11, part 4)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import OFFICE

from routekit.backend.actions import execute_sequence
from routekit.backend.draw import compass, draw_map, map_figure
from routekit.backend.maps import Pose
from routekit.segment.labels import ACTION_LABELS, describe_label
from routekit.segment.plumbing.cli import main

TEXT = "Walk up,  take the first   right. Then the second door on the right."


@pytest.fixture
def picture(corridor):
    moves, failed = execute_sequence(["GHL1", "EDR2"], Pose("L1", 0), corridor)
    assert failed is None and corridor.office_of(moves[-1].end.place) == "110"
    fig = map_figure(corridor, moves=moves, start=Pose("L1", 0), goal="110", caption=TEXT)
    yield fig
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_legend_names_start_each_step_with_its_meaning_and_goal(picture):
    legend = [t.get_text() for t in picture.axes[0].get_legend().get_texts()]
    assert legend == [
        "hallway",
        "door, with its office number",
        "start: L1, facing east",
        "step 1: GHL1, first hallway on the left",
        "step 2: EDR2, second door on the right",
        "goal: office 110",
    ]


def test_map_axes_in_metres_and_the_goal_office_as_a_box_behind_its_door(picture, corridor):
    from matplotlib.patches import Polygon

    ax = picture.axes[0]
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    (box,) = [p for p in ax.patches if isinstance(p, Polygon)]
    assert box.get_label() == "goal: office 110"
    corners = box.get_xy()[:4]
    assert np.ptp(corners[:, 0]) * np.ptp(corners[:, 1]) == pytest.approx(9.0)  # 3 m x 3 m
    (door,) = [n for n, o in corridor.doors().items() if o == "110"]
    (junction,) = corridor.graph.adj[door]
    p, j = corridor.position(door), corridor.position(junction)
    assert (corners[0] + corners[3]) / 2 == pytest.approx(p)  # the door is in the box's wall
    assert np.hypot(*(corners.mean(0) - j)) > np.hypot(*(p - j)) + 1  # and the box lies away from the hallway
    assert any(t.get_text() == "110" for t in ax.texts)  # the goal's number, in its box


def _text_boxes(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    return [
        (t.get_text(), t.get_window_extent(renderer))
        for t in ax.texts
        if t.get_text().strip() and "Walk up" not in t.get_text()
    ]


def test_office_labels_do_not_overlap_on_a_real_floor():
    from routekit.backend.maps import load_floor

    floor = load_floor(OFFICE / "maps" / "floor-a.json")
    fig = map_figure(floor, goal="219")
    try:
        boxes = _text_boxes(fig)
        names = [t for t, _ in boxes]
        assert "219" in names and len(names) >= 0.9 * len(floor.doors())  # nearly every door keeps its number
        for i, (a, box_a) in enumerate(boxes):
            for b, box_b in boxes[i + 1 :]:
                assert not box_a.overlaps(box_b), (a, b)
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_caption_is_the_plain_text(picture):
    texts = [t.get_text() for t in picture.axes[0].texts]
    caption = [t for t in texts if "Walk up" in t]
    assert len(caption) == 1 and " ".join(caption[0].split()) == " ".join(TEXT.split())
    assert not any("[" in t or "GHL1" in t for t in texts)


def test_every_label_has_its_own_description():
    words = {label: describe_label(label) for label in ACTION_LABELS}
    assert len(set(words.values())) == 15
    for label, text in words.items():
        assert ("door" not in text) == label.startswith("GH")
        assert {"L": "left", "R": "right", "S": "straight ahead"}[label[2]] in text
        assert ("end of the hallway" in text) == label.endswith("Z")
    assert compass(0) == "east" and compass(270) == "south"


def _blank_margins(png) -> list[int]:
    import matplotlib.image

    img = matplotlib.image.imread(png)[..., :3]
    ink = np.argwhere((img < 0.95).any(axis=2))
    (top, left), (bottom, right) = ink.min(axis=0), ink.max(axis=0)
    return [int(top), int(left), img.shape[0] - 1 - int(bottom), img.shape[1] - 1 - int(right)]


def test_demo_picture_has_trimmed_margins(tmp_path, capsys):
    out = tmp_path / "a1-004.png"
    assert (
        main(
            [
                "map",
                "show",
                str(OFFICE / "maps" / "floor-a.json"),
                "--corpus",
                str(OFFICE),
                "--instruction",
                "a1-004",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    assert max(_blank_margins(out)) <= 20  # pad_inches=0.1 at 110 dpi is 11 pixels


def test_draw_map_closes_its_figure_even_when_saving_fails(corridor, tmp_path):
    import matplotlib.pyplot as plt

    before = len(plt.get_fignums())
    with pytest.raises(ValueError):
        draw_map(corridor, tmp_path / "pic.unknown-format")
    assert len(plt.get_fignums()) == before
