"""The hand-written word lists hold English words only, not the misspellings of one corpus.

A lexicon entry such as "rigth" (RIGHT) or "secnd" (2) helps only on the corpus that has that typo -- the office
corpus, which routekit's authors wrote -- and makes its figures claims about our own writing. Every entry must be an
English word: a WordNet lemma (``/usr/share/wordnet``, Debian's ``wordnet-base``) after WordNet's own morphological
rules (morphy(7WN): exception lists, then suffix detachment), or one of the closed-class words WordNet leaves out by
design (it holds only nouns, verbs, adjectives and adverbs): the prepositions, pronouns and determiners below.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pytest
from conftest import OFFICE

from routekit.segment import baseline, features, sdc

WORDNET = Path("/usr/share/wordnet")
POS = ("noun", "verb", "adj", "adv")
# morphy(7WN), "Rules of Detachment"
DETACHMENT = {
    "noun": (
        ("s", ""),
        ("ses", "s"),
        ("xes", "x"),
        ("zes", "z"),
        ("ches", "ch"),
        ("shes", "sh"),
        ("men", "man"),
        ("ies", "y"),
    ),
    "verb": (("s", ""), ("ies", "y"), ("es", "e"), ("es", ""), ("ed", "e"), ("ed", ""), ("ing", "e"), ("ing", "")),
    "adj": (("er", ""), ("est", ""), ("er", "e"), ("est", "e")),
    "adv": (),
}
# closed-class English words, which WordNet does not list
FUNCTION_WORDS = frozenset(
    """to from into onto toward towards until beside the my your his her their you yourself
""".split()
)

LEXICONS = {
    "baseline.CONCEPTS": set(baseline.CONCEPTS),
    "features ordinal column": set(features._ORDINALS),
    "sdc.SPATIAL_RELATIONS": set(sdc.SPATIAL_RELATIONS),
    "sdc.MOTION_VERBS": set(sdc.MOTION_VERBS),
    "sdc thing words": set().union(*sdc._THING_WORDS.values()),
    "sdc ordinal words": set(sdc._ORDINAL_WORDS),
    "sdc figures and determiners": set(sdc._FIGURES | sdc._DETERMINERS),
}


@lru_cache(maxsize=1)
def wordnet() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """WordNet's lemmas and its exception forms (inflected form -> base forms), per part of speech."""
    if not (WORDNET / "index.noun").is_file():
        pytest.skip(f"WordNet not found at {WORDNET} (install wordnet-base)")
    lemmas, exceptions = {}, {}
    for pos in POS:
        with open(WORDNET / f"index.{pos}", encoding="utf-8") as f:
            lemmas[pos] = {line.split(" ", 1)[0] for line in f if not line.startswith(" ")}
        exc: dict[str, set[str]] = {}
        with open(WORDNET / f"{pos}.exc", encoding="utf-8") as f:
            for line in f:
                form, *bases = line.split()
                exc.setdefault(form, set()).update(bases)
        exceptions[pos] = exc
    return lemmas, exceptions


def is_english(word: str) -> bool:
    """A WordNet lemma by morphy's rules, or a closed-class word."""
    if word in FUNCTION_WORDS:
        return True
    lemmas, exceptions = wordnet()
    for pos in POS:
        if word in lemmas[pos] or exceptions[pos].get(word, set()) & lemmas[pos]:
            return True
        if any(
            word.endswith(suf) and word[: len(word) - len(suf)] + rep in lemmas[pos] for suf, rep in DETACHMENT[pos]
        ):
            return True
    return False


def test_the_english_check_rejects_the_office_corpus_typos():
    # the typos that were in the lexicons, and others the office corpus has, are not English; their words are
    assert not any(is_english(w) for w in ("rigth", "secnd", "seond", "lft", "rihgt", "frist", "corrider"))
    assert all(is_english(w) for w in ("right", "second", "doors", "offices", "ends", "hallways", "towards"))


@pytest.mark.parametrize("name", sorted(LEXICONS))
def test_every_lexicon_entry_is_english(name):
    not_english = sorted(w for w in LEXICONS[name] if not w.isdigit() and not is_english(w))
    assert not_english == [], f"{name} holds words that are not English: {not_english}"


def test_no_lexicon_entry_is_a_non_english_office_token():
    from routekit.segment.corpus import read_corpus

    office = {t.lower() for i in read_corpus(OFFICE) for t in i.tokens}
    typos = {t for t in office if t.isalpha() and not is_english(t)}
    assert len(typos) > 10  # the corpus does have typos ("rigth", "secnd", "frist", ...)
    for name, words in LEXICONS.items():
        assert not (words & typos), f"{name} holds office-corpus typos: {sorted(words & typos)}"
