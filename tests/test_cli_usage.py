"""The command line's usage messages, help texts and tables (issue 11, part 4)."""

from __future__ import annotations

import argparse
import re

import pytest
from conftest import OFFICE

from routekit.segment.cli import _sdc_table
from routekit.segment.corpus import read_corpus, write_jsonl
from routekit.segment.plumbing.cli import build_parser, main


def test_a_sub_command_usage_error_prints_that_sub_command_usage(capsys):
    with pytest.raises(SystemExit) as info:
        main(["corpus", "stats", str(OFFICE), "--jsn"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: routekit corpus stats [-h] [--json] [corpus]\n")
    assert err.splitlines()[-1] == "routekit corpus stats: error: unrecognized arguments: --jsn"


def test_nested_sub_command_usage_error(capsys):
    with pytest.raises(SystemExit):
        main(["segment", "tag", "--model", "m.crf", "--colour", "go", "left"])
    err = capsys.readouterr().err
    assert err.startswith("usage: routekit segment tag ") and "unrecognized arguments: --colour" in err


def _leaf_options():
    def walk(parser, name):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub, child in action.choices.items():
                    yield from walk(child, f"{name} {sub}")
            elif not isinstance(action, argparse._HelpAction):
                yield name, action

    return list(walk(build_parser(), "routekit"))


def test_every_option_has_help_and_says_its_default():
    options = _leaf_options()
    assert len(options) > 60  # the walk reaches every sub-command
    missing = [f"{name} {a.option_strings or a.dest}" for name, a in options if not a.help]
    assert missing == []
    silent = [
        f"{name} {a.option_strings}"
        for name, a in options
        if a.default not in (None, False) and a.option_strings and "default" not in a.help
    ]
    assert silent == []


def test_cv_says_how_many_folds_run(tmp_path, capsys):
    small = tmp_path / "small.jsonl"
    write_jsonl(read_corpus(OFFICE)[::15], small)  # 30 instructions on 3 floors
    assert (
        main(
            [
                "segment",
                "cv",
                str(small),
                "--group-by",
                "map",
                "--folds",
                "6",
                "--max-iterations",
                "3",
                "--json",
                "--quiet",
            ]
        )
        == 0
    )
    out, err = capsys.readouterr()
    assert err.splitlines()[0] == (
        "3-fold cross-validation of crf on 30 instructions, grouped by map (--folds 6, but there are only 3 maps)"
    )
    assert '"folds": 3' in out


def test_sdc_table_columns_line_up_whatever_the_row_names():
    scores = {
        "sdc": {"precision": 60.04, "recall": 57.73, "f1": 58.86},
        "lenient": {"f1": 72.16},
        "fields": {"figure": 66.96, "verb": 84.88, "spatial_relation": 83.1, "landmark": 71.39},
    }
    result = {
        **scores,
        "gold": "stefie10",
        "directions": 150,
        "protocol": "5-fold cross-validation by subject with a much longer name than before",
        "rule_baseline": scores,
        "peer": {**scores, "annotator": "crf_chunker"},
    }
    lines = _sdc_table(result).splitlines()[1:]
    assert len({len(line) for line in lines}) == 1  # every row as long as the header
    header_ends, pos = [], 0
    for title in ("SDC P", "R", "F1", "lenient F1", "figure", "verb", "SR", "landm."):
        pos = lines[0].index(title, pos) + len(title)
        header_ends.append(pos)
    for row in lines[1:]:
        number_ends = [m.end() for m in re.finditer(r"\d+\.\d\d", row)]
        assert number_ends == header_ends


def test_closed_stdout_pipe_is_no_traceback():
    """``routekit ... --json | head``: the reader leaves early; routekit stops without a traceback, exit 1."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "routekit", "corpus", "stats", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    proc.stdout.close()  # the reader goes away before routekit writes anything
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert proc.returncode == 1
