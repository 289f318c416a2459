"""The rule baseline (the CRF paper's System 2) rule by rule."""

import pytest

from routekit.segment.baseline import CONCEPTS, RuleBaseline, baseline_chunks
from routekit.segment.labels import chunk_labels
from routekit.segment.tokenize import tokenize


def labels(text):
    return [lab for _, _, lab in baseline_chunks(tokenize(text))]


def test_paper_example():
    # "LEFT and FIRST occur exactly once for the first action, and FIRST, DOOR and RIGHT ... in the next"
    text = "go straight and make the first left you can, then go into the first door on the right side and stop"
    assert labels(text) == ["GHL1", "EDR1"]


@pytest.mark.parametrize(
    "text, expected",
    [
        ("take the second right", ["GHR2"]),
        ("turn left at the end of the hall", ["GHLZ"]),
        ("the last door on the left", ["EDLZ"]),
        ("the 3rd office on your right", ["EDR3"]),
        ("turn right", ["GHR1"]),  # no ordinal: the first
        ("take the third left", ["GHL2"]),  # there is no GHL3: clamped
        ("go left , then enter the room at the end of the hall", ["GHL1", "EDSZ"]),  # DOOR at the end, no side
        ("walk down the hallway to the doorways", ["EDSZ"]),
    ],
)
def test_rules(text, expected):
    assert labels(text) == expected


def test_door_claimed_by_a_side_is_not_also_straight_ahead():
    assert labels("enter the first door on the right") == ["EDR1"]


def test_cues_attach_to_the_nearest_side_mention_in_their_sentence():
    # "door" is in the next sentence: the left turn stays a hallway action
    assert labels("Turn left. The door is there.")[0] == "GHL1"
    # the second "right" is nearer to "door" and claims it; the first stays a hallway action
    assert labels("turn right and then right , door") == ["GHR1", "EDR1"]
    # cues look ahead first: "second" and "door" belong to "right", not to the "left" before them
    assert labels("take the first left then the second door on the right") == ["GHL1", "EDR2"]


def test_redundant_mentions_give_repeated_actions_as_in_the_paper():
    # the baseline assumes each property is mentioned once per step: a redundant turn adds a spurious action
    assert labels("turn right and enter the second door on the right") == ["GHR1", "EDR2"]


def test_tags_have_no_b_boundaries_and_read_as_chunks():
    tags = RuleBaseline().fit().predict([tokenize("take the first left then the second door on the right")])[0]
    assert not any(t.startswith("B-") for t in tags)
    assert chunk_labels(tags) == ["GHL1", "EDR2"]


def test_concept_dictionary_is_the_papers():
    for w in ("door", "doors", "office", "offices", "room", "rooms", "doorway", "doorways"):
        assert CONCEPTS[w] == "DOOR"
    assert CONCEPTS["first"] == CONCEPTS["1st"] == "1"


def test_no_parameters():
    assert RuleBaseline().get_params() == {}
    with pytest.raises(ValueError):
        RuleBaseline().set_params(window=3)
