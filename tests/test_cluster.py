"""Parallel jobs on a Dask cluster (``--scheduler``): the same results as a local run, one-line unit failures, shared
inputs scattered once per worker, and feature caches whose hits do not depend on what ran before."""

from __future__ import annotations

import copy
import json
import os
import sys
import time

import numpy as np
import pytest
from conftest import OFFICE
from joblib import delayed

from routekit.backend.actions import execute, forward_walk
from routekit.backend.maps import Pose
from routekit.follow.environments import Episode, OfficeEnvironment
from routekit.follow.features import FeatureSpace
from routekit.follow.geometry import path_geometry
from routekit.follow.rollout import follow_dir
from routekit.segment.corpus import read_corpus, write_jsonl
from routekit.segment.plumbing.cli import main
from routekit.segment.plumbing.errors import CorpusError, TaskError
from routekit.segment.plumbing.parallel import Scheduler, current_scheduler, run_parallel, use_scheduler
from routekit.segment.sdc import Sdc, Span


@pytest.fixture(scope="module")
def cluster():
    """One real LocalCluster of 2 single-process workers for the module's Dask runs."""
    scheduler = Scheduler(local_workers=2)
    scheduler.connect()
    yield scheduler
    scheduler.close()


@pytest.fixture
def small_corpus(tmp_path):
    path = tmp_path / "small.jsonl"
    write_jsonl(read_corpus(OFFICE)[::9], path)
    return path


def _late_first(k: int, n: int):
    time.sleep(0.15 * (n - k))  # the first task submitted finishes last
    return k


def _fails_at(k: int, bad: int, error: str = "value"):
    if k == bad:
        if error == "corpus":
            raise CorpusError("bad label 'X'", path="c.jsonl", line=k)
        raise ValueError(f"bad {k}\nsecond line")
    return k


def _dies_at(k: int, bad: int):
    if k == bad:
        os._exit(3)  # the worker process dies
    time.sleep(0.5)
    return k


def _where(k: int, shared):
    return os.getpid(), id(shared), len(shared)


# -- the runner on both backends -------------------------------------------------------------------------


@pytest.mark.parametrize("backend", ["local", "dask"])
def test_results_come_back_in_submission_order_and_progress_per_finished_unit(backend, request, capsys):
    context = use_scheduler(request.getfixturevalue("cluster") if backend == "dask" else None)
    with context:
        out = run_parallel([delayed(_late_first)(k, 4) for k in range(4)], jobs=2, name="t: unit")
    assert out == [0, 1, 2, 3]
    assert [line.strip() for line in capsys.readouterr().err.splitlines()] == [
        f"t: unit {k}/4 done" for k in range(1, 5)
    ]


@pytest.mark.parametrize("backend,jobs", [("local", 1), ("local", 2), ("dask", 2)])
def test_a_failing_task_is_one_error_naming_its_unit(backend, jobs, request):
    scheduler = request.getfixturevalue("cluster") if backend == "dask" else None
    with use_scheduler(scheduler), pytest.raises(TaskError) as info:
        run_parallel([delayed(_fails_at)(k, 2) for k in range(4)], jobs=jobs, progress=False, name="t: unit")
    assert str(info.value) == "t: unit 3/4: ValueError: bad 2 second line"
    with (
        use_scheduler(scheduler),
        pytest.raises(CorpusError) as info,
    ):  # routekit's own errors keep their class and location
        run_parallel([delayed(_fails_at)(k, 1, "corpus") for k in range(3)], jobs=jobs, progress=False, name="t: unit")
    assert str(info.value) == "c.jsonl:1: bad label 'X' (t: unit 2/3)"


def test_a_dead_worker_is_one_error_naming_the_units_it_may_have_run():
    with pytest.raises(TaskError) as info:
        run_parallel([delayed(_dies_at)(k, 0) for k in range(3)], jobs=2, progress=False, name="t: unit")
    message = str(info.value)
    assert message.startswith("t: unit 1") and "of 3 (a worker failed): TerminatedWorkerError" in message
    assert "\n" not in message


def test_cli_prints_a_task_failure_as_one_line(small_corpus, monkeypatch, capsys):
    import routekit.segment.cross_validation as cv

    def broken(k, *args):
        raise RuntimeError(f"fold {k} ran out of memory")

    monkeypatch.setattr(cv, "_run_fold", broken)  # jobs 1 runs in this process
    assert main(["segment", "cv", str(small_corpus), "--folds", "3", "--quiet"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == "routekit: error: cv: fold 1/3: RuntimeError: fold 0 ran out of memory"
    assert not any("Traceback" in line for line in err)


def test_shared_inputs_reach_each_worker_once(cluster):
    big = list(range(50_000))
    with use_scheduler(cluster):
        got = run_parallel([delayed(_where)(k, big) for k in range(8)], jobs=2, progress=False)
    assert all(n == len(big) for _, _, n in got)
    copies = {}
    for pid, obj, _ in got:
        copies.setdefault(pid, set()).add(obj)
    # one deserialised copy per worker process, whatever number of tasks it ran (not one per task)
    assert all(len(ids) == 1 for ids in copies.values()) and len(copies) <= 2


# -- the option ------------------------------------------------------------------------------------------


def test_without_dask_the_option_is_a_usage_error_naming_the_extra(small_corpus, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    args = ["segment", "cv", str(small_corpus), "--folds", "3"]
    assert main(args + ["--scheduler", "local:2"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "pip install '.[cluster]'" in err[0] and "distributed" in err[0]
    monkeypatch.setenv("ROUTEKIT_SCHEDULER", "tcp://127.0.0.1:8786")
    assert main(args) == 2
    assert ".[cluster]" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["local:0", "local:two", " "])
def test_malformed_scheduler_is_a_usage_error(value, small_corpus, capsys):
    assert main(["compare", str(small_corpus), "--maps", str(OFFICE / "maps"), "--scheduler", value]) == 2
    assert "--scheduler" in capsys.readouterr().err


def test_the_environment_variable_is_the_default(small_corpus, monkeypatch, capsys):
    monkeypatch.setenv("ROUTEKIT_SCHEDULER", "local:0")
    assert main(["segment", "cv", str(small_corpus), "--folds", "3"]) == 2
    assert "--scheduler local:0" in capsys.readouterr().err
    assert current_scheduler() is None  # nothing leaks out of a command


# -- the commands: the JSON of a Dask run is the local run's ---------------------------------------------


def _json(argv, capsys) -> str:
    assert main(argv) == 0
    return capsys.readouterr().out


def test_segment_cv_on_a_local_cluster_matches_the_local_run(small_corpus, capsys):
    args = ["segment", "cv", str(small_corpus), "--folds", "3", "--max-iterations", "20", "--json", "--quiet"]
    local = _json(args + ["--jobs", "2"], capsys)
    assert _json(args + ["--scheduler", "local:2"], capsys) == local  # the option itself, its own cluster
    assert json.loads(local)["folds"] == 3


def test_compare_on_a_cluster_matches_the_local_run(small_corpus, cluster, capsys):
    args = [
        "compare",
        str(small_corpus),
        "--maps",
        str(OFFICE / "maps"),
        "--folds",
        "3",
        "--max-iterations",
        "20",
        "--json",
        "--quiet",
    ]
    local = _json(args + ["--jobs", "2"], capsys)
    with use_scheduler(cluster):
        assert _json(args, capsys) == local
    assert len(json.loads(local)["rows"]) == 4


def test_policy_eval_on_a_cluster_matches_the_local_run(cluster, tmp_path, monkeypatch, capsys):
    """``policy eval --env office`` on the cluster, twice, and with ``--jobs 2`` and ``--jobs 1`` locally: the same
    JSON. The embedded corpus is replaced by every 9th office instruction (its maps beside it): the runs still
    train and follow every fold (about 17 test directions each, the three configurations' units, the selection
    row's chunkings), which is all the cluster changes; more directions per fold would only repeat the same units."""
    import routekit.backend.cli as backend_cli

    corpus = tmp_path / "office"
    corpus.mkdir()
    write_jsonl(read_corpus(OFFICE)[::9], corpus / "slice.jsonl")
    (corpus / "maps").symlink_to(OFFICE / "maps", target_is_directory=True)
    monkeypatch.setattr(backend_cli, "default_corpus", lambda: corpus)
    args = [
        "policy",
        "eval",
        "--env",
        "office",
        "--rounds",
        "1",
        "--train-limit",
        "5",
        "--epochs",
        "2",
        "--configs",
        "complete",
        "--kbest",
        "2",
        "--json",
    ]  # 2 chunkings: the selection row, kept small
    local = _json(args + ["--jobs", "2"], capsys)
    with use_scheduler(cluster):
        first = _json(args, capsys)
        again = _json(args, capsys)  # the same workers, warm from the first run
    assert first == local and again == local
    assert _json(args + ["--jobs", "1"], capsys) == local  # policy's default --jobs is the machine's cores
    rows = {r["config"]: r for r in json.loads(local)["rows"]}
    assert {"complete", "complete+chunking-selection"} <= set(rows)
    assert rows["complete"]["n"] == 50  # the slice's directions, every one followed


# -- caches: a hit returns what recomputation would ------------------------------------------------------


def test_path_features_on_a_warm_environment_are_the_cold_ones(corridor):
    path, north = ["S", "J.D101", "J.D102", "J.D103", "X1", "R1"], 90.0
    warm, cold = OfficeEnvironment(copy.deepcopy(corridor)), OfficeEnvironment(copy.deepcopy(corridor))
    path_geometry(warm, path, north + 4e-4, 0.0)  # a heading that rounds to the same 1e-3
    np.testing.assert_array_equal(path_geometry(warm, path, north, 0.0), path_geometry(cold, path, north, 0.0))
    with pytest.raises(ValueError):  # hits are shared: nobody may change one
        path_geometry(warm, path, north, 0.0)[0] = 1.0


def test_moves_on_a_warm_map_are_the_cold_ones(corridor):
    warm, cold = copy.deepcopy(corridor), copy.deepcopy(corridor)
    near, exact = Pose("S", 90.0 + 4e-7), Pose("S", 90.0)
    forward_walk(warm, near), execute("GHR1", near, warm)
    assert forward_walk(warm, exact) == forward_walk(cold, exact)
    assert execute("GHR1", exact, warm) == execute("GHR1", exact, cold)


def test_a_rollout_on_a_warm_environment_is_the_cold_one(corridor):
    span = lambda t: Span(None, None, t)  # noqa: E731
    sdcs = (
        Sdc(verb=span("go"), spatial_relation=span("right"), landmark=span("hall")),
        Sdc(verb=span("enter"), spatial_relation=span("left"), landmark=span("door")),
    )
    features = FeatureSpace(indicators=("last_sdc",))

    def rows(env, heading):
        got = []
        ep = Episode("t", "corridor", Pose("S", heading), sdcs, None, "105")
        follow_dir(env, ep, features, lambda B, active, actions, expert: got.append(B.copy()) or 0)
        return got

    warm, cold = OfficeEnvironment(copy.deepcopy(corridor)), OfficeEnvironment(copy.deepcopy(corridor))
    rows(warm, 90.0 + 3e-4)  # an earlier task, from a nearly equal heading
    a, b = rows(warm, 90.0), rows(cold, 90.0)
    assert len(a) == len(b) > 0
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


_TIED_PATHS = """
import json, networkx as nx
from routekit.follow.semantic_map import SemanticMap
g = nx.Graph()
for i in range(4):
    for j in range(4):
        g.add_node(f"n{i}{j}", x=10 * i, y=10 * j)
for i in range(4):
    for j in range(4):
        for a, b in ((i + 1, j), (i, j + 1)):
            if a < 4 and b < 4:
                g.add_edge(f"n{i}{j}", f"n{a}{b}", length=10.0)  # a grid: many shortest paths of equal length
m = SemanticMap(g, "n00")
m.know_everything(())
print(json.dumps({s: m.shortest_paths(s) for s in sorted(g)}, sort_keys=True))
"""


def test_shortest_known_paths_do_not_depend_on_the_process_string_hashing():
    """Worker processes hash strings with their own seeds; the known graph must not inherit the sets' order, or
    ties between equally short paths (and so the features and the rollouts) change from one worker to another."""
    import subprocess

    outs = {
        subprocess.run(
            [sys.executable, "-c", _TIED_PATHS],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONHASHSEED": str(seed)},
        ).stdout
        for seed in range(4)
    }
    assert len(outs) == 1
