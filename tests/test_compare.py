"""routekit compare: every front end on the same folds, JSON and Table-4 text."""

import json

from conftest import OFFICE

from routekit.segment.corpus import read_corpus, write_jsonl
from routekit.segment.plumbing.cli import main


def test_compare_json_and_table(tmp_path, capsys):
    small = tmp_path / "small.jsonl"
    write_jsonl(read_corpus(OFFICE)[::6], small)
    args = [
        "compare",
        str(small),
        "--maps",
        str(OFFICE / "maps"),
        "--folds",
        "3",
        "--jobs",
        "2",
        "--max-iterations",
        "30",
    ]
    assert main(args + ["--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    rows = {r["front_end"]: r for r in result["rows"]}
    assert list(rows) == ["baseline", "crf", "crf+paper-viterbi", "crf+constrained"]
    assert rows["baseline"]["exact"] is None
    for _name, row in rows.items():
        assert set(row) == {"front_end", "exact", "overlap", "follow_through"}
    # a second command on the same folds derives the chunking columns: `segment cv` with compare's seed and folds
    assert main(["segment", "cv", str(small), "--folds", "3", "--max-iterations", "30", "--quiet", "--json"]) == 0
    cv = json.loads(capsys.readouterr().out)
    assert (cv["exact"], cv["overlap"]) == (rows["crf"]["exact"], rows["crf"]["overlap"])
    assert main(["segment", "cv", str(small), "--front-end", "baseline", "--folds", "3", "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["overlap"] == rows["baseline"]["overlap"]
    # the exact decoder's labellings always execute, so it follows at least as many as plain Viterbi
    assert rows["crf+constrained"]["follow_through"] >= rows["crf"]["follow_through"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "Follow-through" in text and "CRFs" in text and text.count("crf+constrained") == 1
