"""The one provenance function (issue 36, item 1): every field the issue lists, the data files' SHA-256, the
dirty flag of a checkout with an uncommitted change, and a command line that re-parses to its argv."""

from __future__ import annotations

import hashlib
import shlex
import subprocess
import time

import pytest

from routekit.segment.plumbing.provenance import provenance

ARGV = ["routekit", "policy", "eval", "--trainer", '{"learner": "softmax", "epochs": 3}', "--jobs", "2", "it's"]
FIELDS = {
    "command",
    "argv",
    "routekit",
    "commit",
    "dirty",
    "started",
    "ended",
    "wall_seconds",
    "peak_rss_kb",
    "cores",
    "jobs",
    "versions",
    "data_sha256",
}


def _git(repo, *args):
    subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True)


@pytest.fixture
def repo(tmp_path):
    r = tmp_path / "repo"
    r.mkdir()
    _git(r, "init", "-q")
    (r / "a.txt").write_text("one\n")
    _git(r, "add", "a.txt")
    _git(r, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "first")
    return r


def test_every_field_the_issue_lists(tmp_path):
    t = time.time()
    block = provenance(ARGV, t, t + 1.5, jobs=2)
    assert FIELDS <= set(block)
    assert set(block["versions"]) == {"python", "numpy", "python-crfsuite", "scikit-learn", "networkx", "spacy"}
    assert block["wall_seconds"] == 1.5 and block["jobs"] == 2 and block["cores"] >= 1
    assert block["started"].endswith("+00:00") and block["started"] <= block["ended"]
    assert isinstance(block["peak_rss_kb"], int)


def test_the_command_reparses_to_its_argv():
    block = provenance(ARGV, 0.0, 1.0)
    assert shlex.split(block["command"]) == ARGV == block["argv"]


def test_sha256_of_every_data_file(tmp_path):
    data = tmp_path / "data"
    (data / "sub").mkdir(parents=True)
    (data / "sub" / "f.bin").write_bytes(b"\x00route\xff" * 1000)
    (data / "g.txt").write_text("go left\n")
    single = tmp_path / "alone.txt"
    single.write_text("x")
    block = provenance(ARGV, 0.0, 1.0, data_dirs=[data, single])
    want = {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in (data / "g.txt", data / "sub" / "f.bin")}
    want[str(single)] = hashlib.sha256(b"x").hexdigest()
    assert block["data_sha256"] == want


def test_the_dirty_flag_follows_an_uncommitted_change(repo):
    clean = provenance(ARGV, 0.0, 1.0, repo=repo)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip()
    assert clean["commit"] == head and clean["dirty"] is False
    (repo / "a.txt").write_text("two\n")
    assert provenance(ARGV, 0.0, 1.0, repo=repo)["dirty"] is True


def test_a_saved_result_rewritten_by_an_earlier_run_is_not_a_dirty_checkout(repo):
    """Regenerating results one after another rewrites tracked files under notebooks/policy_results: the code
    that runs is still the commit's, so the next run's block is clean; any other tracked change is dirty."""
    saved = repo / "notebooks" / "policy_results" / "r.json"
    saved.parent.mkdir(parents=True)
    saved.write_text("{}\n")
    _git(repo, "add", str(saved))
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "a result")
    saved.write_text('{"made": "again"}\n')
    assert provenance(ARGV, 0.0, 1.0, repo=repo)["dirty"] is False
    (repo / "a.txt").write_text("code\n")
    assert provenance(ARGV, 0.0, 1.0, repo=repo)["dirty"] is True


def test_the_state_at_the_start_is_what_ran(repo):
    """A command that rewrites a tracked output file (a predictions file saved beside its result) ran on a clean
    checkout: the block records the state taken before it ran; a commit made meanwhile is named apart."""
    from routekit.segment.plumbing.provenance import git_state

    at_start = git_state(repo)
    (repo / "a.txt").write_text("the command's own output\n")
    block = provenance(ARGV, 0.0, 1.0, repo=repo, git_at_start=at_start)
    assert block["dirty"] is False and block["commit"] == at_start[0] and "commit_at_end" not in block
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "second")
    block = provenance(ARGV, 0.0, 1.0, repo=repo, git_at_start=at_start)
    assert block["commit"] == at_start[0] and block["commit_at_end"] == git_state(repo)[0] != at_start[0]


def test_outside_git_the_commit_is_unknown(tmp_path):
    block = provenance(ARGV, 0.0, 1.0, repo=tmp_path)
    assert block["commit"] is None and block["dirty"] is None


def test_save_result_runs_another_checkout_and_records_its_commit_and_the_data_it_reads(repo, tmp_path):
    """``save_result.py --checkout DIR`` (what ``results.py --run`` does for a registered commit) runs DIR's script,
    records DIR's commit, and hashes each ``--reads`` path besides the ``--data`` directories."""
    import json
    import sys

    from conftest import ROOT

    (repo / "bench.py").write_text('import json, sys\nprint(json.dumps({"argv": sys.argv[1:], "figure": 1.5}))\n')
    _git(repo, "add", "bench.py")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "bench")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip()
    data, extra = tmp_path / "data", tmp_path / "corpus.txt"
    data.mkdir()
    (data / "d.txt").write_text("d\n")
    extra.write_text("c\n")
    out = tmp_path / "out.json"
    script = ROOT / "tests" / "benchmarks" / "save_result.py"
    cmd = [sys.executable, str(script), "-o", str(out), "--checkout", str(repo), "--reads", str(extra), "--"]
    subprocess.run([*cmd, "python", "bench.py", "--data", str(data), "--jobs", "2"], check=True, cwd=tmp_path)
    doc = json.loads(out.read_text())
    assert doc["result"] == {"argv": ["--data", str(data), "--jobs", "2"], "figure": 1.5}  # the checkout's script ran
    prov = doc["provenance"]
    assert (prov["commit"], prov["dirty"], prov["jobs"]) == (head, False, 2)
    assert prov["argv"] == ["python", "bench.py", "--data", str(data), "--jobs", "2"]
    assert prov["data_sha256"] == {
        str(data / "d.txt"): hashlib.sha256(b"d\n").hexdigest(),
        str(extra): hashlib.sha256(b"c\n").hexdigest(),
    }


def test_save_result_runs_a_later_script_on_an_earlier_checkout_and_records_it(repo, tmp_path):
    """``--script-from COMMIT`` (issue 33's factor script on its parent's code): the checkout stays at its commit,
    the command runs COMMIT's version of the script on it, and the block names that script's commit and SHA-256."""
    import json
    import sys

    from conftest import ROOT

    text = b'import json, os\nprint(json.dumps({"code": open("a.txt").read(), "figure": 2.5}))\n'
    (repo / "bench.py").write_bytes(text)
    _git(repo, "add", "bench.py")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "bench")
    later = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip()
    (repo / "a.txt").write_text("two\n")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-am", "code changes")
    _git(repo, "checkout", "-q", "--detach", "HEAD~2")  # the code before the script was written
    earlier = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip()
    assert not (repo / "bench.py").exists()
    out = tmp_path / "out.json"
    script = ROOT / "tests" / "benchmarks" / "save_result.py"
    cmd = [sys.executable, str(script), "-o", str(out), "--checkout", str(repo), "--script-from", later, "--"]
    subprocess.run([*cmd, "python", "bench.py"], check=True, cwd=repo)
    doc = json.loads(out.read_text())
    assert doc["result"] == {"code": "one\n", "figure": 2.5}  # the later script, on the earlier code
    prov = doc["provenance"]
    assert (prov["commit"], prov["dirty"]) == (earlier, False)
    assert prov["script_from"] == {"path": "bench.py", "commit": later, "sha256": hashlib.sha256(text).hexdigest()}


def test_a_script_from_a_commit_that_lacks_it_is_a_one_line_error(repo, tmp_path):
    """``--script-from`` naming a commit without the script: exit 2, one line naming the commit and the path, and
    nothing written."""
    import sys

    from conftest import ROOT

    out = tmp_path / "out.json"
    script = ROOT / "tests" / "benchmarks" / "save_result.py"
    cmd = [sys.executable, str(script), "-o", str(out), "--checkout", str(repo), "--script-from", "HEAD", "--"]
    done = subprocess.run([*cmd, "python", "bench.py"], capture_output=True, text=True, cwd=repo)
    assert done.returncode == 2 and not out.exists()
    last = done.stderr.strip().splitlines()[-1]
    assert "--script-from: HEAD:bench.py is not in" in last and "Traceback" not in done.stderr
