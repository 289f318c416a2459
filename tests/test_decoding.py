"""Decoders: exactness against brute force, legality, relation to plain Viterbi and to Algorithm 4.1."""

import itertools

import numpy as np
import pytest

from routekit.backend.actions import bind
from routekit.backend.crf_scores import viterbi
from routekit.backend.decoding import (
    LabelStructure,
    PoseTable,
    constrained_viterbi,
    end_distribution,
    execute_tags,
    paper_viterbi,
)
from routekit.backend.maps import Pose
from routekit.segment.labels import ACTION_LABELS

TAGS = ["O", "B-GHL1", "I-GHL1", "B-GHR1", "I-GHR1", "B-EDL1", "I-EDL1", "B-EDSZ", "I-EDSZ", "B-EDR2", "I-EDR2"]


def score_of(state, trans, path):
    return state[np.arange(len(path)), path].sum() + trans[path[:-1], path[1:]].sum()


def brute_force(state, trans, tags, start, go):
    """Every labelling, scored and executed: [(score, tags, end)] of the legal ones, best first."""
    n, L = state.shape
    found = []
    for path in itertools.product(range(L), repeat=n):
        labs = [tags[i] for i in path]
        end = execute_tags(labs, start, go)
        if end is not None:
            found.append((score_of(state, trans, np.array(path)), tuple(labs), end))
    return sorted(found, key=lambda x: -x[0])


def random_scores(rng, n, L, scale=2.0):
    return rng.normal(0, scale, (n, L)), rng.normal(0, scale, (L, L))


@pytest.fixture
def go(corridor):
    return bind(corridor)


@pytest.mark.parametrize("seed", range(12))
def test_exact_decoder_equals_brute_force(corridor, go, seed):
    rng = np.random.default_rng(seed)
    tags = TAGS[:7]  # 7 tags, up to 4 tokens: 2,401 labellings
    n = int(rng.integers(1, 5))
    state, trans = random_scores(rng, n, len(tags))
    start = [Pose("S", 90), Pose("X1", 90), Pose("L1", 0)][seed % 3]
    truth = brute_force(state, trans, tags, start, go)
    got = constrained_viterbi(state, trans, tags, start, go, k=5)
    assert [p.tags for p in got] == [t[1] for t in truth[:5]]
    assert np.allclose([p.score for p in got], [t[0] for t in truth[:5]])
    assert [p.end for p in got] == [t[2] for t in truth[:5]]


@pytest.mark.parametrize("seed", range(30))
def test_properties_on_random_scores(corridor, go, seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 9))
    state, trans = random_scores(rng, n, len(TAGS))
    start = Pose("S", 90)
    best = constrained_viterbi(state, trans, TAGS, start, go, k=1)
    unpruned = constrained_viterbi(state, trans, TAGS, start, go, k=1, prune=False)
    assert [p.tags for p in best] == [p.tags for p in unpruned]
    (top,) = best  # an all-O labelling is always legal, so there is a best
    # the output always executes, and ends where it says
    assert execute_tags(top.tags, start, go) == top.end
    assert top.score == pytest.approx(score_of(state, trans, np.array([TAGS.index(t) for t in top.tags])))
    # never below Algorithm 4.1, never above plain Viterbi
    paper = paper_viterbi(state, trans, TAGS, start, go)
    if paper is not None:
        assert execute_tags(paper.tags, start, go) == paper.end
        assert top.score >= paper.score - 1e-9
    _, free = viterbi(state, trans)
    assert top.score <= free + 1e-9
    # k best: sorted, distinct, all legal
    kbest = constrained_viterbi(state, trans, TAGS, start, go, k=6)
    scores = [p.score for p in kbest]
    assert scores == sorted(scores, reverse=True)
    assert len({p.tags for p in kbest}) == len(kbest)
    assert kbest[0].tags == top.tags
    assert all(execute_tags(p.tags, start, go) == p.end for p in kbest)


@pytest.mark.parametrize("seed", range(10))
def test_equals_plain_viterbi_when_every_action_is_legal(seed):
    rng = np.random.default_rng(200 + seed)
    state, trans = random_scores(rng, int(rng.integers(1, 15)), len(TAGS))
    anywhere = lambda action, pose: Pose("elsewhere", 0)  # noqa: E731  every action always executes
    path, score = viterbi(state, trans)
    (best,) = constrained_viterbi(state, trans, TAGS, Pose("s", 0), anywhere, prune=False)
    assert best.tags == tuple(TAGS[i] for i in path) and best.score == pytest.approx(score)
    paper = paper_viterbi(state, trans, TAGS, Pose("s", 0), anywhere)
    assert paper.tags == best.tags


def test_paper_viterbi_can_miss_the_best_legal_path(corridor, go):
    # Token 0 prefers B-GHR1 (turn into the doorless R1 stub). Algorithm 4.1 stores, for (token 1, O), only the
    # best predecessor's end -- inside the stub -- so at token 2 B-EDL1 cannot execute from anything it kept.
    # The exact decoder keeps (token 1, O) at the start pose too and finds O O B-EDL1 (door 101).
    tags = ["O", "B-GHR1", "B-EDL1"]
    state = np.array([[0.0, 3.0, -20.0], [0.0, -20.0, -20.0], [0.0, -20.0, 5.0]])
    trans = np.zeros((3, 3))
    paper = paper_viterbi(state, trans, tags, Pose("S", 90), go)
    (exact,) = constrained_viterbi(state, trans, tags, Pose("S", 90), go)
    assert paper.tags == ("B-GHR1", "O", "O") and paper.score == 3.0 and paper.end == Pose("X1", 0)
    assert exact.tags == ("O", "O", "B-EDL1") and exact.score == 5.0
    assert corridor.office_of(exact.end.place) == "101"
    assert brute_force(state, trans, tags, Pose("S", 90), go)[0][1] == exact.tags


def test_i_tag_after_o_executes_its_action(corridor, go):
    # conlleval reads I-EDL1 after O as the start of an EDL1 chunk, so it must execute
    end = execute_tags(["O", "I-EDL1", "I-EDL1"], Pose("S", 90), go)
    assert corridor.office_of(end.place) == "101"
    s = LabelStructure.of(["O", "B-EDL1", "I-EDL1", "I-GHR1"])
    assert s.starts[0, 2] and not s.starts[1, 2] and not s.starts[2, 2] and s.starts[2, 3]


def test_no_legal_labelling(corridor, go):
    # facing a wall, every action fails; with O excluded from the tags nothing is legal
    tags = ["B-GHL1", "I-GHL1"]
    state = np.zeros((2, 2))
    assert constrained_viterbi(state, np.zeros((2, 2)), tags, Pose("S", 270), go) == []
    assert paper_viterbi(state, np.zeros((2, 2)), tags, Pose("S", 270), go) is None
    assert end_distribution(state, np.zeros((2, 2)), tags, Pose("S", 270), go) == ({}, 0.0)


@pytest.mark.parametrize("seed", range(5))
def test_end_distribution_matches_brute_force(corridor, go, seed):
    rng = np.random.default_rng(300 + seed)
    tags = TAGS[:7]
    state, trans = random_scores(rng, 3, len(tags), scale=1.0)
    truth = brute_force(state, trans, tags, Pose("S", 90), go)
    weights = np.exp([t[0] for t in truth])
    expected = {}
    for w, (_, _, end) in zip(weights, truth):
        expected[end.place] = expected.get(end.place, 0.0) + w / weights.sum()
    got, legal = end_distribution(state, trans, tags, Pose("S", 90), go)
    assert got.keys() == expected.keys()
    for place in expected:
        assert got[place] == pytest.approx(expected[place])
    all_mass = sum(np.exp(score_of(state, trans, np.array(p))) for p in itertools.product(range(7), repeat=3))
    assert legal == pytest.approx(weights.sum() / all_mass)


def test_pose_table_reaches_everything_once(corridor, go):
    table = PoseTable(go, ACTION_LABELS)
    i = table.add(Pose("S", 90))
    assert table.add(Pose("S", 90)) == i and len(set(table.poses)) == len(table.poses)
    nxt = table.next
    for p, row in enumerate(nxt):
        for a, q in enumerate(row):
            expected = go(ACTION_LABELS[a], table.poses[p])
            assert (q == -1 and expected is None) or table.poses[q] == expected


@pytest.mark.parametrize("seed", range(40))
def test_pruned_decoder_with_early_exit_equals_brute_force(corridor, go, seed):
    """k=1 with pruning: the free-path shortcut, the repaired lower bound and the early exit once the best kept
    state's free completion executes must still return the best legal labelling (ties aside, its score)."""
    rng = np.random.default_rng(1000 + seed)
    tags = TAGS[:7]
    state, trans = random_scores(rng, int(rng.integers(2, 6)), len(tags))
    start = [Pose("S", 90), Pose("X1", 90), Pose("L1", 0)][seed % 3]
    truth = brute_force(state, trans, tags, start, go)
    got = constrained_viterbi(state, trans, tags, start, go)
    if not truth:
        assert got == []
        return
    (best,) = got
    assert best.score == pytest.approx(truth[0][0])
    assert best.score == pytest.approx(score_of(state, trans, np.array([tags.index(t) for t in best.tags])))
    assert best.end == execute_tags(best.tags, start, go)
