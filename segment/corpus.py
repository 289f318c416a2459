"""Annotated route-instruction corpora: JSON Lines, two-column CoNLL and bracketed text.

The canonical format is JSON Lines, one instruction per line::

    {"id": "a-017", "map": "floor-a", "start": {"place": "A3", "heading": 90},
     "goal": "A114", "text": "Take the first right. Enter the second door on the left.",
     "tokens": ["Take", "the", ...], "labels": ["B-GHR1", "I-GHR1", ...]}

``tokens`` are what :func:`routekit.segment.tokenize.tokenize` produces from ``text``;
``labels`` holds one BIO tag per token. Any further fields are kept in
``Instruction.extra`` and written back unchanged.

CoNLL is ``token<TAB>label`` per line with a blank line between instructions;
it carries no map, start or goal, so such instructions can be used to train
and score a chunker but not to follow directions.

The bracketed form is how instructions are written by hand::

    [GHR1 Go down the hall and take the first right.] [EDL2 Enter the second door on your left.]

Text outside brackets is tagged ``O``. A JSONL line may carry ``"markup"`` in
place of ``text``, ``tokens`` and ``labels``; readers expand it, and writers
always write the canonical fields. See ``annotations/README.md``.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .labels import ACTION_LABELS, bio_problem, chunks
from .plumbing.atomic_write import atomic_output
from .plumbing.errors import CorpusError
from .tokenize import sentence_index, tokenize_with_offsets

__all__ = [
    "Instruction",
    "read_jsonl",
    "write_jsonl",
    "read_conll",
    "write_conll",
    "read_corpus",
    "corpus_files",
    "parse_bracketed",
    "to_bracketed",
    "corpus_stats",
    "PAPER_TABLE3",
    "PAPER_CORPUS",
]

REQUIRED_FIELDS = ("id", "map", "start", "goal", "text", "tokens", "labels")


@dataclass(frozen=True)
class Instruction:
    """One route instruction with its gold BIO labels.

    ``start`` is ``(place id, heading in degrees)``; ``map`` names a map file
    (without ``.json``) in the corpus's ``maps/`` folder; ``goal`` is the office
    (or place) the directions lead to. The three are None for corpora that
    carry no map (CoNLL).
    """

    id: str
    tokens: tuple[str, ...]
    labels: tuple[str, ...]
    text: str | None = None
    map: str | None = None
    start: tuple[str, float] | None = None
    goal: str | None = None
    columns: tuple[tuple[str, ...], ...] = ()
    source: str | None = field(default=None, compare=False)
    line: int | None = field(default=None, compare=False)
    extra: dict = field(default_factory=dict, compare=False)

    def sequence(self) -> list:
        """The chunker's input: the tokens, or per-token tuples ``(token, column 1, ...)`` when there are
        further columns (e.g. CoNLL-2000's POS tags)."""
        if not self.columns:
            return list(self.tokens)
        return list(zip(self.tokens, *self.columns))

    def to_json(self) -> dict:
        """The instruction as the canonical JSON object."""
        obj = {
            "id": self.id,
            "map": self.map,
            "start": None if self.start is None else {"place": self.start[0], "heading": self.start[1]},
            "goal": self.goal,
            "text": self.text if self.text is not None else " ".join(self.tokens),
            "tokens": list(self.tokens),
            "labels": list(self.labels),
        }
        obj.update(self.extra)
        return obj


def _check_labels(tokens, labels, where: dict, inventory) -> None:
    if len(tokens) != len(labels):
        raise CorpusError(f"{len(tokens)} tokens but {len(labels)} labels", **where)
    if not tokens:
        raise CorpusError("empty instruction (no tokens)", **where)
    problem = bio_problem(labels, inventory)
    if problem is not None:
        i, message = problem
        raise CorpusError(f"token {i} ({tokens[i]!r}): {message}", **where)


def _instruction_from_json(obj, where: dict, inventory) -> Instruction:
    if not isinstance(obj, dict):
        raise CorpusError("expected a JSON object", **where)
    if "markup" in obj and not {"text", "tokens", "labels"} & obj.keys():
        if not isinstance(obj["markup"], str) or not obj["markup"].strip():
            raise CorpusError('field "markup" must be a non-empty string', **where)
        try:
            text, tokens, labels = parse_bracketed(obj["markup"], inventory=inventory)
        except CorpusError as exc:
            raise CorpusError(f"markup: {exc.problem}", **where) from None
        obj = {k: v for k, v in obj.items() if k != "markup"}
        obj.update(text=text, tokens=tokens, labels=labels)
    missing = [f for f in REQUIRED_FIELDS if f not in obj]
    if missing:
        raise CorpusError(f"missing field(s) {', '.join(missing)}", **where)
    for name in ("id", "map", "goal", "text"):
        if not isinstance(obj[name], str) or not obj[name].strip():
            raise CorpusError(f"field {name!r} must be a non-empty string", **where)
    start = obj["start"]
    if (
        not isinstance(start, dict)
        or not isinstance(start.get("place"), str)
        or isinstance(start.get("heading"), bool)
        or not isinstance(start.get("heading"), (int, float))
    ):
        raise CorpusError('field "start" must be {"place": str, "heading": number}', **where)
    tokens, labels = obj["tokens"], obj["labels"]
    for name, seq in (("tokens", tokens), ("labels", labels)):
        if not isinstance(seq, list) or not all(isinstance(t, str) and t for t in seq):
            raise CorpusError(f"field {name!r} must be a list of non-empty strings", **where)
    _check_labels(tokens, labels, where, inventory)
    extra = {k: v for k, v in obj.items() if k not in REQUIRED_FIELDS}
    return Instruction(
        id=obj["id"],
        tokens=tuple(tokens),
        labels=tuple(labels),
        text=obj["text"],
        map=obj["map"],
        start=(start["place"], float(start["heading"])),
        goal=obj["goal"],
        source=where["path"],
        line=where["line"],
        extra=extra,
    )


def _lines(path: Path) -> Iterator[tuple[int, str]]:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise CorpusError("no such file", path=path) from None
    except IsADirectoryError:
        raise CorpusError("is a directory, expected a file", path=path) from None
    for number, line in enumerate(raw.split(b"\n"), start=1):
        try:
            yield number, line.decode("utf-8").rstrip("\r")
        except UnicodeDecodeError as exc:
            raise CorpusError(f"not UTF-8 text (byte {exc.start})", path=path, line=number) from None


def read_jsonl(path, *, inventory: Sequence[str] | None = ACTION_LABELS) -> list[Instruction]:
    """Read a JSON Lines corpus, validating every line.

    Raises
    ------
    CorpusError
        On bad JSON, a missing or mistyped field, tokens and labels of different
        lengths, an unknown label, an ``I-`` tag that continues no chunk, or a
        duplicate id; the error names the file and line.
    """
    path = Path(path)
    found: list[Instruction] = []
    seen: dict[str, int] = {}
    for number, line in _lines(path):
        if not line.strip():
            continue
        where = {"path": path, "line": number}
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise CorpusError(f"bad JSON: {exc.msg} (column {exc.colno})", **where) from None
        inst = _instruction_from_json(obj, where, inventory)
        if inst.id in seen:
            raise CorpusError(f"duplicate id {inst.id!r} (first on line {seen[inst.id]})", **where)
        seen[inst.id] = number
        found.append(inst)
    return found


def write_jsonl(instructions: Iterable[Instruction], path) -> None:
    """Write instructions as JSON Lines, atomically."""
    with atomic_output(path) as fh:
        for inst in instructions:
            fh.write(json.dumps(inst.to_json(), ensure_ascii=False) + "\n")


def read_conll(path, *, inventory: Sequence[str] | None = ACTION_LABELS) -> list[Instruction]:
    """Read two-column CoNLL (``token<TAB>label``, blank line between instructions).

    Instructions get ids ``<file stem>-<n>`` (1-based) and no map, start or goal.
    A line of more than two columns keeps the middle ones as ``columns`` (so
    CoNLL-2000's ``word POS chunk`` reads with its POS tags); every line of an
    instruction must have the same number of columns.
    """
    path = Path(path)
    found: list[Instruction] = []
    tokens: list[str] = []
    labels: list[str] = []
    middle: list[list[str]] = []
    first_line = None

    def flush():
        if tokens:
            problem = bio_problem(labels, inventory)
            if problem is not None:
                i, message = problem
                # one token per line and no blank line inside an instruction
                raise CorpusError(message, path=path, line=first_line + i)
            found.append(
                Instruction(
                    id=f"{path.stem}-{len(found) + 1}",
                    tokens=tuple(tokens),
                    labels=tuple(labels),
                    columns=tuple(zip(*middle)) if middle and middle[0] else (),
                    source=str(path),
                    line=first_line,
                )
            )
        tokens.clear()
        labels.clear()
        middle.clear()

    for number, line in _lines(path):
        if not line.strip():
            flush()
            continue
        cols = line.split("\t") if "\t" in line else line.split()
        if len(cols) < 2 or not cols[0] or not cols[-1]:
            raise CorpusError("expected 'token<TAB>label'", path=path, line=number)
        if not tokens:
            first_line = number
        elif len(cols) - 2 != len(middle[0]):
            raise CorpusError(
                f"{len(cols)} columns, but the instruction began with {len(middle[0]) + 2}", path=path, line=number
            )
        tokens.append(cols[0])
        labels.append(cols[-1])
        middle.append(cols[1:-1])
    flush()
    return found


def write_conll(instructions: Iterable[Instruction], path) -> None:
    """Write instructions as CoNLL (token, any further columns, label; tab-separated), atomically."""
    with atomic_output(path) as fh:
        for inst in instructions:
            rows = zip(inst.tokens, *inst.columns, inst.labels)
            fh.write("".join("\t".join(row) + "\n" for row in rows))
            fh.write("\n")


CONLL_SUFFIXES = (".conll", ".txt", ".tsv", ".bio")


def corpus_files(path) -> list[Path]:
    """The corpus files a path stands for: itself, or every ``*.jsonl`` in a directory (sorted)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.jsonl"))
        if not files:
            raise CorpusError("no *.jsonl files in this directory", path=path)
        return files
    if not path.exists():
        raise CorpusError("no such file or directory", path=path)
    return [path]


def read_corpus(path, *, inventory: Sequence[str] | None = ACTION_LABELS) -> list[Instruction]:
    """Read a corpus directory (all its ``*.jsonl``) or one JSONL or CoNLL file.

    Ids must be unique across the files of a directory.

    Raises
    ------
    CorpusError
        On a malformed file, a duplicate id, or a corpus with no instructions at all.
    """
    found: list[Instruction] = []
    seen: dict[str, Instruction] = {}
    for file in corpus_files(path):
        reader = read_conll if file.suffix.lower() in CONLL_SUFFIXES else read_jsonl
        for inst in reader(file, inventory=inventory):
            if inst.id in seen:
                first = seen[inst.id]
                raise CorpusError(
                    f"duplicate id {inst.id!r} (first in {first.source}:{first.line})", path=file, line=inst.line
                )
            seen[inst.id] = inst
            found.append(inst)
    if not found:
        raise CorpusError("no instructions: the corpus is empty", path=path)
    return found


_BRACKET = re.compile(r"\[([A-Za-z0-9]+)\s+|\]")


def parse_bracketed(
    markup: str, *, inventory: Sequence[str] | None = ACTION_LABELS
) -> tuple[str, list[str], list[str]]:
    """Turn ``"[GHR1 take the first right.] [EDL2 then the second door on the left]"`` into text, tokens, BIO tags.

    The text is the markup without the brackets and labels. Each chunk must
    begin and end on token boundaries of :func:`routekit.segment.tokenize.tokenize`.

    Raises
    ------
    CorpusError
        On an unknown label, an unbalanced or nested bracket, an empty chunk,
        or a chunk edge inside a token.

    Examples
    --------
    >>> text, tokens, tags = parse_bracketed("Hi. [GHR1 Turn right.] [EDSZ Enter the door ahead.]")
    >>> text
    'Hi. Turn right. Enter the door ahead.'
    >>> list(zip(tokens, tags))[:4]
    [('Hi', 'O'), ('.', 'O'), ('Turn', 'B-GHR1'), ('right', 'I-GHR1')]
    """
    pieces: list[str] = []
    spans: list[tuple[int, int, str]] = []
    pos = 0
    length = 0
    open_at = None
    label = None
    for m in _BRACKET.finditer(markup):
        pieces.append(markup[pos : m.start()])
        length += m.start() - pos
        pos = m.end()
        if m.group(1) is not None:
            if open_at is not None:
                raise CorpusError(f"nested '[' at character {m.start()}")
            label = m.group(1)
            if inventory is not None and label not in inventory:
                raise CorpusError(f"unknown action label {label!r} at character {m.start()}")
            open_at = length
        else:
            if open_at is None:
                raise CorpusError(f"']' without '[' at character {m.start()}")
            spans.append((open_at, length, label))
            open_at = None
    if open_at is not None:
        raise CorpusError(f"'[{label}' is never closed")
    pieces.append(markup[pos:])
    raw = "".join(pieces)
    # Collapse runs of whitespace; keep a map from raw to collapsed offsets.
    text_chars: list[str] = []
    offset = np.zeros(len(raw) + 1, dtype=np.int64)
    for i, ch in enumerate(raw):
        offset[i] = len(text_chars)
        if ch.isspace():
            if text_chars and text_chars[-1] != " ":
                text_chars.append(" ")
        else:
            text_chars.append(ch)
    offset[len(raw)] = len(text_chars)
    text = "".join(text_chars).strip()
    toks = tokenize_with_offsets(text)
    starts = np.array([o for _, o in toks], dtype=np.int64)
    ends = starts + np.array([len(t) for t, _ in toks], dtype=np.int64)
    tags = ["O"] * len(toks)
    for a, b, lab in spans:
        a, b = int(offset[a]), int(offset[b])
        while b > a and text[b - 1 : b] == " ":
            b -= 1
        while a < b and text[a : a + 1] == " ":
            a += 1
        inside = np.flatnonzero((starts >= a) & (ends <= b))
        cut = np.flatnonzero((starts < b) & (ends > a) & ~((starts >= a) & (ends <= b)))
        if cut.size:
            raise CorpusError(f"chunk [{lab} ...] cuts token {toks[cut[0]][0]!r}; put the bracket between tokens")
        if not inside.size:
            raise CorpusError(f"chunk [{lab} ...] holds no token")
        tags[inside[0]] = f"B-{lab}"
        for i in inside[1:]:
            tags[i] = f"I-{lab}"
    return text, [t for t, _ in toks], tags


def to_bracketed(tokens: Sequence[str], tags: Sequence[str]) -> str:
    """The inverse view of :func:`parse_bracketed`: tokens joined by spaces with chunks bracketed."""
    out: list[str] = []
    spans = {c.start: c for c in chunks(tags)}
    i = 0
    while i < len(tokens):
        c = spans.get(i)
        if c is None:
            out.append(tokens[i])
            i += 1
        else:
            out.append(f"[{c.label} " + " ".join(tokens[c.start : c.end]) + "]")
            i = c.end
    return " ".join(out)


def corpus_stats(instructions: Sequence[Instruction]) -> dict:
    """The corpus figures the CRF paper reports in its Section 5 and Table 3.

    ``steps`` counts action chunks; ``cross_sentence_steps`` counts chunks that
    contain a sentence boundary (spaCy's sentencizer), the paper's "a sentence
    boundary was found in the middle of a step"; ``distinct_trigram_ratio`` is
    distinct lower-cased token trigrams over all trigrams, a check on variety.
    """
    label_counts: Counter = Counter()
    label_tokens: Counter = Counter()
    cross = 0
    steps = 0
    trigrams: Counter = Counter()
    for inst in instructions:
        sent = sentence_index(inst.tokens)
        for c in chunks(inst.labels):
            steps += 1
            label_counts[c.label] += 1
            label_tokens[c.label] += c.end - c.start
            if sent[c.start] != sent[c.end - 1]:
                cross += 1
        low = [t.lower() for t in inst.tokens]
        trigrams.update(zip(low, low[1:], low[2:]))
    total_tri = sum(trigrams.values())
    n = len(instructions)
    return {
        "instructions": n,
        "maps": len({i.map for i in instructions if i.map is not None}),
        "tokens": sum(len(i.tokens) for i in instructions),
        "steps": steps,
        "steps_per_instruction": round(steps / n, 3) if n else 0.0,
        "label_counts": {lab: label_counts[lab] for lab in sorted(label_counts, key=lambda l: -label_counts[l])},
        "label_mean_length": {
            lab: round(label_tokens[lab] / label_counts[lab], 1)
            for lab in sorted(label_counts, key=lambda l: -label_counts[l])
        },
        "cross_sentence_steps": cross,
        "distinct_trigram_ratio": round(len(trigrams) / total_tri, 4) if total_tri else 0.0,
    }


PAPER_TABLE3 = {
    "GHL1": (128, 8.5),
    "GHL2": (4, 7.7),
    "GHLZ": (36, 14.4),
    "GHR1": (175, 10.8),
    "GHR2": (5, 15.8),
    "GHRZ": (42, 13.6),
    "EDL1": (98, 10.5),
    "EDL2": (81, 12.3),
    "EDL3": (24, 13.9),
    "EDLZ": (28, 13.7),
    "EDR1": (69, 10.4),
    "EDR2": (55, 12.9),
    "EDR3": (6, 13.0),
    "EDRZ": (11, 16.4),
    "EDSZ": (55, 16.2),
}
"""The CRF paper's Table 3: ``{label: (steps, average length in tokens)}`` over its 427 instructions."""
PAPER_CORPUS = {"instructions": 427, "steps_per_instruction": 1.86, "cross_sentence_steps": 189}
"""The CRF paper's Section 5 corpus figures."""
