"""CRF++-style feature templates, compiled once and applied to token sequences.

A template is a list of lines in CRF++'s syntax::

    U00:%x[-4,0]          the word four tokens to the left
    U10:%x[-1,0]/%x[0,0]  the word pair (x[j-1], x[j])
    U20:%x[0,lower]       a derived column by name
    U99:                  no macro: a constant attribute, i.e. "the label alone" (no lexicalization)
    B                     first-order label transitions

``%x[row,col]``: ``row`` is the offset from the current token, ``col`` a column
index or name. Column 0 (``word``) is the token; columns 1, 2, ... are any
further columns the data carries (CoNLL-2000's POS is column 1, also called
``pos``). Derived columns, by name: ``lower``, ``shape`` (``Xx``, ``d``,
``x.``...), ``ordinal`` (``1``, ``2``, ``3``, ``LAST``, ``END`` for "first",
"2nd", "last", "end", ... else ``-``), ``prefix1`` ... ``prefix4`` and
``suffix1`` ... ``suffix4`` (the first or last one to four characters,
lower-cased; a shorter word is its whole lower case). Offsets past either end read as ``_B-1``, ``_B+1``, ... as in
CRF++.

CRFsuite always scores first-order transitions, so ``B`` only documents them;
a template without ``B`` is rejected so that the choice stays explicit.

Presets: :data:`PAPER_TEMPLATE` (the CRF paper's Table 2, the default),
:data:`RICH_TEMPLATE` (Table 2 plus lower-case, shape, ordinal and suffix
features), :data:`CONLL_CHUNKING_TEMPLATE` (the usual CRF++ chunking
template: word and POS unigrams in a +-2 window and bigrams) and
:data:`CONLL_RICH_TEMPLATE` (``conll-rich``: that plus the word's lower case, shape,
prefixes and suffixes, and word x POS pairs).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from operator import add, itemgetter

import numpy as np

from .plumbing.errors import TemplateError

__all__ = [
    "Template",
    "compile_template",
    "PAPER_TEMPLATE",
    "RICH_TEMPLATE",
    "CONLL_CHUNKING_TEMPLATE",
    "CONLL_RICH_TEMPLATE",
    "PRESETS",
    "ordinal_value",
    "word_shape",
]

PAPER_TEMPLATE = (
    "U00:",  # the label alone: no lexicalization
    "U01:%x[-4,0]",
    "U02:%x[-3,0]",
    "U03:%x[-2,0]",
    "U04:%x[-1,0]",
    "U05:%x[0,0]",
    "U06:%x[1,0]",
    "U07:%x[2,0]",
    "U08:%x[3,0]",
    "U09:%x[-1,0]/%x[0,0]",
    "U10:%x[0,0]/%x[1,0]",
    "B",
)
"""The CRF paper's Table 2: node features with no lexicalization, x[j-4..j+3], (x[j-1], x[j]), (x[j], x[j+1]);
first-order transitions. The default."""

RICH_TEMPLATE = PAPER_TEMPLATE[:-1] + (
    "U20:%x[-2,lower]",
    "U21:%x[-1,lower]",
    "U22:%x[0,lower]",
    "U23:%x[1,lower]",
    "U24:%x[2,lower]",
    "U25:%x[-1,lower]/%x[0,lower]",
    "U26:%x[0,lower]/%x[1,lower]",
    "U27:%x[0,shape]",
    "U28:%x[-1,ordinal]",
    "U29:%x[0,ordinal]",
    "U30:%x[1,ordinal]",
    "U31:%x[0,suffix3]",
    "B",
)
"""Table 2 plus lower-cased words in a +-2 window and pairs, word shape, ordinal flags and suffixes."""

CONLL_CHUNKING_TEMPLATE = (
    "U00:%x[-2,0]",
    "U01:%x[-1,0]",
    "U02:%x[0,0]",
    "U03:%x[1,0]",
    "U04:%x[2,0]",
    "U05:%x[-1,0]/%x[0,0]",
    "U06:%x[0,0]/%x[1,0]",
    "U10:%x[-2,1]",
    "U11:%x[-1,1]",
    "U12:%x[0,1]",
    "U13:%x[1,1]",
    "U14:%x[2,1]",
    "U15:%x[-2,1]/%x[-1,1]",
    "U16:%x[-1,1]/%x[0,1]",
    "U17:%x[0,1]/%x[1,1]",
    "U18:%x[1,1]/%x[2,1]",
    "U20:%x[-2,1]/%x[-1,1]/%x[0,1]",
    "U21:%x[-1,1]/%x[0,1]/%x[1,1]",
    "U22:%x[0,1]/%x[1,1]/%x[2,1]",
    "B",
)
"""CRF++'s chunking example template (CoNLL-2000): words and POS in a +-2 window, word bigrams, POS bi- and trigrams."""

CONLL_WORD_FORM_LINES = (
    "U30:%x[0,lower]",
    "U32:%x[0,shape]",
    "U40:%x[0,prefix1]",
    "U41:%x[0,prefix2]",
    "U42:%x[0,prefix3]",
    "U43:%x[0,prefix4]",
    "U44:%x[0,suffix1]",
    "U45:%x[0,suffix2]",
    "U46:%x[0,suffix3]",
    "U47:%x[0,suffix4]",
    "U50:%x[0,0]/%x[0,1]",
    "U51:%x[-1,1]/%x[0,0]",
    "U52:%x[0,0]/%x[1,1]",
    "U53:%x[-1,0]/%x[0,1]",
    "U54:%x[0,1]/%x[1,0]",
)
"""The current word's lower case, shape, prefixes and suffixes of one to four characters, and word x POS pairs."""

CONLL_WIDE_LINES = (
    "U60:%x[-3,1]",
    "U61:%x[3,1]",
    "U62:%x[-2,0]/%x[-1,0]",
    "U63:%x[1,0]/%x[2,0]",
    "U64:%x[-1,lower]",
    "U65:%x[1,lower]",
    "U66:%x[-1,shape]",
    "U67:%x[1,shape]",
    "U68:%x[-1,suffix3]",
    "U69:%x[1,suffix3]",
)
"""POS at +-3, the outer word bigrams, and the neighbours' lower case, shape and suffix (a candidate not chosen)."""

CONLL_RICH_TEMPLATE = CONLL_CHUNKING_TEMPLATE[:-1] + CONLL_WORD_FORM_LINES + ("B",)
"""CoNLL-2000 chunking, chosen on the last 10 % of train.txt's sentences (docs/front-end.md; with
:data:`CONLL_WIDE_LINES` added it scored higher at c2 = 1 but lower at 0.3): :data:`CONLL_CHUNKING_TEMPLATE` plus
:data:`CONLL_WORD_FORM_LINES`."""

PRESETS = {
    "paper": PAPER_TEMPLATE,
    "rich": RICH_TEMPLATE,
    "conll": CONLL_CHUNKING_TEMPLATE,
    "conll-rich": CONLL_RICH_TEMPLATE,
}

_ORDINALS = {
    "first": "1",
    "1st": "1",
    "one": "1",
    "second": "2",
    "2nd": "2",
    "two": "2",
    "third": "3",
    "3rd": "3",
    "three": "3",
    "last": "LAST",
    "final": "LAST",
    "end": "END",
    "ends": "END",
}
"""Words of the ``ordinal`` column: English only, no corpus's misspellings (``tests/test_lexicons.py``)."""
_MACRO = re.compile(r"%x\[\s*(-?\d+)\s*,\s*([A-Za-z_][A-Za-z0-9_]*|\d+)\s*\]")
_AFFIX_LENGTHS = (1, 2, 3, 4)
DERIVED_COLUMNS = ("lower", "shape", "ordinal") + tuple(
    f"{end}{n}" for end in ("prefix", "suffix") for n in _AFFIX_LENGTHS
)
COLUMN_ALIASES = {"word": 0, "pos": 1}


def ordinal_value(token: str) -> str:
    """``"1"``, ``"2"``, ``"3"``, ``"LAST"``, ``"END"`` for ordinal-like words, else ``"-"``."""
    return _ORDINALS.get(token.lower(), "-")


def word_shape(token: str) -> str:
    """Compressed shape: ``"Hallway" -> "Xx"``, ``"2nd" -> "dx"``, ``"."`` -> ``"."``."""
    out = []
    for ch in token:
        c = "X" if ch.isupper() else "x" if ch.isalpha() else "d" if ch.isdigit() else ch
        if not out or out[-1] != c:
            out.append(c)
    return "".join(out)


_shape_of = lru_cache(maxsize=1 << 16)(word_shape)  # interned: a corpus repeats few distinct words

_DERIVE = {
    "lower": lambda toks: [t.lower() for t in toks],
    "shape": lambda toks: [_shape_of(t) for t in toks],
    "ordinal": lambda toks: [_ORDINALS.get(t.lower(), "-") for t in toks],
    **{f"prefix{n}": (lambda toks, n=n: [t[:n].lower() for t in toks]) for n in _AFFIX_LENGTHS},
    **{f"suffix{n}": (lambda toks, n=n: [t[-n:].lower() for t in toks]) for n in _AFFIX_LENGTHS},
}


@dataclass(frozen=True)
class Template:
    """A compiled template: for each feature, its name, the literal pieces and the ``(offset, column)`` macros.

    Call :meth:`extract` to turn one sequence into CRFsuite attribute lists
    (:meth:`extract_many` for many sequences at once, optionally as UTF-8 bytes, which
    CRFsuite takes without re-encoding them).
    """

    lines: tuple[str, ...]
    features: tuple[tuple[str, tuple[str, ...], tuple[tuple[int, int | str], ...]], ...]
    columns: tuple[int | str, ...]
    max_offset: int = 0

    @property
    def n_columns(self) -> int:
        """How many data columns (word = 0, then extra columns) the template reads."""
        ints = [c for c in self.columns if isinstance(c, int)]
        return max(ints) + 1 if ints else 1

    def extract(self, tokens: Sequence[str], extra_columns: Sequence[Sequence[str]] = ()) -> list[list[str]]:
        """Attributes of each token: ``[["U05=door", "U09=the/door", ...], ...]``.

        ``extra_columns[k]`` is data column ``k + 1`` (e.g. POS tags), one value per token.
        Each template line is one column operation over the whole sequence (see :func:`_apply`);
        no per-token dictionaries.
        """
        return [list(t) for t in _apply(self, self._plan, [(tokens, extra_columns)], encoded=False)[0]]

    def extract_many(
        self,
        sequences: Iterable[tuple[Sequence[str], Sequence[Sequence[str]]]],
        *,
        encoded: bool = False,
        batch: int = 32,
    ) -> Iterator[list[tuple]]:
        """The attributes of :meth:`extract` for each ``(tokens, extra_columns)``, one tuple per token.

        ``encoded=True`` gives them as UTF-8 bytes, which CRFsuite's tagger and trainer take without
        converting them again. Sequences are processed ``batch`` at a time, so the per-call work is shared.

        Examples
        --------
        >>> t = compile_template(["U05:%x[0,0]", "U09:%x[-1,0]/%x[0,0]", "B"])
        >>> list(t.extract_many([(["enter", "door"], ()), (["go"], ())], encoded=True))
        [[(b'U05=enter', b'U09=_B-1/enter'), (b'U05=door', b'U09=enter/door')], [(b'U05=go', b'U09=_B-1/go')]]
        """
        plan = self._plan
        chunk: list = []
        for item in sequences:
            chunk.append(item)
            if len(chunk) == batch:
                yield from _apply(self, plan, chunk, encoded=encoded)
                chunk = []
        if chunk:
            yield from _apply(self, plan, chunk, encoded=encoded)

    @cached_property
    def _plan(self):
        return _plan(self)


def _plan(template: Template):
    """Each feature as ``(prefix, ((offset, column, literal after the macro), ...))``, plus the padding.

    ``U09:%x[-1,0]/%x[0,0]`` becomes ``("U09=", ((-1, 0, "/"), (0, 0, "")))``: the attribute of token ``j``
    is the prefix, then for each macro the column's value at ``j + offset`` followed by its literal.
    """
    features = []
    for name, literals, macros in template.features:
        features.append(
            (name + "=" + literals[0], tuple((off, col, lit) for (off, col), lit in zip(macros, literals[1:])))
        )
    m = template.max_offset
    left = [f"_B{-i}" for i in range(m, 0, -1)]
    right = [f"_B+{i}" for i in range(1, m + 1)]
    joinable = not any(_SEPARATOR in line for line in template.lines)
    return tuple(features), left, right, joinable


_SEPARATOR = "\0"
"""Ends each attribute in :func:`_apply`'s one joined string (a value containing it takes the slower path)."""


def _padded_columns(template: Template, sequences) -> tuple[dict, np.ndarray, list[int]]:
    """Each column the template reads over a batch of ``(tokens, extra_columns)``: ``(columns, real, lengths)``.

    ``columns[col]`` holds the sequences end to end, each padded with CRF++'s ``_B-k`` / ``_B+k`` so that an
    offset never reads a neighbour; ``real`` is the position of each real token in it; ``lengths`` the
    sequences' lengths.
    """
    _, left, right, _ = template._plan
    m = template.max_offset
    columns: dict = {col: [] for col in template.columns}
    starts, lengths = [], []
    width = 0  # length of the batch's padded sequence so far
    for tokens, extra_columns in sequences:
        n = len(tokens)
        for k, col in enumerate(extra_columns, start=1):
            if len(col) != n:
                raise ValueError(f"column {k} has {len(col)} values for {n} tokens")
        for col, out in columns.items():
            if isinstance(col, str):
                values = _DERIVE[col](tokens)
            elif col == 0 or n == 0:  # an empty sequence has no attributes, whatever columns it lacks
                values = tokens
            elif col <= len(extra_columns):
                values = extra_columns[col - 1]
            else:
                raise ValueError(f"template reads column {col} but the data has {len(extra_columns) + 1} column(s)")
            out += left
            out += values
            out += right
        starts.append(width + m)
        lengths.append(n)
        width += n + 2 * m
    real = np.concatenate([np.arange(s, s + n) for s, n in zip(starts, lengths)] + [np.zeros(0, np.int64)])
    return columns, real.astype(np.int64), lengths


def _apply(
    template: Template, plan, sequences: Sequence[tuple[Sequence[str], Sequence[Sequence[str]]]], *, encoded: bool
) -> list:
    """The template over a batch of ``(tokens, extra_columns)``: for each, a list of per-token attribute tuples.

    Each data or derived column is computed once, over the whole batch: the sequences end to
    end, each padded with CRF++'s ``_B-k`` / ``_B+k``, so that an offset never reads a neighbour. A column
    followed by a literal (``x/``) is built once and shared by every feature that reads it, and so is each
    shifted copy of it (one ``itemgetter`` gather per offset). All attributes of the batch are then one
    ``join`` of these copies (interleaved by slice assignment, a separator and the feature's prefix before
    each value), one UTF-8 ``encode`` if ``encoded`` (that of a concatenation is the concatenation of the
    encodings, and no character but NUL encodes to a zero byte) and one ``split``: C loops, no Python code
    per attribute.
    """
    features, left, right, joinable = plan
    sep = _SEPARATOR
    columns, real, lengths = _padded_columns(template, sequences)
    total = real.size
    if total == 0:
        return [[] for _ in lengths]
    joinable = joinable and not any(sep in "".join(values) for values in columns.values())
    gathers: dict = {}
    shifted: dict = {}

    def column_at(off, col, lit):  # for each real token j, the value at j + off followed by lit
        key = (off, col, lit)
        if key not in shifted:
            if off not in gathers:
                gathers[off] = (
                    itemgetter(*(real + off).tolist()) if total > 1 else (lambda v, i=int(real[0]) + off: (v[i],))
                )
            values = gathers[off](columns[col])
            shifted[key] = [v + lit for v in values] if lit else values
        return shifted[key]

    if joinable:
        pieces: list = [None] * (total * sum(1 + len(parts) for _, parts in features))
        base = 0
        for prefix, parts in features:
            stride = 1 + len(parts)
            end = base + total * stride
            pieces[base:end:stride] = [sep + prefix] * total
            for i, part in enumerate(parts, start=1):
                pieces[base + i : end : stride] = column_at(*part)
            base = end
        text = "".join(pieces)  # str join is several times faster than bytes join; then one encode
        flat = text.encode("utf-8").split(b"\0") if encoded else text.split(sep)
        per_feature = [flat[1 + f * total : 1 + (f + 1) * total] for f in range(len(features))]
    else:  # a value contains the separator: concatenate feature by feature instead
        per_feature = []
        for prefix, parts in features:
            acc = [prefix] * total
            for part in parts:
                acc = list(map(add, acc, column_at(*part)))
            per_feature.append([v.encode("utf-8") for v in acc] if encoded else acc)
    rows = list(zip(*per_feature))
    out, pos = [], 0
    for n in lengths:
        out.append(rows[pos : pos + n])
        pos += n
    return out


def compile_template(lines: Sequence[str] | str) -> Template:
    """Parse CRF++ template lines (a sequence, or text with one per line; lines starting with ``#`` are comments).

    Raises
    ------
    TemplateError
        (a ``ValueError``) On a line that is neither ``U...:`` nor ``B``, an
        unknown column name, a duplicate feature name, or a template without
        ``B``; it names the line.

    Examples
    --------
    >>> t = compile_template(["U00:", "U05:%x[0,0]", "U09:%x[-1,0]/%x[0,0]", "B"])
    >>> t.extract(["enter", "door"])
    [['U00=', 'U05=enter', 'U09=_B-1/enter'], ['U00=', 'U05=door', 'U09=enter/door']]
    """
    if isinstance(lines, str):
        lines = lines.splitlines()
    cleaned = []
    features = []
    names = set()
    has_b = False
    columns: list[int | str] = []
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cleaned.append(line)
        if line.startswith("B"):
            if not re.fullmatch(r"B\d*:?", line):
                raise TemplateError(
                    f"template line {line!r}: only first-order 'B' transitions are supported", line=number
                )
            has_b = True
            continue
        if not line.startswith("U") or ":" not in line:
            raise TemplateError(f"template line {line!r}: expected 'U<name>:<macros>' or 'B'", line=number)
        name, body = line.split(":", 1)
        if name in names:
            raise TemplateError(f"template line {line!r}: duplicate feature name {name!r}", line=number)
        names.add(name)
        literals: list[str] = []
        macros: list[tuple[int, int | str]] = []
        pos = 0
        for m in _MACRO.finditer(body):
            literals.append(body[pos : m.start()])
            col_text = m.group(2)
            if col_text.isdigit():
                col: int | str = int(col_text)
            elif col_text in COLUMN_ALIASES:
                col = COLUMN_ALIASES[col_text]
            elif col_text in DERIVED_COLUMNS:
                col = col_text
            else:
                raise TemplateError(
                    f"template line {line!r}: unknown column {col_text!r} "
                    f"(use a number, word, pos, or one of {', '.join(DERIVED_COLUMNS)})",
                    line=number,
                )
            macros.append((int(m.group(1)), col))
            columns.append(col)
            pos = m.end()
        literals.append(body[pos:])
        if "%x" in "".join(literals):
            raise TemplateError(f"template line {line!r}: malformed %x[row,col] macro", line=number)
        features.append((name, tuple(literals), tuple(macros)))
    if not has_b:
        raise TemplateError("template has no 'B' line; add 'B' for first-order transitions (CRFsuite always uses them)")
    if not features:
        raise TemplateError("template has no 'U' feature")
    max_offset = max((abs(off) for _, _, macros in features for off, _ in macros), default=0)
    return Template(tuple(cleaned), tuple(features), tuple(dict.fromkeys(columns)), max_offset)
