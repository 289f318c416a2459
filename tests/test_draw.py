"""The map picture: a legend that says what each step means and where the path starts and ends, a plain-text
caption, and no wide empty margins (issue 11, part 4)."""

from __future__ import annotations

import numpy as np
import pytest

from routekit.backend.actions import execute_sequence
from routekit.backend.draw import compass, draw_map, map_figure
from routekit.backend.maps import Pose
from routekit.segment.cli import main
from routekit.segment.labels import ACTION_LABELS, describe_label
from conftest import OFFICE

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
    assert legend == ["start: L1, facing east", "step 1: GHL1, first hallway on the left",
                      "step 2: EDR2, second door on the right", "goal: office 110"]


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
    assert main(["map", "show", str(OFFICE / "maps" / "floor-a.json"), "--corpus", str(OFFICE),
                 "--instruction", "a1-004", "-o", str(out)]) == 0
    assert max(_blank_margins(out)) <= 20  # pad_inches=0.1 at 110 dpi is 11 pixels


def test_draw_map_closes_its_figure_even_when_saving_fails(corridor, tmp_path):
    import matplotlib.pyplot as plt

    before = len(plt.get_fignums())
    with pytest.raises(ValueError):
        draw_map(corridor, tmp_path / "pic.unknown-format")
    assert len(plt.get_fignums()) == before
