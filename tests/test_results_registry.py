"""tests/benchmarks/results.py (issue 36, item 2): every docs table is its saved JSON, every saved JSON is registered,
every docs figure has a saved source (or an allow-listed reason), and ``--check`` names the file, line and number of
a figure that changes. ``--check`` reads files only: it reruns no experiment."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys

from conftest import ROOT

SCRIPT = ROOT / "tests" / "benchmarks" / "results.py"


def _results():
    if "results_registry" not in sys.modules:  # a dataclass's module must be importable by name
        spec = importlib.util.spec_from_file_location("results_registry", SCRIPT)
        mod = importlib.util.module_from_spec(spec)
        sys.modules["results_registry"] = mod
        spec.loader.exec_module(mod)
    return sys.modules["results_registry"]


def test_check_passes_on_the_repository():
    proc = subprocess.run([sys.executable, str(SCRIPT), "--check"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr


def test_every_saved_result_is_registered_with_the_command_that_makes_it():
    mod = _results()
    saved = {p.stem for p in mod.RESULTS.glob("*.json")}
    assert saved == set(mod.REGISTRY)
    for name, res in mod.REGISTRY.items():
        assert res.command, f"{name}: every saved result has the command that makes it again"
        assert res.command[0] in ("routekit", "python"), name
        assert res.script_from is None or res.commit, f"{name}: script_from runs on a registered commit's code"


def test_a_saved_result_without_its_full_provenance_block_is_named(tmp_path, monkeypatch):
    """``--check`` names a saved result that lacks the block, one that lacks a field, and one made dirty."""
    import json

    mod = _results()
    monkeypatch.setattr(mod, "RESULTS", tmp_path)
    name = next(iter(mod.REGISTRY))
    full = {f: 1 for f in mod.PROVENANCE_FIELDS} | {"dirty": False, "commit": "abc"}
    (tmp_path / f"{name}.json").write_text(json.dumps({"provenance": full, "result": {}}))
    assert mod.missing_provenance() == []
    (tmp_path / f"{name}.json").write_text(json.dumps({"result": {}}))
    assert mod.missing_provenance() == [
        f"{tmp_path / name}.json: no provenance block (results.py --run {name} makes it again)"
    ]
    (tmp_path / f"{name}.json").write_text(
        json.dumps({"provenance": {k: v for k, v in full.items() if k != "versions"}})
    )
    assert "lacks versions" in mod.missing_provenance()[0]
    (tmp_path / f"{name}.json").write_text(json.dumps({"provenance": full | {"dirty": True}}))
    assert "uncommitted changes" in mod.missing_provenance()[0]


def _changed_copy(tmp_path, table: str):
    """docs/stata-policy.md copied to tmp with the first number of table ``table``'s first data row changed."""
    page = tmp_path / "stata-policy.md"
    shutil.copy(ROOT / "docs" / "stata-policy.md", page)
    text = page.read_text()
    start = text.index(f"<!-- results:{table} -->")
    row = text.index("\n| ", text.index("|---", start)) + 1
    m = re.compile(r"\d+\.\d+").search(text, row)
    old = m.group(0)
    new = f"{float(old) + 1:.2f}"
    page.write_text(text[: m.start()] + new + text[m.end() :])
    return page, text.count("\n", 0, m.start()) + 1, old, new


def test_check_fails_naming_a_changed_table_number(tmp_path):
    page, line, old, new = _changed_copy(tmp_path, "stata")
    proc = subprocess.run([sys.executable, str(SCRIPT), "--check", str(page)], capture_output=True, text=True)
    assert proc.returncode == 1
    assert f"{page}:{line}: table stata: {new} where the saved JSON gives {old}" in proc.stderr


def test_check_fails_naming_a_figure_without_a_saved_source(tmp_path):
    page = tmp_path / "following.md"
    text = (ROOT / "docs" / "following.md").read_text()
    page.write_text(text + "\nA run took 14.95 minutes and reached 3.14159 %.\n")
    line = text.count("\n") + 2
    assert _results().main(["--check", str(page)]) == 1
    problems = _results().check_orphans([page])
    assert f"{page}:{line}: 14.95 minutes has no saved source" in problems
    assert f"{page}:{line}: 3.14159 % has no saved source" in problems


def test_figures_in_code_and_in_markers_are_not_figures_of_the_prose():
    mod = _results()
    text = "a 1.5 % figure\n```\n2.25 in code\n```\n`3.75` inline\n<!-- results:x -->\n4.5\n<!-- /results -->\nv0.2.0\n"
    assert [(n, shown) for n, shown, _ in mod.figures(text)] == [(1, "1.5 %")]


def test_a_picture_drawn_from_another_run_is_stale(tmp_path, monkeypatch):
    """docs/stata-fig5.png records the SHA-256 of the JSON it was drawn from: a changed saved run (here a copy with
    one split's figure changed) makes the repository's picture stale, and drawing it again from that run makes it
    current."""
    mod = _results()
    assert mod.stale_pictures() == []
    results = tmp_path / "policy_results"
    results.mkdir()
    doc = (mod.RESULTS / "stata_fig5.json").read_text()
    changed = re.sub(r'"success": (\d+\.\d+)', lambda m: f'"success": {float(m.group(1)) + 1:.2f}', doc, count=1)
    assert changed != doc
    (results / "stata_fig5.json").write_text(changed)
    monkeypatch.setattr(mod, "RESULTS", results)
    (picture,) = mod.stale_pictures()
    assert picture.startswith("docs/stata-fig5.png: drawn from notebooks/policy_results/stata_fig5.json sha256:")
    drawn = tmp_path / "fig5.png"
    script = ROOT / "tests" / "benchmarks" / "stata_fig5_figure.py"
    subprocess.run(
        [sys.executable, str(script), "--json", str(results / "stata_fig5.json"), "-o", str(drawn)], check=True
    )
    import hashlib

    assert mod.picture_source(drawn).endswith(f"sha256:{hashlib.sha256(changed.encode()).hexdigest()}")


def test_one_run_per_row_runs_the_checkouts_script_once_per_params_in_order(tmp_path):
    """The design-record driver: each element of ``--params-each`` is one run's ``--params``, every argument after
    ``--`` goes to every run, the rows keep the order given, and the script is the one in the driver's checkout."""
    import json

    bench = tmp_path / "tests" / "benchmarks"
    bench.mkdir(parents=True)
    shutil.copy(ROOT / "tests" / "benchmarks" / "one_run_per_row.py", bench)
    (bench / "design.py").write_text(
        "import json, sys\n"
        "a = sys.argv[1:]\n"
        "p = json.loads(a[a.index('--params') + 1])\n"
        "print(json.dumps({'params': p, 'twice': 2 * p['x'], 'rest': [x for x in a if x != '--params'][1:]}))\n"
    )
    each = [{"x": 3}, {"x": 1}, {"x": 2}]
    argv = [sys.executable, str(bench / "one_run_per_row.py"), "--script", "tests/benchmarks/design.py"]
    argv += ["--params-each", json.dumps(each), "--", "--jobs", "2"]
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, check=True)
    out = json.loads(done.stdout)
    assert [r["params"] for r in out["rows"]] == each
    assert [r["twice"] for r in out["rows"]] == [6, 2, 4]
    assert all(r["rest"] == ["--jobs", "2"] for r in out["rows"]) and out["args"] == ["--jobs", "2"]
    bad = subprocess.run([*argv[:5], "[1, 2]"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "a JSON list of objects" in bad.stderr


def _two_results(tmp_path, monkeypatch):
    """A registry of two saved results: ``alpha`` (a count of 24 and a decode time of 0.0188 s) and ``beta``
    (a success of 61.25 %)."""
    import json

    mod = _results()
    results = tmp_path / "results"
    results.mkdir()
    alpha = {"rows": [{"n": 24, "success": 40.0}], "decode_seconds": {"median": 0.0188}, "wall_seconds": 300.56}
    (results / "alpha.json").write_text(json.dumps(alpha))
    (results / "beta.json").write_text(json.dumps({"rows": [{"success": 61.25}]}))
    monkeypatch.setattr(mod, "RESULTS", results)
    monkeypatch.setattr(mod, "REGISTRY", {n: mod.Result(("routekit", n)) for n in ("alpha", "beta")})
    monkeypatch.setattr(mod, "PAGE_SOURCES", {})
    return mod


def test_a_figure_only_another_pages_source_holds_has_no_saved_source(tmp_path, monkeypatch):
    """A page's figures come from the results it names (or renders, or declares): beta's 61.25 on a page that
    names alpha.json only is a coincidence, not a source."""
    mod = _two_results(tmp_path, monkeypatch)
    page = tmp_path / "page.md"
    page.write_text("From `alpha.json`: 40.00 % success, and 61.25 % elsewhere.\n")
    assert mod.check_orphans([page]) == [f"{page}:1: 61.25 % has no saved source"]
    page.write_text("From `alpha.json` and `beta.json`: 40.00 % success, and 61.25 % elsewhere.\n")
    assert mod.check_orphans([page]) == []


def test_a_time_is_matched_against_saved_times_in_its_unit(tmp_path, monkeypatch):
    """``24 ms`` is not alpha's count of 24: a figure printed with a unit of time matches only a saved time (a key
    that says it is one) in that unit; 19 ms and 5.0 minutes are alpha's decode median and wall time."""
    mod = _two_results(tmp_path, monkeypatch)
    page = tmp_path / "page.md"
    page.write_text("`alpha.json`: decoding 24 ms median, the run 5.0 min.\n")
    assert mod.check_orphans([page]) == [f"{page}:1: 24 ms has no saved source"]
    page.write_text("`alpha.json`: decoding 19 ms median, the run 5.0 min (301 s), 24 directions.\n")
    assert mod.check_orphans([page]) == []


def test_names_and_targets_are_not_figures():
    """Algorithm 4.1 and Python 3.11 are names; ``<= 250 ms`` and ``target 94.0`` are goals the page states."""
    mod = _results()
    text = "Algorithm 4.1 on Python 3.11: 1.5 % (target 94.0: met), decoding <= 250 ms, took 19 ms.\n"
    assert [shown for _, shown, _ in mod.figures(text)] == ["1.5 %", "19 ms"]
