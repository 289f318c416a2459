"""The README as the front door (issue 28, item 1): short, its links resolve, its headline table is the saved output,
and its command-line example runs as written.

The full tables live in docs/; the tests that check them against the saved JSON read the docs pages
(test_follow_notebook.py, test_sail_docs.py, test_stata_policy.py, test_bring_your_own_crf.py, test_doctests.py).
"""

from __future__ import annotations

import doctest
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
RESULTS = ROOT / "notebooks" / "policy_results"
MAX_LINES = 250

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading: str) -> str:
    """GitHub's anchor for a markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower().replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return {slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", text, flags=re.M)}


def relative_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


def test_readme_is_short():
    lines = README.read_text(encoding="utf-8").count("\n")
    assert lines <= MAX_LINES, f"README.md has {lines} lines; the full text belongs in docs/"


def test_readme_links_every_docs_page_and_each_exists():
    links = relative_links(README)
    pages = {(ROOT / t.split("#")[0]).resolve() for t in links if t.split("#")[0].startswith("docs/")}
    assert pages, "the README lost its table of contents of docs/"
    assert {p for p in pages if not p.is_file()} == set()
    assert set(DOCS.glob("*.md")) <= pages, "a docs page the README's table of contents does not list"


@pytest.mark.parametrize("page", [README] + sorted(DOCS.glob("*.md")), ids=lambda p: p.name)
def test_every_relative_link_resolves(page):
    broken = []
    for target in relative_links(page):
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            broken.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(target)
    assert broken == []


# -- the headline table ------------------------------------------------------------------------------------------


def headline_rows() -> dict[str, tuple[str, str]]:
    text = README.read_text(encoding="utf-8")
    start = text.index("| result | routekit | published |")
    block = text[start : text.index("\n\n", start)].splitlines()[2:]
    rows = {}
    for line in block:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows[cells[0]] = (cells[1], cells[2].split(" (")[0])
    return rows


def saved(name: str) -> dict:
    return json.loads((RESULTS / name).read_text())


def front_ends_table() -> dict[str, list[str]]:
    """The rows of `routekit compare` as notebooks/front_ends.ipynb saved its output (Table 4)."""
    nb = json.loads((ROOT / "notebooks" / "front_ends.ipynb").read_text())
    text = "".join(
        "".join(o.get("text", "")) for c in nb["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])
    )
    text = text[text.index("6-fold cross-validation on 450 instructions") :]
    text = text[: text.index("\n", text.index("\nCRFs ") + 1)]
    return {line.split()[0]: line.split()[1:] for line in text.splitlines() if line.strip()}


def expected_headline() -> dict[str, tuple[float, float]]:
    from routekit.backend.sail_tables import PUBLISHED
    from routekit.follow.evaluation import PAPER_TABLE1
    from routekit.follow.stata.criteria import KOLLAR_2010_WITHIN_15M

    t4 = front_ends_table()  # the paper's rows, as the notebook prints them beside ours
    table4 = {r["front_end"]: r for r in saved("compare_office.json")["result"]["rows"]}
    assert float(t4["crf"][5]) == table4["crf"]["overlap"]["f1"]  # the executed notebook is the saved run

    def row(doc: dict, config: str, key: str = "success") -> float:
        return next(r[key] for r in doc["result"]["rows"] if r["config"] == config)

    def grounded(name: str, task: str) -> float:
        res = saved(name)["result"][task]
        return next(r["accuracy"] for r in res["rows"] if r["front_end"] == "crf+grounded")

    return {
        "office corpus, CRF chunker, overlap F1": (table4["crf"]["overlap"]["f1"], float(t4["CRFs"][5])),
        "office corpus, follow-through %": (table4["crf+constrained"]["follow_through"], float(t4["CRFs"][6])),
        "SAIL single sentences, full pose, start heading unknown": (
            grounded("sail_eval_unknown.json", "single"),
            PUBLISHED["Artzi & Zettlemoyer 2013"][0],
        ),
        "SAIL single sentences, full pose, start heading given": (
            grounded("sail_eval_given.json", "single"),
            PUBLISHED["Mei et al. 2016"][0],
        ),
        "SAIL paragraphs, final place, start heading unknown": (
            grounded("sail_eval_unknown.json", "paragraph"),
            PUBLISHED["Artzi et al. 2014"][1],
        ),
        "office floors, DAgger policy": (row(saved("office.json"), "complete"), PAPER_TABLE1["complete"][0]),
        "SAIL single sentences, DAgger policy": (
            row({"result": saved("sail.json")["result"]["single"]}, "complete"),
            PUBLISHED["Chen & Mooney 2011"][0],
        ),
        "SAIL paragraphs, DAgger policy": (
            row({"result": saved("sail.json")["result"]["paragraph"]}, "complete"),
            PUBLISHED["Chen & Mooney 2011"][1],
        ),
        "Stata floor 8, DAgger policy": (row(saved("stata.json"), "complete"), PAPER_TABLE1["complete"][0]),
        "Stata floor 8, known-map decoder": (
            row(saved("stata_decoder_loro.json"), "global-decoder", "within_15m"),
            KOLLAR_2010_WITHIN_15M,
        ),
    }


def test_readme_headline_is_the_saved_output():
    rows = headline_rows()
    checked = set()
    for prefix, (ours, published) in expected_headline().items():
        ((name, cells),) = [(k, v) for k, v in rows.items() if k.startswith(prefix)]
        assert float(cells[0]) == pytest.approx(ours, abs=0.005), name
        assert float(cells[1]) == pytest.approx(published, abs=0.005), name
        checked.add(name)
    # the rows without saved JSON carry the figures of their docs pages
    front_end, sdc = (DOCS / "front-end.md").read_text(), (DOCS / "sdc.md").read_text()
    conll = rows[next(k for k in rows if k.startswith("CoNLL-2000"))]
    assert f"**F1 {conll[0]}**" in front_end and f"published {conll[1]}" in front_end
    tagger = rows[next(k for k in rows if k.startswith("Stata floor 8, SDC tagger"))]
    line = next(x for x in sdc.splitlines() if x.startswith("routekit SDC tagger"))
    peer = next(x for x in sdc.splitlines() if x.startswith("peer: crf_chunker"))
    assert line.split()[-6] == tagger[0] and peer.split()[-6] == tagger[1]
    sdc_run = saved("sdc_floor8.json")["result"]  # and the page's printout is the saved run's
    assert float(tagger[0]) == sdc_run["sdc"]["f1"] and float(tagger[1]) == sdc_run["peer"]["sdc"]["f1"]
    checked |= {k for k in rows if k.startswith(("CoNLL-2000", "Stata floor 8, SDC tagger"))}
    assert checked == set(rows), "a headline row that no test checks"
    # the sentence under the table: the Stata floor's random destination and known-map decoder
    stata = {r["config"]: r["success"] for r in saved("stata.json")["result"]["rows"]}
    text = README.read_text(encoding="utf-8")
    note = text[text.index("On the Stata floor the policy") :]
    assert f"reaches {stata['random-destination']:.2f} % within 5 m" in note
    own = next(r["own_training_success"] for r in saved("stata.json")["result"]["rows"] if r["config"] == "complete")
    assert f"({own:.2f} % of its own training directions)" in note
    assert f"decoder reaches {stata['global-decoder']:.2f} %" in note
    loro = {r["config"]: r["success"] for r in saved("stata_decoder_loro.json")["result"]["rows"]}
    assert f"and {loro['global-decoder']:.2f} % within 5 m when each route is held" in note


# -- the command-line example ------------------------------------------------------------------------------------


def console_examples() -> list[tuple[str, str]]:
    text = README.read_text(encoding="utf-8")
    block = re.search(r"```console\n(.*?)```", text, flags=re.S).group(1)
    examples, command, out = [], None, []
    for line in block.splitlines():
        if line.startswith("$ "):
            if command is not None:
                examples.append((command, "\n".join(out)))
            command, out = line[2:], []
        else:
            out.append(line)
    examples.append((command, "\n".join(out)))
    return examples


def test_readme_command_line_example_runs(tmp_path):
    """Each ``$`` line of the README's console block, from a folder with the checkout's annotations, prints what the
    README shows (``...`` stands for any lines)."""
    (tmp_path / "annotations").symlink_to(ROOT / "annotations")
    checker = doctest.OutputChecker()
    examples = console_examples()
    assert len(examples) >= 3
    for command, expected in examples:
        argv = shlex.split(command)
        assert argv[0] == "routekit"
        done = subprocess.run(
            [sys.executable, "-m", "routekit", *argv[1:]],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            env={**os.environ, "ROUTEKIT_CACHE_DIR": str(tmp_path / "cache")},
        )
        assert done.returncode == 0, (command, done.stderr)
        want = expected + "\n" if expected else ""
        assert checker.check_output(want, done.stdout, doctest.ELLIPSIS), (command, done.stdout)
