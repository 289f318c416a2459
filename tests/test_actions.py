"""go() for every label on the fixture floor, including the cases where it must return None."""

import pytest

from routekit.backend.actions import execute, execute_sequence, forward_walk, go, relative_side
from routekit.backend.maps import Pose
from routekit.segment.labels import ACTION_LABELS
from routekit.segment.plumbing.errors import UnknownLabelError

FROM_SOUTH = {
    "GHL1": Pose("X1", 180),
    "GHL2": Pose("E", 180),
    "GHLZ": Pose("E", 180),
    "GHR1": Pose("X1", 0),
    "GHR2": Pose("X2", 0),
    "GHRZ": Pose("E", 0),
    "EDL1": "101",
    "EDL2": "103",
    "EDL3": "104",
    "EDLZ": "107",
    "EDR1": "102",
    "EDR2": "105",
    "EDR3": "110",
    "EDRZ": "108",
    "EDSZ": "109",
}


@pytest.mark.parametrize("label", ACTION_LABELS)
def test_every_label_from_the_south_end(corridor, label):
    end = go(label, Pose("S", 90), corridor)
    expected = FROM_SOUTH[label]
    if label.startswith("GH"):
        assert end == expected
    else:
        assert corridor.office_of(end.place) == expected
        # entering a door leaves the robot facing into the office, away from the hallway
        junction = next(iter(corridor.graph.adj[end.place]))
        assert end.heading == pytest.approx(corridor.heading_to(junction, end.place))


def test_table_covers_all_fifteen_labels():
    assert set(FROM_SOUTH) == set(ACTION_LABELS) and len(ACTION_LABELS) == 15


@pytest.mark.parametrize("label", ACTION_LABELS)
def test_facing_a_wall_nothing_executes(corridor, label):
    # S is a dead end; facing south there is no hallway, door or branch ahead or beside
    assert go(label, Pose("S", 270), corridor) is None


def test_branch_beside_the_robot_does_not_count(corridor):
    # standing at X1 facing north, L1 is beside the robot: the first left is E's
    assert go("GHL1", Pose("X1", 90), corridor) == Pose("E", 180)
    assert go("GHR1", Pose("X1", 90), corridor) == Pose("X2", 0)
    assert go("GHR2", Pose("X1", 90), corridor) == Pose("E", 0)
    assert go("GHL2", Pose("X1", 90), corridor) is None


def test_doors_behind_do_not_count(corridor):
    assert corridor.office_of(go("EDL1", Pose("X1", 90), corridor).place) == "104"
    assert corridor.office_of(go("EDR1", Pose("X1", 90), corridor).place) == "105"


def test_ordinal_beyond_what_exists_is_none(corridor):
    assert go("EDL3", Pose("X1", 90), corridor) is None  # only 104 and 107 lie ahead on the left
    assert go("GHR2", Pose("X2", 90), corridor) is None  # only E's right branch is ahead


def test_door_and_hallway_at_the_same_place_are_counted_apart(corridor):
    # X2 has both hallway R2 and door 110 on the right
    assert go("GHR1", Pose("X1", 90), corridor) == Pose("X2", 0)
    assert corridor.office_of(go("EDR2", Pose("X1", 90), corridor).place) == "110"


def test_z_labels_need_the_branch_at_the_end(corridor):
    # walking east from L1 the hallway runs straight through X1 to the dead end R1: nothing at R1
    for label in ("GHLZ", "GHRZ", "EDLZ", "EDRZ", "EDSZ"):
        assert go(label, Pose("L1", 0), corridor) is None
    # but the crossing hallway at X1 counts as the first on each side
    assert go("GHL1", Pose("L1", 0), corridor) == Pose("X1", 90)
    assert go("GHR1", Pose("L1", 0), corridor) == Pose("X1", 270)


def test_z_label_when_already_at_the_end(corridor):
    # standing at E facing the end wall, the end is where the robot is
    assert go("GHLZ", Pose("E", 90), corridor) == Pose("E", 180)
    assert corridor.office_of(go("EDSZ", Pose("E", 90), corridor).place) == "109"
    # ...but ordinals need something ahead, and there is nothing ahead
    assert go("GHL1", Pose("E", 90), corridor) is None


@pytest.mark.parametrize("label", ACTION_LABELS)
def test_nothing_executes_from_inside_an_office(corridor, label):
    door = go("EDL1", Pose("S", 90), corridor)
    assert go(label, door, corridor) is None


def test_turning_into_a_new_hallway_then_continuing(corridor):
    moves, failed = execute_sequence(["GHR1", "EDSZ"], Pose("S", 90), corridor)
    assert failed == 1  # R1 is a dead end with no door ahead
    moves, failed = execute_sequence(["GHRZ", "GHLZ"], Pose("S", 90), corridor)
    assert failed == 1 and moves[0].end == Pose("E", 0)
    moves, failed = execute_sequence(["GHR2", "EDL1"], Pose("S", 90), corridor)
    assert failed == 1  # the hallway to R2 has no doors


def test_move_path_runs_along_the_track(corridor):
    move = execute("EDR2", Pose("S", 90), corridor)
    assert move.path[0] == "S" and move.path[-1] == move.end.place
    assert "X1" in move.path and "X2" not in move.path
    for a, b in zip(move.path, move.path[1:]):
        assert corridor.graph.has_edge(a, b)


def test_unknown_label_and_foreign_pose_raise(corridor):
    with pytest.raises(UnknownLabelError, match="GHX9"):
        go("GHX9", Pose("S", 90), corridor)
    with pytest.raises(UnknownLabelError, match="not on map"):
        go("GHL1", Pose("nowhere", 90), corridor)


def test_walk_follows_straight_through_intersections(corridor):
    places = [p for p, _ in forward_walk(corridor, Pose("S", 90))]
    assert places[0] == "S" and places[-1] == "E"
    assert {"X1", "X2"} <= set(places)


@pytest.mark.parametrize(
    "angle, side",
    [
        (0, "ahead"),
        (44, "ahead"),
        (90, "left"),
        (-90, "right"),
        (180, "behind"),
        (-170, "behind"),
        (270, "right"),
        (136, "behind"),
    ],
)
def test_relative_side(angle, side):
    assert relative_side(angle) == side
