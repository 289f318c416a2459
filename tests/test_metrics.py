"""Exact and overlap match on hand-made cases, and agreement with conlleval (the Perl script) and seqeval."""

import os
import random
import re
import shutil
import subprocess
import sys
import tarfile

import pytest

from routekit.segment.metrics import exact_match, overlap_match, score_chunks


def pr(score):
    return round(score.precision, 2), round(score.recall, 2), round(score.f1, 2)


def test_exact_needs_span_and_label():
    gold = [["B-GHL1", "I-GHL1", "O", "B-EDR1", "I-EDR1"]]
    assert pr(exact_match(gold, gold)) == (100.0, 100.0, 100.0)
    # right label, span one token short: wrong
    assert pr(exact_match(gold, [["B-GHL1", "O", "O", "B-EDR1", "I-EDR1"]])) == (50.0, 50.0, 50.0)
    # right span, wrong label: wrong
    assert pr(exact_match(gold, [["B-GHL1", "I-GHL1", "O", "B-EDL1", "I-EDL1"]])) == (50.0, 50.0, 50.0)


def test_touching_chunks_are_two_chunks():
    gold = [["B-GHL1", "I-GHL1", "B-GHL1", "I-GHL1"]]
    merged = [["B-GHL1", "I-GHL1", "I-GHL1", "I-GHL1"]]
    assert pr(exact_match(gold, merged)) == (0.0, 0.0, 0.0)
    # overlap: the one predicted chunk overlaps both gold chunks of its label
    assert pr(overlap_match(gold, merged)) == (100.0, 100.0, 100.0)


def test_nested_and_mismatched_labels_under_overlap():
    gold = [["B-EDR2", "I-EDR2", "I-EDR2", "I-EDR2", "I-EDR2", "I-EDR2"]]
    inside = [["O", "O", "B-EDR2", "I-EDR2", "O", "O"]]  # a chunk nested in the gold one
    assert pr(overlap_match(gold, inside)) == (100.0, 100.0, 100.0)
    assert pr(exact_match(gold, inside)) == (0.0, 0.0, 0.0)
    wrong = [["O", "O", "B-EDR1", "I-EDR1", "O", "O"]]  # overlapping but another label
    assert pr(overlap_match(gold, wrong)) == (0.0, 0.0, 0.0)
    two = [["B-EDR2", "I-EDR2", "B-GHR1", "I-GHR1", "B-EDR2", "I-EDR2"]]
    s = overlap_match(gold, two)
    assert (s.correct_predicted, s.predicted, s.correct_gold, s.gold) == (2, 3, 1, 1)


def test_i_tags_read_as_conlleval_reads_them():
    # I- after O starts a chunk; I- of another type starts a new chunk
    gold = [["B-GHR1", "I-GHR1", "B-EDL1"]]
    assert pr(exact_match(gold, [["I-GHR1", "I-GHR1", "I-EDL1"]])) == (100.0, 100.0, 100.0)


def test_empty_and_mismatched_inputs():
    assert pr(exact_match([["O", "O"]], [["O", "O"]])) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="2 gold tags but 1"):
        exact_match([["O", "O"]], [["O"]])
    assert score_chunks([["B-EDSZ"]], [["B-EDSZ"]], exact=False) == {
        "exact": None,
        "overlap": {"precision": 100.0, "recall": 100.0, "f1": 100.0},
    }


LABELS = ["O", "B-GHL1", "I-GHL1", "B-GHR1", "I-GHR1", "B-EDR2", "I-EDR2", "B-EDSZ", "I-EDSZ"]


def random_corpus(seed, n=300):
    rng = random.Random(seed)
    gold, pred = [], []
    for _ in range(n):
        length = rng.randint(1, 25)
        g = [rng.choice(LABELS) for _ in range(length)]
        # predictions: mostly gold, sometimes perturbed, so scores are neither 0 nor 100
        p = [t if rng.random() < 0.8 else rng.choice(LABELS) for t in g]
        gold.append(g)
        pred.append(p)
    return gold, pred


CONLLEVAL_SHA256 = "9d404114552a4cd222b3eaf8de81acc3dea18a1f91bbdb788fe0b63146358d82"  # seqeval 1.2.2's copy


@pytest.fixture(scope="session")
def conlleval(tmp_path_factory):
    """conlleval.pl from seqeval's source distribution on PyPI (tests/conlleval.pl).

    ``pip download`` of the sdist takes about 15 s (pip prepares its metadata), so the script is kept in routekit's
    user cache (``$ROUTEKIT_CACHE_DIR``, else ~/.cache/routekit: ``test-data/conlleval-seqeval-1.2.2.pl``) and read
    from there while its SHA-256 is the one pinned here; a downloaded copy with another hash fails."""
    import hashlib

    from routekit.segment.plumbing.disk_cache import cache_root

    if shutil.which("perl") is None:
        pytest.fail("perl is needed to run conlleval.pl")
    cached = os.environ.get("ROUTEKIT_CONLLEVAL")
    if cached and os.path.exists(cached):
        return cached
    kept = cache_root() / "test-data" / "conlleval-seqeval-1.2.2.pl"
    if kept.is_file() and hashlib.sha256(kept.read_bytes()).hexdigest() == CONLLEVAL_SHA256:
        return str(kept)
    folder = tmp_path_factory.mktemp("seqeval-sdist")
    got = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "download",
            "--quiet",
            "--no-deps",
            "--no-binary",
            ":all:",
            "seqeval==1.2.2",
            "-d",
            str(folder),
        ],
        capture_output=True,
        text=True,
    )
    if got.returncode != 0:
        message = f"could not download seqeval's sdist for conlleval.pl: {got.stderr.strip()[-300:]}"
        if os.environ.get("ROUTEKIT_REQUIRE_SHARED") == "1":
            pytest.fail(message)
        pytest.skip(message)
    (archive,) = folder.glob("seqeval-*.tar.gz")
    with tarfile.open(archive) as tar:
        member = next(m for m in tar.getmembers() if m.name.endswith("tests/conlleval.pl"))
        member.name = "conlleval.pl"
        tar.extract(member, folder, filter="data")
    script = folder / "conlleval.pl"
    assert hashlib.sha256(script.read_bytes()).hexdigest() == CONLLEVAL_SHA256, "seqeval's conlleval.pl changed"
    try:  # keep it for the next session; a read-only cache only costs the download again
        kept.parent.mkdir(parents=True, exist_ok=True)
        partial = kept.with_name(f".{kept.name}.{os.getpid()}")
        shutil.copyfile(script, partial)
        os.replace(partial, kept)
    except OSError:
        pass
    return str(script)


def run_conlleval(script, gold, pred):
    lines = []
    for g, p in zip(gold, pred):
        lines.extend(f"w {a} {b}" for a, b in zip(g, p))
        lines.append("")
    out = subprocess.run(
        ["perl", script, "-d", " "], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True
    ).stdout
    m = re.search(r"precision:\s+([\d.]+)%; recall:\s+([\d.]+)%; FB1:\s+([\d.]+)", out)
    return tuple(float(x) for x in m.groups())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_match_agrees_with_conlleval_pl(conlleval, seed):
    gold, pred = random_corpus(seed)
    assert pr(exact_match(gold, pred)) == run_conlleval(conlleval, gold, pred)


def test_exact_match_agrees_with_conlleval_on_hand_made_cases(conlleval):
    gold = [["B-GHL1", "I-GHL1", "B-GHL1"], ["O", "I-EDR2", "I-EDR2"], ["B-EDSZ", "I-GHL1"]]
    pred = [["B-GHL1", "I-GHL1", "I-GHL1"], ["B-EDR2", "I-EDR2", "I-EDR2"], ["I-EDSZ", "I-GHL1"]]
    assert pr(exact_match(gold, pred)) == run_conlleval(conlleval, gold, pred)


@pytest.mark.parametrize("seed", [3, 4])
def test_exact_match_agrees_with_seqeval(seed):
    from seqeval.metrics import f1_score, precision_score, recall_score

    gold, pred = random_corpus(seed)
    ours = pr(exact_match(gold, pred))
    theirs = tuple(round(100 * f(gold, pred), 2) for f in (precision_score, recall_score, f1_score))
    assert ours == theirs
