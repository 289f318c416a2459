"""The CRF paper's rule baseline (System 2, Section 4.2).

As the paper describes it:

* find all mentions of LEFT/RIGHT;
* for each, look nearby for an ordinal number, LAST or END (end of the hallway);
* for each, look nearby for a mention of DOOR: if there is one the action is
  entering a door, otherwise it is going to a hallway;
* if DOOR is mentioned at the end of an instruction without LEFT/RIGHT, the
  action is going straight into the room (EDSZ);
* put the labels together in the order of the mentions.

A dictionary maps words to concepts: "door", "office", "room", "doorway" and
their plurals to DOOR, "first"/"1st" to 1, and so on (:data:`CONCEPTS`).

Choices the paper leaves open, made here:

* *nearby*: each DOOR, ordinal, LAST or END mention belongs to one LEFT/RIGHT
  mention in its sentence -- the nearest one after it within
  :data:`FORWARD` tokens ("the second door on the right"), else the nearest
  one before it within :data:`BACKWARD` tokens ("turn left at the end"); a
  LEFT/RIGHT mention with several cues of a kind keeps the nearest;
* with no ordinal the action is the first (``1``); LAST and END both give
  ``Z``; a hallway ordinal above 2 becomes 2 (there is no GHL3);
* "at the end of an instruction" means the instruction's last DOOR mention,
  when no LEFT/RIGHT mention claimed it;
* like the paper's, it marks no B- boundaries: each action's tokens (from the
  first to the last cue word it used) are tagged ``I-<label>``, so exact
  match is not meaningful for it but overlap match is.
"""

from __future__ import annotations

from collections.abc import Sequence

from .tokenize import sentence_index

__all__ = ["RuleBaseline", "CONCEPTS", "FORWARD", "BACKWARD", "baseline_chunks"]

FORWARD = 6
BACKWARD = 4
CONCEPTS = {
    **{w: "LEFT" for w in ("left", "leftmost")},
    **{w: "RIGHT" for w in ("right", "rightmost")},
    **{w: "DOOR" for w in ("door", "doors", "office", "offices", "room", "rooms", "doorway", "doorways")},
    **{w: "1" for w in ("first", "1st")},
    **{w: "2" for w in ("second", "2nd")},
    **{w: "3" for w in ("third", "3rd")},
    "last": "LAST",
    "end": "END",
}
"""The concept dictionary: lower-cased word -> LEFT, RIGHT, DOOR, an ordinal, LAST or END.

English words only: no misspellings, which would be tuned to whichever corpus has them (the office corpus's
"rigth" was here; ``tests/test_lexicons.py`` checks every entry against WordNet)."""


def baseline_chunks(tokens: Sequence[str]) -> list[tuple[int, int, str]]:
    """The baseline's actions as ``(start, end, label)`` token spans, in order."""
    concepts = [CONCEPTS.get(t.lower()) for t in tokens]
    sent = sentence_index(tokens)
    sides = [i for i, c in enumerate(concepts) if c in ("LEFT", "RIGHT")]
    door_of: dict[int, int] = {}
    order_of: dict[int, int] = {}
    claimed_doors: set[int] = set()
    for j, c in enumerate(concepts):
        if c is None or c in ("LEFT", "RIGHT"):
            continue
        after = [i for i in sides if 0 < i - j <= FORWARD and sent[i] == sent[j]]
        before = [i for i in sides if 0 < j - i <= BACKWARD and sent[i] == sent[j]]
        owner = after[0] if after else (before[-1] if before else None)
        if owner is None:
            continue
        slot = door_of if c == "DOOR" else order_of
        if owner not in slot or abs(j - owner) < abs(slot[owner] - owner):
            slot[owner] = j
    found: list[tuple[int, int, str]] = []
    for i in sides:
        side = "L" if concepts[i] == "LEFT" else "R"
        door, order = door_of.get(i), order_of.get(i)
        which = "1" if order is None else concepts[order]
        which = "Z" if which in ("LAST", "END") else which
        if door is not None:
            label = f"ED{side}{which}"
            claimed_doors.add(door)
        else:
            label = f"GH{side}{min(int(which), 2) if which != 'Z' else 'Z'}"
        used = [i] + [j for j in (door, order) if j is not None]
        found.append((min(used), max(used) + 1, label))
    doors = [j for j, c in enumerate(concepts) if c == "DOOR"]
    if doors and doors[-1] not in claimed_doors and (not found or doors[-1] >= found[-1][1]):
        j = doors[-1]
        found.append((j, j + 1, "EDSZ"))
    return found


class RuleBaseline:
    """The paper's System 2 as an estimator: ``fit`` learns nothing, ``predict`` applies the rules.

    Examples
    --------
    >>> RuleBaseline().predict([["make", "the", "first", "left", ",", "then", "the", "second", "door", "on", "the", "right"]])
    [['O', 'O', 'I-GHL1', 'I-GHL1', 'O', 'O', 'O', 'I-EDR2', 'I-EDR2', 'I-EDR2', 'I-EDR2', 'I-EDR2']]
    """

    def fit(self, X=None, y=None) -> RuleBaseline:
        """No training: returns ``self``."""
        return self

    def get_params(self, deep: bool = True) -> dict:
        return {}

    def set_params(self, **params) -> RuleBaseline:
        if params:
            raise ValueError(f"RuleBaseline takes no parameters, got {sorted(params)}")
        return self

    def predict_one(self, tokens: Sequence[str]) -> list[str]:
        tags = ["O"] * len(tokens)
        for start, end, label in baseline_chunks(tokens):
            for j in range(start, end):
                tags[j] = f"I-{label}"
        return tags

    def predict(self, X: Sequence[Sequence[str]]) -> list[list[str]]:
        """``I-<label>`` tags over each action's cue words, ``O`` elsewhere."""
        return [self.predict_one(list(x)) for x in X]
