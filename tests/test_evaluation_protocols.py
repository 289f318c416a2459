"""Evaluation code that would report wrong science must fail here.

A *memorising* front end returns the gold labels of every sequence it was trained on and nothing (all ``O``, no
SDCs) for any other. Run through an evaluation, it can score only on test items that reached its training data, so
its score must equal its score on text it never saw: that proves no test item (or, for grouped folds, no item of a
test group) is trained on. Follow-through success is checked on hand-made labellings that end at the goal, at another
office, in the hallway in front of the goal's door, and on no legal path, and recounted independently on a real run.
"""

from __future__ import annotations

import pytest
from conftest import OFFICE
from sklearn.base import BaseEstimator

from routekit.backend.actions import execute_sequence
from routekit.backend.comparison import compare_front_ends, decode_fold, follows_through
from routekit.backend.gold_paths import maps_for
from routekit.backend.maps import Pose
from routekit.segment.corpus import Instruction, read_corpus
from routekit.segment.cross_validation import complement, cross_val_predict, cross_validate, fold_indices
from routekit.segment.labels import chunk_labels
from routekit.segment.metrics import exact_match, overlap_match
from routekit.segment.sdc import Sdc, Span, score_sdcs
from routekit.segment.sdc_tagger import cross_validate_sdcs


def _key(sequence) -> tuple:
    return tuple(tuple(t) if isinstance(t, (list, tuple)) else t for t in sequence)


class MemorisingChunker(BaseEstimator):
    """Gold tags for every sequence seen in training, all O for any other."""

    def fit(self, X, y):
        self.memory_ = {_key(x): list(t) for x, t in zip(X, y)}
        return self

    def predict(self, X):
        return [list(self.memory_.get(_key(x), ["O"] * len(x))) for x in X]


class MemorisingSdcTagger:
    """Gold SDCs for every direction seen in training, none for any other."""

    def fit(self, token_lists, sdcs):
        self.memory_ = {tuple(t): list(s) for t, s in zip(token_lists, sdcs)}
        return self

    def predict(self, token_lists):
        return [self.memory_.get(tuple(t), []) for t in token_lists]


def _unseen_scores(instructions):
    """The memoriser's exact and overlap scores on text it never saw (all O)."""
    gold = [list(i.labels) for i in instructions]
    blank = MemorisingChunker().fit([], []).predict([i.sequence() for i in instructions])
    return exact_match(gold, blank).to_json(), overlap_match(gold, blank).to_json()


@pytest.fixture(scope="module")
def office_unique():
    """The office corpus, keeping the first instruction of any repeated token sequence (a repeat in another fold
    would let the memoriser score without any leak)."""
    seen, out = set(), []
    for inst in read_corpus(OFFICE):
        if inst.tokens not in seen:
            seen.add(inst.tokens)
            out.append(inst)
    return out


def test_the_memoriser_remembers_and_knows_nothing_else(office_unique):
    # without this, equality with the unseen score below would prove nothing
    items = office_unique[:40]
    gold = [list(i.labels) for i in items]
    assert (
        exact_match(
            gold, MemorisingChunker().fit([i.sequence() for i in items], gold).predict([i.sequence() for i in items])
        ).f1
        == 100.0
    )
    exact, overlap = _unseen_scores(items)
    assert exact["f1"] == 0.0 and overlap["recall"] == 0.0


@pytest.mark.parametrize("folds", [2, 6])
def test_cross_validation_never_trains_on_its_test_fold(office_unique, folds):
    result = cross_validate(office_unique, MemorisingChunker(), folds=folds, progress=False)
    exact, overlap = _unseen_scores(office_unique)
    assert result["folds"] == folds and result["front_end"] == "MemorisingChunker"
    assert result["exact"] == exact and result["overlap"] == overlap


def test_each_fold_model_saw_exactly_the_other_folds(office_unique):
    folds = cross_val_predict(office_unique, MemorisingChunker(), folds=4, keep_models=True, progress=False)
    for r in folds:
        trained = set(r.model.memory_)
        tested = {_key(office_unique[i].sequence()) for i in r.test}
        assert not trained & tested
        assert trained == {_key(office_unique[i].sequence()) for i in complement(len(office_unique), r.test)}


def _twice_per_subject() -> list[Instruction]:
    """Four writers, each writing one text twice: a fold that splits a writer's pair leaks the text."""
    out = []
    for s, words in enumerate(["take the first right", "go left at the end", "enter the second door", "turn around"]):
        tokens = tuple(words.split())
        labels = ("B-GHR1",) + ("I-GHR1",) * (len(tokens) - 1)
        out += [Instruction(f"s{s}-{k}", tokens, labels, extra={"subject": f"s{s}"}) for k in range(2)]
    return out


def test_grouped_cross_validation_never_trains_on_a_test_group():
    items = _twice_per_subject()
    exact, overlap = _unseen_scores(items)
    result = cross_validate(items, MemorisingChunker(), folds=4, group_by="subject", progress=False)
    assert result["exact"] == exact and result["overlap"] == overlap
    # the same data with each instruction its own group does leak the repeats: the check has teeth
    leaky = cross_val_predict(items, MemorisingChunker(), folds=4, groups=list(range(len(items))), progress=False)
    assert any(any(t != "O" for t in p) for r in leaky for p in r.predicted)


def _sdc_corpus():
    """Four subjects, each writing one direction twice (for two routes)."""
    texts = ["walk through the doors", "go past the kitchen", "turn left at the elevators", "stop near the sofa"]
    token_lists, sdcs, subjects = [], [], []
    for s, text in enumerate(texts):
        t = text.split()
        sdc = Sdc(verb=Span(0, 1, t[0]), spatial_relation=Span(1, 2, t[1]), landmark=Span(2, len(t), " ".join(t[2:])))
        for _ in range(2):
            token_lists.append(t)
            sdcs.append([sdc])
            subjects.append(f"Subject {s}")
    return token_lists, sdcs, subjects


def test_sdc_cross_validation_never_trains_on_its_test_subjects():
    token_lists, sdcs, subjects = _sdc_corpus()
    predicted = cross_validate_sdcs(token_lists, sdcs, subjects, folds=4, factory=MemorisingSdcTagger, progress=False)
    unseen = score_sdcs(sdcs, [[] for _ in sdcs])
    scores = score_sdcs(sdcs, predicted)
    assert scores == unseen and scores["sdc"]["recall"] == 0.0
    # grouping by direction instead of subject leaks the repeated texts (so the assertion above has teeth)
    leaky = cross_validate_sdcs(
        token_lists, sdcs, list(range(len(sdcs))), folds=4, factory=MemorisingSdcTagger, progress=False
    )
    assert score_sdcs(sdcs, leaky)["sdc"]["recall"] > 0


# -- follow-through success ----------------------------------------------------------------------------------------


class ScriptedChunker(BaseEstimator):
    """A front end that ignores training and returns the labelling scripted for each text."""

    def __init__(self, *, script=None):
        self.script = script

    def fit(self, X, y):
        return self

    def predict(self, X):
        return [list(self.script[_key(x)]) for x in X]


def _spread(tokens: str, *labels: tuple[str, int]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Tokens and BIO tags: each ``(label, n)`` covers the next n tokens (``O`` tags them all O)."""
    tags = []
    for label, n in labels:
        tags += ["O"] * n if label == "O" else [f"B-{label}"] + [f"I-{label}"] * (n - 1)
    toks = tuple(tokens.split())
    assert len(toks) == len(tags)
    return toks, tuple(tags)


# (text, goal office, gold labels, the scripted front end's labels, success?) on the corridor floor (conftest), from S
# facing north; gold always reaches the goal. Heading plays no part in success here: a goal is an office, and a door
# has one heading (into the office). The nearest case is standing in the hallway beside the goal's door.
CASES = [
    # the scripted labels are the gold ones: the goal door is entered
    ("enter the second door on the right", "105", [("EDR2", 7)], [("EDR2", 7)], True),
    # a legal labelling that enters another office (102, not 105)
    ("then the second right hand door", "105", [("EDR2", 6)], [("EDR1", 6)], False),
    # a legal labelling that stops in the hallway at X2, beside the goal's door (110), without entering it
    (
        "right at the second hall then the third door on the right",
        "110",
        [("EDR3", 12)],
        [("GHR2", 5), ("O", 7)],
        False,
    ),
    # no legal path: after entering a door nothing executes
    ("go into the first right door and turn left", "102", [("EDR1", 9)], [("EDR1", 6), ("GHL1", 3)], False),
    # other tags than gold, but the same action: it reaches the goal
    ("walk down the hall to the door at the end", "109", [("EDSZ", 10)], [("O", 4), ("EDSZ", 6)], True),
]


def _scripted_corpus(corridor):
    instructions, script, expected = [], {}, []
    for k, (text, goal, gold, predicted, success) in enumerate(CASES):
        tokens, tags = _spread(text, *gold)
        _, pred = _spread(text, *predicted)
        inst = Instruction(f"c{k}", tokens, tags, map="corridor", start=("S", 90.0), goal=goal)
        instructions.append(inst)
        script[_key(tokens)] = pred
        expected.append(success)
    return instructions, script, expected


def _independent_success(tags, inst, floor) -> bool:
    """Execute the chunk labels move by move (actions.execute_sequence) and look up the end's office."""
    labels = chunk_labels(tags)
    moves, failed = execute_sequence(labels, Pose(*inst.start), floor)
    return failed is None and bool(moves) and floor.office_of(moves[-1].end.place) == inst.goal


def test_hand_made_successes_and_failures(corridor):
    instructions, script, expected = _scripted_corpus(corridor)
    for inst, success in zip(instructions, expected):
        pred = script[_key(inst.tokens)]
        truth = _independent_success(pred, inst, corridor)
        assert truth is success, inst.id
        assert follows_through(pred, inst, corridor) is truth, inst.id
        assert follows_through(inst.labels, inst, corridor) is True, inst.id  # gold reaches the goal
    # the wrong-office case's labelling is legal: counting any legal end would call it a success
    wrong_office = instructions[1]
    moves, failed = execute_sequence(chunk_labels(script[_key(wrong_office.tokens)]), Pose("S", 90), corridor)
    assert failed is None and corridor.office_of(moves[-1].end.place) == "102"


def test_compare_counts_only_arrivals_at_the_goal(corridor):
    instructions, script, _ = _scripted_corpus(corridor)
    result = compare_front_ends(
        instructions, {"corridor": corridor}, folds=2, front_end=ScriptedChunker(script=script), progress=False
    )
    rows = {r["front_end"]: r for r in result["rows"]}
    assert list(rows) == ["baseline", "crf"]  # the scripted front end has no CRF weights to decode
    successes = [_independent_success(script[_key(i.tokens)], i, corridor) for i in instructions]
    assert rows["crf"]["follow_through"] == round(100.0 * sum(successes) / len(instructions), 2)
    assert 0 < sum(successes) < len(instructions)
    gold = ScriptedChunker(script={_key(i.tokens): i.labels for i in instructions})
    perfect = compare_front_ends(instructions, {"corridor": corridor}, folds=2, front_end=gold, progress=False)
    assert perfect["rows"][1]["follow_through"] == 100.0


@pytest.fixture(scope="module")
def office_fold():
    instructions = read_corpus(OFFICE)[::3]
    maps = maps_for(instructions, OFFICE / "maps")
    test = fold_indices(len(instructions), 3, seed=0)[0]
    return instructions, maps, test, decode_fold(0, test, instructions, maps, {"max_iterations": 30})


def test_every_row_success_is_arrival_at_the_goal(office_fold):
    instructions, maps, test, out = office_fold
    legal_elsewhere = {row: 0 for row in ("baseline", "crf", "crf+paper-viterbi", "crf+constrained")}
    for row in legal_elsewhere:
        assert len(out[row]) == len(test)
        for i, (tags, success) in zip(test, out[row]):
            inst = instructions[i]
            assert success is _independent_success(tags, inst, maps[inst.map]), (row, inst.id)
            moves, failed = execute_sequence(chunk_labels(tags), Pose(*inst.start), maps[inst.map])
            legal_elsewhere[row] += failed is None and not success
    # the decoders' labellings always execute, so these rows include legal labellings that end elsewhere: a success
    # count that ignored the goal would pass them
    assert legal_elsewhere["crf+constrained"] > 0 and legal_elsewhere["crf+paper-viterbi"] > 0


def test_fold_trains_without_its_test_items(office_fold):
    instructions, maps, test, _ = office_fold
    out = decode_fold(0, test, instructions, maps, front_end=MemorisingChunker)
    assert all(set(tags) == {"O"} for tags, _ in out["crf"])
    assert not any(success for _, success in out["crf"])


def test_sdc_eval_command_folds_by_subject(tmp_path, monkeypatch, capsys):
    """`routekit sdc eval` (cross-validation) with the memoriser: writers who repeat a direction score nothing."""
    import json

    from test_sdc import make_floor, sdc_xml

    from routekit.segment import sdc_tagger
    from routekit.segment.plumbing.cli import main

    texts = {
        "Walk through the doors.": {"v": (0, 4), "sr": (5, 12), "l": (13, 22)},
        "Go past the kitchen.": {"v": (0, 2), "sr": (3, 7), "l": (8, 19)},
        "Turn at the sofa.": {"v": (0, 4), "sr": (5, 7), "l": (8, 16)},
    }
    floor = make_floor(
        tmp_path / "floor",
        [(f"Subject {k}", [t, t]) for k, t in enumerate(texts)],
        {k: sdc_xml([span], [span]) for k, span in enumerate(texts.values())},
    )
    real = sdc_tagger.cross_validate_sdcs
    monkeypatch.setattr(
        sdc_tagger, "cross_validate_sdcs", lambda *a, **kw: real(*a, **{**kw, "factory": MemorisingSdcTagger})
    )
    assert main(["sdc", "eval", "--data", str(floor), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["directions"] == 6 and r["sdc"]["recall"] == 0.0 and r["lenient"]["recall"] == 0.0
