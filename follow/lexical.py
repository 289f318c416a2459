"""Lexical similarity between an SDC's landmark words and an object's name, from WordNet.

The follower grounds a landmark ("the couch", "the elevators") in the map's objects ("sofa", "elevator") by four
features: exact word match, lemma match, and WordNet's path and Wu-Palmer similarities (the original system's
WordNet feature was the best path similarity over all synset pairs of the two words).

WordNet comes from Debian's ``wordnet-base`` (``/usr/share/wordnet``), read with NLTK's ``WordNetCorpusReader``.
NLTK only reads a corpus under a folder of its search path and needs a ``lexnames`` file that the Debian package
lacks, so :func:`wordnet_reader` builds once, in the user cache dir, an ``nltk_data/corpora/wordnet`` folder with
copies of the database files and a ``lexnames`` generated from WordNet's lexicographer-file table (lexnames(5WN)).
Nothing is ever downloaded.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
import shutil
import warnings
from collections import deque
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from routekit.segment.plumbing.atomic_write import atomic_output, atomic_write_text
from routekit.segment.plumbing.disk_cache import cache_root
from routekit.segment.plumbing.errors import DataDirError

__all__ = ["SIMILARITY_FEATURES", "LexicalSimilarity", "landmark_similarity", "wordnet_reader", "DEFAULT_WORDNET"]

SIMILARITY_FEATURES: tuple[str, ...] = ("sim_exact", "sim_lemma", "sim_path", "sim_wup")

DEFAULT_WORDNET = "/usr/share/wordnet"

# WordNet 3.0's lexicographer files in file-number order (lexnames(5WN)); the syntactic category follows the prefix.
_LEXICOGRAPHER_FILES = (
    "adj.all adj.pert adv.all noun.Tops noun.act noun.animal noun.artifact noun.attribute noun.body noun.cognition "
    "noun.communication noun.event noun.feeling noun.food noun.group noun.location noun.motive noun.object "
    "noun.person noun.phenomenon noun.plant noun.possession noun.process noun.quantity noun.relation noun.shape "
    "noun.state noun.substance noun.time verb.body verb.change verb.cognition verb.communication verb.competition "
    "verb.consumption verb.contact verb.creation verb.emotion verb.motion verb.perception verb.possession "
    "verb.social verb.stative verb.weather adj.ppl"
).split()
_CATEGORY = {"noun": 1, "verb": 2, "adj": 3, "adv": 4}

_REQUIRED_FILES = tuple(
    f"{kind}.{pos}" for kind in ("index", "data") for pos in ("noun", "verb", "adj", "adv")
) + tuple(f"{pos}.exc" for pos in ("noun", "verb", "adj", "adv"))
_OPTIONAL_FILES = ("cntlist.rev", "index.sense")

# Words that never name a landmark: determiners, pronouns, prepositions, conjunctions.
_FUNCTION_WORDS = frozenset(
    """
a an the this that these those there here it its your you my our their his her them they we i me
some any each every all both either neither another other such what which who whose
of to at in on into onto from by with without for as near past through toward towards until till up down
over under between across along around behind before after beyond inside outside off out
and or but nor then so if when while than
is are be will should would can could shall just very
""".split()
)

_WORD = re.compile(r"[a-z0-9]+(?:'[a-z]+)?")


def lexnames_text() -> str:
    """The ``lexnames`` file NLTK's reader needs (``NN<TAB>name<TAB>category`` lines, lexnames(5WN)).

    Examples
    --------
    >>> lines = lexnames_text().splitlines()
    >>> len(lines), lines[6]
    (45, '06\\tnoun.artifact\\t1')
    """
    return "".join(f"{i:02d}\t{name}\t{_CATEGORY[name.split('.')[0]]}\n" for i, name in enumerate(_LEXICOGRAPHER_FILES))


def _source_manifest(source: Path) -> dict:
    """Names, sizes and modification times of the database files: the cache is rebuilt when they change."""
    missing = [name for name in _REQUIRED_FILES if not (source / name).is_file()]
    if missing:
        raise DataDirError(
            f"WordNet database not found (missing {', '.join(missing[:3])}"
            f"{', ...' if len(missing) > 3 else ''}); install it with `apt-get install wordnet-base`"
            " or point $ROUTEKIT_WORDNET at a WordNet 3.0 dict folder",
            path=source,
        )
    files = [name for name in _REQUIRED_FILES + _OPTIONAL_FILES if (source / name).is_file()]
    return {
        "source": str(source),
        "files": {name: [(source / name).stat().st_size, (source / name).stat().st_mtime_ns] for name in files},
    }


def _build_corpus_folder(source: Path, corpus: Path, manifest: dict) -> None:
    """Copy the database files into ``corpus`` and write ``lexnames``; the manifest is written last."""
    corpus.mkdir(parents=True, exist_ok=True)
    for name in manifest["files"]:
        with open(source / name, "rb") as src, atomic_output(corpus / name, "wb", encoding=None) as dst:
            shutil.copyfileobj(src, dst)
    atomic_write_text(corpus / "lexnames", lexnames_text())
    atomic_write_text(corpus / "routekit-manifest.json", json.dumps(manifest, sort_keys=True))


def prepared_corpus(source: str | os.PathLike) -> Path:
    """The ``nltk_data`` folder holding ``corpora/wordnet`` for ``source``, built on first use and when it changes."""
    source = Path(source).resolve()
    manifest = _source_manifest(source)
    key = hashlib.sha1(str(source).encode()).hexdigest()[:12]
    nltk_data = cache_root() / "wordnet" / key / "nltk_data"
    corpus = nltk_data / "corpora" / "wordnet"
    stamp = corpus / "routekit-manifest.json"
    try:
        current = json.loads(stamp.read_text())
    except (OSError, ValueError):
        current = None
    if current != manifest:
        _build_corpus_folder(source, corpus, manifest)
    return nltk_data


_READERS: dict[Path, object] = {}


def wordnet_reader(*, path: str | os.PathLike | None = None):
    """NLTK's WordNet reader over Debian's ``wordnet-base``; built once per folder and process.

    Parameters
    ----------
    path : str or os.PathLike, optional
        WordNet's dict folder (``data.noun``, ``index.noun``, ...); default ``$ROUTEKIT_WORDNET`` or
        ``/usr/share/wordnet``.

    Raises
    ------
    DataDirError
        When the folder lacks WordNet's files (names the folder and the package to install). Never downloads.

    Examples
    --------
    >>> wn = wordnet_reader()
    >>> wn.get_version()
    '3.0'
    >>> wn.synset("sofa.n.01").wup_similarity(wn.synset("chair.n.01"))
    0.9
    """
    source = Path(path or os.environ.get("ROUTEKIT_WORDNET") or DEFAULT_WORDNET).resolve()
    reader = _READERS.get(source)
    if reader is None:
        reader = _READERS[source] = _open_reader(prepared_corpus(source))
    return reader


def _open_reader(nltk_data: Path):
    import nltk.data  # deferred: importing NLTK costs about a second
    from nltk.corpus.reader.wordnet import WordNetCorpusReader

    class _WordNet30Reader(WordNetCorpusReader):
        """The database is WordNet 3.0 itself: no sense mapping to 3.0 (which would need index.sense) is needed."""

        def map_wn(self, version="wordnet"):
            return None

        @functools.cache  # noqa: B019  (one reader per process: the cache lives as long as it does)
        def get_version(self):
            # NLTK re-reads the adjective data file on every call, and path / Wu-Palmer similarity call it for
            # every synset pair; the version of an open database cannot change, so it is read once.
            return super().get_version()

    if str(nltk_data) not in nltk.data.path:
        nltk.data.path.insert(0, str(nltk_data))  # NLTK reads corpora only under its search path
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="The multilingual functions are not available")
        return _WordNet30Reader(nltk.data.FileSystemPathPointer(str(nltk_data / "corpora" / "wordnet")), None)


def content_words(words: Sequence[str] | str) -> list[str]:
    """Lower-cased alphanumeric words of ``words`` (tokens or a name), function words and punctuation dropped.

    Examples
    --------
    >>> content_words(["the", "Elevators", ","])
    ['elevators']
    >>> content_words("office 7-203")
    ['office', '7', '203']
    """
    text = words if isinstance(words, str) else " ".join(words)
    return [w for w in _WORD.findall(text.lower()) if w not in _FUNCTION_WORDS]


class LexicalSimilarity:
    """Memoising scorer of a landmark's words against object names (features in :data:`SIMILARITY_FEATURES`).

    - ``sim_exact``: 1 if a landmark word (lower-cased) equals a word of the name;
    - ``sim_lemma``: 1 if a landmark lemma equals a name lemma (WordNet's morphy, noun then verb; the word itself
      when WordNet has no lemma for it, so ``sim_lemma >= sim_exact``);
    - ``sim_path``: the maximum of ``path_similarity`` over the noun synsets of the landmark's words x the name's
      words (0 when either side has none), the original system's WordNet feature;
    - ``sim_wup``: the same with ``wup_similarity`` (Wu & Palmer 1994).

    Function words are ignored; every word of a multi-word name is compared and the maximum taken. Adjacent word
    pairs that WordNet knows as one noun ("water fountain", "trash can") count as one more word for the synset
    features.

    Parameters
    ----------
    reader : nltk WordNetCorpusReader, optional
        Default :func:`wordnet_reader()`, opened on first use.
    memo_file : path, optional
        A JSON file of scores computed by earlier runs (:meth:`save` adds this run's): a pair found there is not
        scored again, so a process that meets only stored pairs never opens WordNet (opening it takes seconds).
        The file records the WordNet files and scoring code it was computed with and is ignored for others.

    Examples
    --------
    >>> sim = LexicalSimilarity()
    >>> sim.score(["the", "couch"], "sofa").tolist()
    [0.0, 0.0, 1.0, 1.0]
    >>> sim.score(["the", "chairs"], "chair").tolist()
    [0.0, 1.0, 1.0, 1.0]
    >>> sim.matrix(["the", "sofa"], ["chair", "blue floor"]).shape
    (2, 4)
    """

    def __init__(self, *, reader=None, memo_file=None):
        self.reader = reader
        self.memo_file = memo_file
        self._memo: dict | None = None
        self._new: dict = {}
        self._scores: dict[tuple[tuple[str, ...], str], np.ndarray] = {}
        self._lemmas: dict[str, str] = {}
        self._synsets: dict[str, tuple] = {}
        self._pairs: dict[tuple[str, str], tuple[float, float]] = {}
        self._up: dict = {}
        self._depth: dict = {}

    def _wordnet(self):
        if self.reader is None:
            self.reader = wordnet_reader()
        return self.reader

    def _lemma(self, word: str) -> str:
        if word not in self._lemmas:
            wn = self._wordnet()
            self._lemmas[word] = wn.morphy(word, "n") or wn.morphy(word, "v") or word
        return self._lemmas[word]

    def _noun_synsets(self, word: str) -> tuple:
        if word not in self._synsets:
            self._synsets[word] = tuple(self._wordnet().synsets(word, pos="n"))
        return self._synsets[word]

    def _synset_words(self, words: list[str]) -> list[str]:
        """The words plus adjacent pairs WordNet has as one noun (``water_fountain``)."""
        compounds = [f"{a}_{b}" for a, b in zip(words, words[1:]) if self._noun_synsets(f"{a}_{b}")]
        return words + compounds

    def _ancestors(self, synset) -> dict:
        """Fewest hypernym (or instance-hypernym) steps from ``synset`` up to each ancestor; itself at 0."""
        up = self._up.get(synset)
        if up is None:
            up, queue = {}, deque([(synset, 0)])
            while queue:
                s, d = queue.popleft()
                if s not in up:
                    up[s] = d
                    queue.extend((h, d + 1) for h in s.hypernyms() + s.instance_hypernyms())
            self._up[synset] = up
        return up

    def _depths(self, synset) -> tuple[int, int]:
        """NLTK's ``(min_depth(), max_depth())``, computed once per synset."""
        got = self._depth.get(synset)
        if got is None:
            got = self._depth[synset] = (synset.min_depth(), synset.max_depth())
        return got

    def _distance(self, s, t) -> int:
        """NLTK's ``shortest_path_distance``: fewest steps from s up to a common ancestor and down to t."""
        ds, dt = self._ancestors(s), self._ancestors(t)
        if len(ds) > len(dt):
            ds, dt = dt, ds
        return min(d + dt[a] for a, d in ds.items() if a in dt)

    def _synset_similarity(self, s, t) -> tuple[float, float]:
        """``(s.path_similarity(t), s.wup_similarity(t))`` for noun synsets, as NLTK defines them (WordNet 3.0's
        nouns share one root, so no root is simulated), from cached ancestor tables: the same values, far fewer
        graph walks. 0 when the two have no common ancestor."""
        ds, dt = self._ancestors(s), self._ancestors(t)
        common = ds.keys() & dt.keys()
        if not common:
            return 0.0, 0.0
        path = 1.0 / (min(ds[a] + dt[a] for a in common) + 1)
        min_depth = {a: self._depths(a)[0] for a in common}
        deepest = max(min_depth.values())
        lowest = sorted(a for a in common if min_depth[a] == deepest)
        subsumer = s if s in lowest else lowest[0]
        depth = self._depths(subsumer)[1] + 1
        wup = 2.0 * depth / (self._distance(s, subsumer) + self._distance(t, subsumer) + 2 * depth)
        return path, wup

    def _pair(self, a: str, b: str) -> tuple[float, float]:
        """Best (path, wup) similarity over the noun synsets of two words."""
        key = (a, b) if a <= b else (b, a)
        if key not in self._pairs:
            path = wup = 0.0
            for s in self._noun_synsets(a):
                for t in self._noun_synsets(b):
                    p, w = self._synset_similarity(s, t)
                    path, wup = max(path, p), max(wup, w)
            self._pairs[key] = (path, wup)
        return self._pairs[key]

    def score(self, words: Sequence[str], name: str) -> np.ndarray:
        """Features of one landmark against one object name: shape (4,), float64, each in [0, 1]."""
        key = (tuple(words), name)
        cached = self._scores.get(key)
        if cached is None:
            landmark, label = content_words(list(words)), content_words(name)
            stored = self._stored().get(_memo_key(landmark, label))
            cached = np.array(stored, dtype=float) if stored is not None else self._compute(landmark, label)
            if stored is None:
                self._new[_memo_key(landmark, label)] = [float(v) for v in cached]
            self._scores[key] = cached
        return cached.copy()

    # -- the similarities kept on disk ------------------------------------------------------------------------
    def _stored(self) -> dict:
        """The scores saved by :meth:`save` in earlier runs (``{}`` without ``memo_file``)."""
        if self._memo is None:
            self._memo = {}
            if self.memo_file is not None:
                try:
                    doc = json.loads(Path(self.memo_file).read_text(encoding="utf-8"))
                    if doc.get("wordnet") == self._memo_tag():
                        self._memo = dict(doc.get("scores", {}))
                except (OSError, ValueError, AttributeError):
                    pass
        return self._memo

    def _memo_tag(self) -> str:
        """What the stored scores were computed from: the WordNet folder's file manifest and this module's
        scoring source, so that another WordNet or another rule never reads them."""
        src = os.environ.get("ROUTEKIT_WORDNET", DEFAULT_WORDNET)
        try:
            manifest = json.dumps(_source_manifest(Path(src)), sort_keys=True)
        except (OSError, DataDirError):
            manifest = src
        code = Path(__file__).read_bytes()
        return hashlib.sha256(manifest.encode() + code).hexdigest()[:20]

    def save(self) -> None:
        """Add the scores computed in this run to ``memo_file`` (atomically; kept with the others), so that a later
        process scores the same landmark words against the same labels without opening WordNet."""
        if self.memo_file is None or not self._new:
            return
        self._memo = None
        merged = {**self._stored(), **self._new}
        try:
            atomic_write_text(self.memo_file, json.dumps({"wordnet": self._memo_tag(), "scores": merged}) + "\n")
        except OSError:
            return  # a memo that cannot be written is no error
        self._memo, self._new = merged, {}

    def _compute(self, landmark: list[str], name: list[str]) -> np.ndarray:
        out = np.zeros(len(SIMILARITY_FEATURES))
        if not landmark or not name:
            return out
        out[0] = float(bool(set(landmark) & set(name)))
        out[1] = float(bool({self._lemma(w) for w in landmark} & {self._lemma(w) for w in name}))
        pairs = [self._pair(a, b) for a in self._synset_words(landmark) for b in self._synset_words(name)]
        if pairs:
            out[2:] = np.max(np.asarray(pairs), axis=0)
        return np.clip(out, 0.0, 1.0)

    def matrix(self, words: Sequence[str], names: Sequence[str]) -> np.ndarray:
        """Features of one landmark against each name: shape ``(len(names), 4)``."""
        if not names:
            return np.zeros((0, len(SIMILARITY_FEATURES)))
        return np.stack([self.score(words, name) for name in names])


def _memo_key(landmark: Sequence[str], label: Sequence[str]) -> str:
    return " ".join(landmark) + "|" + " ".join(label)


def similarity_memo_file() -> Path:
    """Where :class:`LexicalSimilarity` keeps the scores of earlier runs (the user cache dir)."""
    return cache_root() / "wordnet-scores.json"


_SHARED: LexicalSimilarity | None = None


def landmark_similarity(words: Sequence[str], name: str) -> np.ndarray:
    """:meth:`LexicalSimilarity.score` on a module-wide scorer (WordNet from the default folder).

    Examples
    --------
    >>> float(landmark_similarity(["the", "sofa"], "chair")[3])
    0.9
    """
    global _SHARED
    if _SHARED is None:
        _SHARED = LexicalSimilarity()
    return _SHARED.score(words, name)
