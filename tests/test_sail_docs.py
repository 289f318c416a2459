"""docs/sail.md's tables and its headline figures are the saved `routekit sail eval` output (the README's headline
table is checked by test_readme.py).

The saved files (notebooks/policy_results/sail_eval_unknown.json, sail_eval_given.json: seed 0 of each start-heading
convention, both tasks; sail_eval_seeds.json: every seed's rows) are the commands' ``--json`` output. Each table
cell is recomputed here from them (not by the script that printed the tables).
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import pytest

from routekit.backend.sail_tables import PUBLISHED, PUBLISHED_START_HEADING

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "sail.md"
SAVED = ROOT / "notebooks" / "policy_results"
MAPS = ("grid", "jelly", "l")


def saved(name: str) -> dict:
    doc = json.loads((SAVED / name).read_text())
    if "command" in doc:
        assert doc["command"].startswith("routekit sail eval --data ../shared/data/sail --task both")
    return doc


def _seeds() -> dict:
    """Every seed's runs: ``sail_eval_seeds.json``'s ``seeds`` (under ``result`` once saved by save_result.py)."""
    doc = json.loads((SAVED / "sail_eval_seeds.json").read_text())
    return doc.get("result", doc)["seeds"]


def table(marker: str) -> list[list[str]]:
    """The cells of the first markdown table after ``marker`` (bold markers stripped), header and rule left out."""
    text = DOCS.read_text()
    start = text.index(marker)
    first = text.index("\n|", start) + 1
    end = text.find("\n\n", first)
    lines = text[first : end if end != -1 else len(text)].splitlines()
    return [[c.strip().replace("**", "") for c in line.strip().strip("|").split("|")] for line in lines[2:]]


def f2(v) -> str:
    return f"{v:.2f}"


@pytest.mark.parametrize(
    "task,marker", [("single", "**Single sentences** (final pose"), ("paragraph", "**Paragraphs** (final place")]
)
def test_docs_main_tables_are_both_conventions_of_the_saved_output(task, marker):
    unknown, given = saved("sail_eval_unknown.json")["result"], saved("sail_eval_given.json")["result"]
    assert (unknown[task]["start_heading"], given[task]["start_heading"]) == ("unknown", "given")
    assert unknown[task]["seed"] == given[task]["seed"] == 0 and unknown[task]["design"] == "inner"
    rows = table(marker)
    ours = {r[0]: r[1:] for r in rows if r[0].startswith("routekit ")}
    g = {r["front_end"]: r for r in given[task]["rows"]}
    assert len(ours) == len(unknown[task]["rows"])
    for r in unknown[task]["rows"]:
        cells = ours[f"routekit {r['front_end']}"]
        s = g[r["front_end"]]
        assert cells == [f2(r["accuracy"])] + [f2(r["per_map"][m]) for m in MAPS] + [f2(s["accuracy"])] + [
            f2(s["per_map"][m]) for m in MAPS
        ]
    col = 0 if task == "single" else 1
    published = {r[0].split(" (")[0]: r for r in rows if not r[0].startswith("routekit ")}
    assert set(published) == {n for n, v in PUBLISHED.items() if v[col] is not None}
    for name, r in published.items():
        told = "in effect given" in PUBLISHED_START_HEADING[name]
        assert r[5 if told else 1] == f2(PUBLISHED[name][col])  # the figure sits under its system's convention
        assert [c for i, c in enumerate(r[1:], 1) if i != (5 if told else 1)] == [""] * 7
        assert PUBLISHED_START_HEADING[name].split(" (")[0] in r[0] or "not stated" in r[0]


def test_docs_seed_table_is_every_saved_seed():
    seeds = _seeds()
    rows = table("**Seeds**")
    cols = [("single", "unknown"), ("single", "given"), ("paragraph", "unknown"), ("paragraph", "given")]
    values = {c: [] for c in cols}
    for row in rows[:-3]:
        seed = row[0]
        for (task, conv), cell in zip(cols, row[1:]):
            acc = {r["front_end"]: r["accuracy"] for r in seeds[conv][seed][task]["rows"]}["crf+grounded"]
            assert cell == f2(acc)
            values[task, conv].append(acc)
    assert [r[0] for r in rows[:-3]] == ["0", "1", "2", "3", "4"]
    assert rows[-3][1:] == [f2(statistics.mean(values[c])) for c in cols]
    assert rows[-2][1:] == [f"{min(values[c]):.2f} - {max(values[c]):.2f}" for c in cols]
    assert rows[-1][1:] == [f2(statistics.stdev(values[c])) for c in cols]
    # seed 0 of the seeds file is the saved full result
    full = saved("sail_eval_unknown.json")["result"]
    assert seeds["unknown"]["0"]["single"]["rows"] == full["single"]["rows"]


def test_docs_start_heading_split_is_the_saved_output():
    unknown, given = saved("sail_eval_unknown.json")["result"], saved("sail_eval_given.json")["result"]
    rows = {r[0]: r[1:] for r in table("**Known and unknown start headings**")}
    for row, split in unknown["single"]["start_heading_split"].items():
        k, u = split["known"], split["unknown"]
        assert k["items"] + u["items"] == sum(unknown["single"]["examples"].values())
        assert rows[f"routekit {row}"] == [
            str(k["items"]),
            f2(k["accuracy"]),
            str(u["items"]),
            f2(u["accuracy"]),
            f2(given["single"]["start_heading_split"][row]["unknown"]["accuracy"]),
        ]


def test_docs_inner_selection_table_is_what_each_fold_chose():
    rows = table("**Inner selection**")
    expected = []
    for conv in ("unknown", "given"):
        res = saved(f"sail_eval_{conv}.json")["result"]
        assert res["single"]["inner_selection"] == res["paragraph"]["inner_selection"]  # one training per fold
        for m, rec in res["single"]["inner_selection"].items():
            c = rec["chosen"]
            assert [f["validate"] for f in rec["inner_folds"]] == [x for x in MAPS if x != m]
            assert rec["chosen_inner_accuracy"] == max(rec["inner_accuracy"].values())
            expected.append(
                [
                    conv,
                    m,
                    c["lexicon"],
                    "-" if c["lexicon"] == "names" else f"{c['min_count']} / {c['min_lift']:g}",
                    ", ".join(c["dropped"]) or "nothing",
                    str(c["epochs"]),
                    f2(rec["chosen_inner_accuracy"]),
                    f2(rec["fixed_design_inner_accuracy"]),
                ]
            )
    assert rows == expected


def test_docs_sail_headline_figures_are_the_saved_output():
    text = DOCS.read_text()
    section = text[text.index("## Headline") : text.index("\n## ", text.index("## Headline") + 1)]
    unknown, given = saved("sail_eval_unknown.json")["result"], saved("sail_eval_given.json")["result"]
    seeds = _seeds()

    def grounded(res, task):
        return next(r["accuracy"] for r in res[task]["rows"] if r["front_end"] == "crf+grounded")

    for figure in (
        grounded(unknown, "single"),
        grounded(given, "single"),
        grounded(unknown, "paragraph"),
        grounded(given, "paragraph"),
    ):
        assert f"**{figure:.2f} %**" in section
    spread = [grounded(seeds["unknown"][s], "single") for s in seeds["unknown"]]
    assert f"{min(spread):.2f} to {max(spread):.2f}" in section
    assert '"Results"' in section
