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
"2nd", "last", "end", ... else ``-``), ``suffix3`` (last three characters,
lower-cased). Offsets past either end read as ``_B-1``, ``_B+1``, ... as in
CRF++.

CRFsuite always scores first-order transitions, so ``B`` only documents them;
a template without ``B`` is rejected so that the choice stays explicit.

Presets: :data:`PAPER_TEMPLATE` (the CRF paper's Table 2, the default),
:data:`RICH_TEMPLATE` (Table 2 plus lower-case, shape, ordinal and suffix
features) and :data:`CONLL_CHUNKING_TEMPLATE` (the usual CRF++ chunking
template: word and POS unigrams in a +-2 window and bigrams).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

from .errors import TemplateError

__all__ = [
    "Template",
    "compile_template",
    "PAPER_TEMPLATE",
    "RICH_TEMPLATE",
    "CONLL_CHUNKING_TEMPLATE",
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

PRESETS = {"paper": PAPER_TEMPLATE, "rich": RICH_TEMPLATE, "conll": CONLL_CHUNKING_TEMPLATE}

_ORDINALS = {
    "first": "1", "1st": "1", "one": "1",
    "second": "2", "2nd": "2", "two": "2",
    "third": "3", "3rd": "3", "three": "3",
    "last": "LAST", "final": "LAST",
    "end": "END", "ends": "END",
}
"""Words of the ``ordinal`` column: English only, no corpus's misspellings (``tests/test_lexicons.py``)."""
_MACRO = re.compile(r"%x\[\s*(-?\d+)\s*,\s*([A-Za-z_][A-Za-z0-9_]*|\d+)\s*\]")
DERIVED_COLUMNS = ("lower", "shape", "ordinal", "suffix3")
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


_DERIVE = {
    "lower": lambda toks: [t.lower() for t in toks],
    "shape": lambda toks: [word_shape(t) for t in toks],
    "ordinal": lambda toks: [ordinal_value(t) for t in toks],
    "suffix3": lambda toks: [t[-3:].lower() for t in toks],
}


@dataclass(frozen=True)
class Template:
    """A compiled template: for each feature, its name, the literal pieces and the ``(offset, column)`` macros.

    Call :meth:`extract` to turn one sequence into CRFsuite attribute lists.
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
        Each template is applied to the whole sequence at once (shifted column
        lists, one comprehension per template); no per-token dictionaries.
        """
        n = len(tokens)
        if n == 0:
            return []
        data: dict[int | str, list[str]] = {0: list(tokens)}
        for k, col in enumerate(extra_columns, start=1):
            if len(col) != n:
                raise ValueError(f"column {k} has {len(col)} values for {n} tokens")
            data[k] = list(col)
        max_off = self.max_offset
        left = [f"_B{-i}" for i in range(max_off, 0, -1)]
        right = [f"_B+{i}" for i in range(1, max_off + 1)]
        padded: dict[int | str, list[str]] = {}
        for col in self.columns:
            if col not in padded:
                if isinstance(col, str):
                    values = _DERIVE[col](tokens)
                elif col in data:
                    values = data[col]
                else:
                    raise ValueError(f"template reads column {col} but the data has {len(data)} column(s)")
                padded[col] = left + values + right
        per_feature: list[list[str]] = []
        for name, literals, macros in self.features:
            if not macros:
                per_feature.append([name + "=" + literals[0]] * n)
                continue
            shifted = [padded[col][max_off + off : max_off + off + n] for off, col in macros]
            if len(macros) == 1:
                (vals,) = shifted
                prefix, suffix = name + "=" + literals[0], literals[1]
                per_feature.append([prefix + v + suffix for v in vals] if suffix else [prefix + v for v in vals])
            else:
                head = name + "=" + literals[0]
                per_feature.append([head + _join(literals, combo) for combo in zip(*shifted)])
        return [list(t) for t in zip(*per_feature)]


def _join(literals: tuple[str, ...], values: tuple[str, ...]) -> str:
    out = []
    for lit, val in zip(literals[1:], values):
        out.append(val)
        out.append(lit)
    return "".join(out)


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
                raise TemplateError(f"template line {line!r}: only first-order 'B' transitions are supported", line=number)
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
