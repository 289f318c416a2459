"""Execute an instruction's gold label sequence on its map and check it reaches the goal.

This is the paper's follow-through test applied to the annotation itself:
``routekit corpus check`` runs it on every instruction, so a corpus can only
claim a label sequence that the back end can actually follow.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from routekit.segment.corpus import Instruction
from routekit.segment.labels import chunk_labels
from routekit.segment.plumbing.errors import CorpusError
from routekit.segment.tokenize import tokenize

from .actions import Move, execute_sequence
from .maps import Map, Pose, load_maps

__all__ = ["GoldFailure", "follow_gold", "check_instructions", "maps_for", "start_pose"]


@dataclass(frozen=True)
class GoldFailure:
    """Why one instruction's gold labels do not lead to its goal."""

    id: str
    message: str
    source: str | None = None
    line: int | None = None

    def __str__(self) -> str:
        where = f"{self.source}:{self.line}: " if self.source else ""
        return f"{where}{self.id}: {self.message}"


def start_pose(inst: Instruction) -> Pose:
    """The instruction's start as a :class:`Pose`."""
    return Pose(inst.start[0], inst.start[1])


def maps_for(instructions: Sequence[Instruction], maps_dir) -> dict[str, Map]:
    """Load the maps the instructions name from ``maps_dir``; an unknown map is a corpus error."""
    maps_dir = Path(maps_dir)
    names = {i.map for i in instructions if i.map is not None}
    if not maps_dir.is_dir():
        return load_maps(maps_dir, names)  # raises, naming the folder it looked in
    available = {p.stem for p in maps_dir.glob("*.json")}
    for inst in instructions:
        if inst.map is not None and inst.map not in available:
            raise CorpusError(
                f"unknown map {inst.map!r} (no {inst.map}.json in {maps_dir})", path=inst.source, line=inst.line
            )
    return load_maps(maps_dir, names)


def follow_gold(inst: Instruction, floor: Map) -> tuple[list[Move], GoldFailure | None]:
    """Execute the gold chunks' labels from the start; the moves and the failure, if any."""
    fail = lambda msg: GoldFailure(inst.id, msg, inst.source, inst.line)  # noqa: E731
    pose = start_pose(inst)
    if pose.place not in floor.graph:
        return [], fail(f"start place {pose.place!r} is not on map {floor.name!r}")
    labels = chunk_labels(inst.labels)
    if not labels:
        return [], fail("no action chunk")
    moves, failed = execute_sequence(labels, pose, floor)
    if failed is not None:
        at = moves[-1].end if moves else pose
        return moves, fail(f"step {failed + 1} label {labels[failed]} cannot execute at pose {at}")
    office = floor.office_of(moves[-1].end.place)
    if office != inst.goal:
        got = f"office {office}" if office is not None else f"place {moves[-1].end.place} (no office)"
        return moves, fail(f"ends at {got}, goal {inst.goal}")
    return moves, None


def check_instructions(
    instructions: Sequence[Instruction], maps: dict[str, Map], *, tokens: bool = True
) -> list[GoldFailure]:
    """Every failure of the corpus: gold paths that do not reach the goal and, with ``tokens``, texts whose
    stored tokens are not what routekit's tokenizer makes of them."""
    failures = []
    for inst in instructions:
        if tokens and inst.text is not None:
            mine = tokenize(inst.text)
            if tuple(mine) != inst.tokens:
                k = next(
                    (i for i, (a, b) in enumerate(zip(mine, inst.tokens)) if a != b), min(len(mine), len(inst.tokens))
                )
                failures.append(
                    GoldFailure(
                        inst.id, f"tokens differ from routekit's tokenizer at token {k}", inst.source, inst.line
                    )
                )
                continue
        if inst.map is None:
            continue
        _, failure = follow_gold(inst, maps[inst.map])
        if failure is not None:
            failures.append(failure)
    return failures
