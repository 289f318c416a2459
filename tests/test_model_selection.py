"""Nested cross-validation: the inner selection never sees the outer test fold, and it picks what scores best."""

import json

import pytest
from conftest import OFFICE
from sklearn.base import BaseEstimator

from routekit.segment.baseline import RuleBaseline
from routekit.segment.corpus import read_corpus, write_jsonl
from routekit.segment.cross_validation import complement, fold_indices
from routekit.segment.metrics import overlap_match
from routekit.segment.model_selection import nested_cross_validate
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import ParameterError

FITS: list[tuple[str, frozenset]] = []  # (skill, training sequences) of every fit, in order (jobs=1 runs in-process)


class Memoriser(BaseEstimator):
    """Returns the gold tags of every sequence it was trained on, and ``O`` for text it has not seen.

    ``skill="rules"`` tags unseen text with the rule baseline instead, so that setting scores better on unseen text.
    """

    def __init__(self, *, skill: str = "memory"):
        self.skill = skill

    def fit(self, X, y):
        self.memory_ = {tuple(x): list(tags) for x, tags in zip(X, y)}
        FITS.append((self.skill, frozenset(self.memory_)))
        return self

    def predict(self, X):
        out = []
        for x in X:
            if tuple(x) in self.memory_:
                out.append(self.memory_[tuple(x)])
            elif self.skill == "rules":
                out.append(RuleBaseline().predict_one(list(x)))
            else:
                out.append(["O"] * len(x))
        return out


@pytest.fixture(scope="module")
def small_office():
    # every 9th instruction of the office corpus: 50 instructions on all three floors
    instructions = read_corpus(OFFICE)[::9]
    assert len({tuple(i.sequence()) for i in instructions}) == len(instructions)
    return instructions


def test_no_fit_sees_its_outer_test_fold(small_office):
    FITS.clear()
    grid = [{"skill": "memory"}, {"skill": "rules"}]
    res = nested_cross_validate(small_office, Memoriser(), grid, folds=5, inner_folds=3, seed=1, progress=False)
    # a memoriser scores nothing on text it has not seen: any outer test item that reached training would score
    assert res["default"]["exact"]["recall"] == 0 and res["default"]["overlap"]["recall"] == 0
    chose_memory = [f["chosen"] == {"skill": "memory"} for f in res["outer_folds"]]
    if all(chose_memory):
        assert res["nested"]["overlap"]["recall"] == 0
    for fold in res["outer_folds"]:
        assert all(s["exact_f1"] == 0 for s in fold["inner"] if s["params"] == {"skill": "memory"})
    # every fit trained inside one outer training part; per outer fold: 2 settings x 3 inner fits + the final fit(s)
    n = len(small_office)
    outer = fold_indices(n, 5, seed=1)
    seq = [tuple(i.sequence()) for i in small_office]
    for _k, test in enumerate(outer):
        test_seqs = {seq[i] for i in test}
        train_seqs = {seq[i] for i in complement(n, test)}
        inside = [trained for _, trained in FITS if trained <= train_seqs]
        assert all(not (trained & test_seqs) for trained in inside)
        assert len(inside) >= len(grid) * 3 + 1
        assert sum(trained == train_seqs for trained in inside) >= 1  # the final fit uses the whole training part
    assert len(FITS) == 5 * (len(grid) * 3) + sum(1 + (f["chosen"] != {"skill": "memory"}) for f in res["outer_folds"])
    assert all(any(trained <= {seq[i] for i in complement(n, t)} for t in outer) for _, trained in FITS)


def test_selection_picks_the_setting_that_scores_best_inside(small_office):
    grid = [{"skill": "memory"}, {"skill": "rules"}]
    res = nested_cross_validate(
        small_office, Memoriser(), grid, folds=5, inner_folds=3, select_by="overlap", progress=False
    )
    assert [f["chosen"] for f in res["outer_folds"]] == [{"skill": "rules"}] * 5
    for f in res["outer_folds"]:
        memory, rules = f["inner"]
        assert rules["overlap_f1"] > memory["overlap_f1"] == 0
    # every outer fold chose the rules, and the rules learn nothing: the nested figure is the rule baseline's
    gold = [list(i.labels) for i in small_office]
    direct = overlap_match(gold, RuleBaseline().predict([i.sequence() for i in small_office])).to_json()
    assert res["nested"]["overlap"] == direct
    assert res["default"]["params"] == {"skill": "memory"}


def test_ties_go_to_the_earlier_setting(small_office):
    res = nested_cross_validate(
        small_office, Memoriser(), [{"skill": "memory"}, {"skill": "memory"}], folds=3, inner_folds=2, progress=False
    )
    assert all(f["chosen"] == {"skill": "memory"} for f in res["outer_folds"])


def test_bad_grid_is_a_usage_error(small_office):
    with pytest.raises(ParameterError, match="not among"):
        nested_cross_validate(small_office, Memoriser(), [{"c3": 1}], folds=3, progress=False)
    with pytest.raises(ParameterError, match="empty"):
        nested_cross_validate(small_office, Memoriser(), [], folds=3, progress=False)
    with pytest.raises(ParameterError, match="selection measure"):
        nested_cross_validate(small_office, Memoriser(), [{}], folds=3, select_by="f2", progress=False)


def test_cli_tune_default_figure_equals_segment_cv(small_office, tmp_path, capsys):
    path = tmp_path / "small.jsonl"
    write_jsonl(small_office, path)
    args = [
        "segment",
        "tune",
        str(path),
        "--folds",
        "3",
        "--inner-folds",
        "2",
        "--max-iterations",
        "20",
        "--grid",
        "c1=0,c2=1,max_iterations=10",
        "--grid",
        "c1=0.1,c2=0.1,max_iterations=20",
        "--json",
    ]
    assert main(args) == 0
    out, err = capsys.readouterr()
    tuned = json.loads(out)
    assert "tune: inner fit 12/12 done" in err
    assert tuned["default"]["params"] == {"c1": 0.1, "c2": 0.1, "max_iterations": 20}
    assert [f["test_size"] for f in tuned["outer_folds"]] == [len(f) for f in fold_indices(len(small_office), 3)]
    assert all(f["chosen"] in tuned["grid"] for f in tuned["outer_folds"])
    # the untuned default on the outer folds is exactly `segment cv` with the same options
    assert main(["segment", "cv", str(path), "--folds", "3", "--max-iterations", "20", "--json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert tuned["default"]["exact"] == plain["exact"] and tuned["default"]["overlap"] == plain["overlap"]
    # the table prints the same figures and choices
    assert main(args[:-1]) == 0
    table = capsys.readouterr().out
    assert (
        f"nested (tuned inside each fold): exact F1 {tuned['nested']['exact']['f1']:.2f}  overlap F1 "
        f"{tuned['nested']['overlap']['f1']:.2f}" in table
    )
    assert f"exact F1 {plain['exact']['f1']:.2f}  overlap F1 {plain['overlap']['f1']:.2f}" in table.splitlines()[-1]
    assert table.count("  outer fold ") == 3
    # a fold that chose the default scores as the default does: where all folds chose it, the figures agree
    if all(f["chosen"] == {"c1": 0.1, "c2": 0.1, "max_iterations": 20} for f in tuned["outer_folds"]):
        assert tuned["nested"] == {k: plain[k] for k in ("exact", "overlap")}


def test_cli_bad_grid_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["segment", "tune", str(OFFICE), "--grid", "c1"])
    assert exc.value.code == 2
    assert main(["segment", "tune", str(OFFICE), "--grid", "c3=1"]) == 2
    assert "not among" in capsys.readouterr().err
