"""The 15 action labels of the CRF paper and BIO chunk handling.

The labels (Table 3 of *Semantic Discourse Segmentation and Labeling for Route
Instructions*) name one action with respect to one landmark:

* ``GH`` go to a hallway, ``ED`` enter a door;
* ``L`` / ``R`` / ``S`` the side (left, right, straight ahead);
* ``1``, ``2``, ``3`` the ordinal, ``Z`` the one at the end of the hallway.

Tokens carry BIO tags (``B-GHR1``, ``I-GHR1``, ``O``). Chunks are read with
conlleval semantics, so that exact match agrees with the official scorer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .plumbing.errors import UnknownLabelError

__all__ = [
    "ACTION_LABELS",
    "GO_HALL_LABELS",
    "ENTER_DOOR_LABELS",
    "BIO_TAGS",
    "Chunk",
    "chunks",
    "chunk_labels",
    "to_bioes",
    "from_bioes",
    "split_tag",
    "bio_problem",
    "check_action_label",
    "describe_label",
]

GO_HALL_LABELS = ("GHL1", "GHL2", "GHLZ", "GHR1", "GHR2", "GHRZ")
ENTER_DOOR_LABELS = ("EDL1", "EDL2", "EDL3", "EDLZ", "EDR1", "EDR2", "EDR3", "EDRZ", "EDSZ")
ACTION_LABELS = GO_HALL_LABELS + ENTER_DOOR_LABELS
"""The paper's 15 actions, in the order of its Table 3 grouped by kind."""

BIO_TAGS = ("O",) + tuple(f"{p}-{a}" for a in ACTION_LABELS for p in ("B", "I"))
"""Every token tag of the office domain: ``O`` then ``B-``/``I-`` of each action."""


@dataclass(frozen=True, order=True)
class Chunk:
    """A labelled token span ``[start, end)`` of one instruction."""

    start: int
    end: int
    label: str

    def overlaps(self, other: Chunk) -> bool:
        """True when the two spans share at least one token."""
        return self.start < other.end and other.start < self.end


def check_action_label(label: str, inventory: Sequence[str] = ACTION_LABELS) -> str:
    """Return ``label`` if it is in ``inventory``, else raise :class:`UnknownLabelError`."""
    if label not in inventory:
        raise UnknownLabelError(f"unknown action label {label!r} (expected one of {', '.join(inventory)})")
    return label


_ORDINALS = {"1": "first", "2": "second", "3": "third"}
_SIDES = {"L": "on the left", "R": "on the right", "S": "straight ahead"}


def describe_label(label: str) -> str:
    """What an action label means, in words (the CRF paper's Table 3 naming).

    Examples
    --------
    >>> describe_label("GHL1")
    'first hallway on the left'
    >>> describe_label("GHRZ")
    'turn right at the end of the hallway'
    >>> describe_label("EDRZ")
    'door on the right at the end of the hallway'
    >>> describe_label("EDSZ")
    'door straight ahead at the end of the hallway'
    """
    check_action_label(label)
    thing = "hallway" if label.startswith("GH") else "door"
    side, which = _SIDES[label[2]], label[3]
    if which == "Z":
        if thing == "hallway":
            return f"turn {'left' if label[2] == 'L' else 'right'} at the end of the hallway"
        return f"door {side} at the end of the hallway"
    return f"{_ORDINALS[which]} {thing} {side}"


def split_tag(tag: str) -> tuple[str, str | None]:
    """Split a BIO tag into its prefix and action: ``"B-GHR1" -> ("B", "GHR1")``, ``"O" -> ("O", None)``."""
    if tag == "O":
        return "O", None
    prefix, sep, action = tag.partition("-")
    if not sep or prefix not in ("B", "I") or not action:
        raise UnknownLabelError(f"malformed BIO tag {tag!r} (expected O, B-LABEL or I-LABEL)")
    return prefix, action


def chunks(tags: Sequence[str]) -> list[Chunk]:
    """Chunks of a BIO tag sequence, read as conlleval reads them.

    A chunk starts at ``B-X``, and also at ``I-X`` that follows ``O`` or a tag of
    another action (conlleval's ``startOfChunk``); it ends before ``O``, ``B-``
    or a tag of another action.

    Examples
    --------
    >>> chunks(["B-GHL1", "I-GHL1", "O", "I-EDR1", "B-EDR1"])
    [Chunk(start=0, end=2, label='GHL1'), Chunk(start=3, end=4, label='EDR1'), Chunk(start=4, end=5, label='EDR1')]
    """
    found: list[Chunk] = []
    start = None
    current = None
    for i, tag in enumerate(tags):
        prefix, action = split_tag(tag)
        if current is not None and (prefix != "I" or action != current):
            found.append(Chunk(start, i, current))
            current = None
        if prefix != "O" and current is None:
            start, current = i, action
    if current is not None:
        found.append(Chunk(start, len(tags), current))
    return found


def chunk_labels(tags: Sequence[str]) -> list[str]:
    """The action of each chunk, in order: the label sequence the back end executes."""
    return [c.label for c in chunks(tags)]


def to_bioes(tags: Sequence[str]) -> list[str]:
    """The same chunks in BIOES tags: ``S-X`` for a one-token chunk, ``B-X I-X ... E-X`` for a longer one.

    Chunks are read as :func:`chunks` reads them, so ``from_bioes(to_bioes(t))`` has the chunks of ``t``. Training a
    CRF on these tags (IOBES; Ratinov and Roth 2009) lets its first-order transitions see where a chunk ends, which
    BIO tags leave to the next token.

    Examples
    --------
    >>> to_bioes(["B-NP", "I-NP", "I-NP", "B-VP", "O", "B-NP"])
    ['B-NP', 'I-NP', 'E-NP', 'S-VP', 'O', 'S-NP']
    """
    out = ["O"] * len(tags)
    for c in chunks(tags):
        if c.end - c.start == 1:
            out[c.start] = f"S-{c.label}"
            continue
        out[c.start] = f"B-{c.label}"
        out[c.start + 1 : c.end - 1] = [f"I-{c.label}"] * (c.end - c.start - 2)
        out[c.end - 1] = f"E-{c.label}"
    return out


_FROM_BIOES = {"B": "B", "I": "I", "S": "B", "E": "I"}


def from_bioes(tags: Sequence[str]) -> list[str]:
    """BIO tags of a BIOES sequence (``S-`` becomes ``B-``, ``E-`` becomes ``I-``); any sequence maps.

    Examples
    --------
    >>> from_bioes(["B-NP", "E-NP", "S-VP", "O", "E-NP"])
    ['B-NP', 'I-NP', 'B-VP', 'O', 'I-NP']
    """
    out = []
    for t in tags:
        if t == "O":
            out.append(t)
            continue
        prefix, sep, label = t.partition("-")
        if not sep or prefix not in _FROM_BIOES:
            raise UnknownLabelError(f"not a BIOES tag: {t!r}")
        out.append(f"{_FROM_BIOES[prefix]}-{label}")
    return out


def bio_problem(tags: Sequence[str], inventory: Sequence[str] | None = ACTION_LABELS) -> tuple[int, str] | None:
    """First problem of a gold BIO sequence, as ``(token index, message)``, or None.

    Gold annotation is strict: ``I-X`` must continue a chunk of ``X``; it may not
    follow ``O``, the start of the sequence, or a chunk of another action.
    ``inventory=None`` accepts any label (e.g. CoNLL-2000's NP, VP, ...).
    """
    previous = None
    for i, tag in enumerate(tags):
        try:
            prefix, action = split_tag(tag)
        except UnknownLabelError as exc:
            return i, exc.problem
        if action is not None and inventory is not None and action not in inventory:
            return i, f"unknown label {action!r} in tag {tag!r}"
        if prefix == "I":
            if previous is None:
                where = "at the start" if i == 0 else "after O"
                return i, f"{tag} {where} (an I- tag must continue a chunk of the same label)"
            if previous != action:
                return i, f"{tag} after a chunk of {previous} (an I- tag must continue a chunk of the same label)"
        previous = action
    return None
