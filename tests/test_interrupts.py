"""Ctrl-C (issue 28, item 5): one or two SIGINTs to the whole process group, as a terminal sends them, end any
command with ``routekit: interrupted`` and exit status 130 -- no traceback, no worker process left running, no
output written, not even half a file. How fast is measured by tests/benchmarks/interrupts.py (target: 2 s);
here the command only has to end well before it would have finished on its own."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import psutil
import pytest
from conftest import OFFICE

GIVE_UP_S = 20  # the commands below run for minutes when not interrupted


def session_processes(sid: int) -> list[psutil.Process]:
    """Every live process of session ``sid`` (routekit and anything it started)."""
    out = []
    for p in psutil.process_iter():
        try:
            if os.getsid(p.pid) == sid and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except (psutil.Error, ProcessLookupError, PermissionError):
            pass
    return out


def interrupt(args, *, cwd, signals: int, workers: int) -> tuple[subprocess.CompletedProcess, float, list]:
    """Start ``routekit ARGS`` in its own session, wait until it has ``workers`` child processes (and a moment
    more, so they are busy), send ``signals`` SIGINTs 0.3 s apart to its process group; the finished process, the
    seconds from the first SIGINT to its end, and the processes of its session still alive afterwards."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "routekit", *map(str, args)],
        cwd=cwd,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    root = psutil.Process(proc.pid)

    def busy_workers():
        found = []
        for child in root.children(recursive=True):
            try:
                if "resource_tracker" not in " ".join(child.cmdline()):
                    found.append(child)
            except psutil.Error:
                pass
        return found

    deadline = time.monotonic() + 120
    while len(busy_workers()) < workers and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    time.sleep(1.5)
    assert proc.poll() is None, "the command ended before it was interrupted"
    sent = time.monotonic()
    for k in range(signals):
        os.killpg(proc.pid, signal.SIGINT)
        if k + 1 < signals:
            time.sleep(0.3)
    try:
        out, err = proc.communicate(timeout=GIVE_UP_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"still running {GIVE_UP_S} s after Ctrl-C; stderr: {err[-2000:]}")
    took = time.monotonic() - sent
    time.sleep(0.5)
    left = session_processes(proc.pid)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), took, left


def check_interrupted(run, left) -> None:
    assert run.returncode == 130, run.stderr
    assert "Traceback" not in run.stderr and "psutil" not in run.stderr, run.stderr
    assert run.stderr.strip().splitlines()[-1] == "routekit: interrupted", run.stderr
    assert run.stdout == ""  # no partial table
    assert left == [], f"processes left running: {[p.cmdline() for p in left]}"


@pytest.mark.parametrize("signals", [1, 2])
def test_ctrl_c_stops_parallel_cross_validation_and_its_workers(tmp_path, signals):
    run, _, left = interrupt(
        ["segment", "cv", OFFICE, "--jobs", "2", "--max-iterations", "0", "--quiet"],
        cwd=tmp_path,
        signals=signals,
        workers=2,
    )
    check_interrupted(run, left)


@pytest.mark.parametrize("signals", [1, 2])
def test_ctrl_c_during_training_writes_nothing(tmp_path, signals):
    out = tmp_path / "out"
    out.mkdir()
    run, _, left = interrupt(
        ["segment", "train", OFFICE, "-o", out / "m.crf", "--max-iterations", "0", "--quiet"],
        cwd=tmp_path,
        signals=signals,
        workers=0,
    )
    check_interrupted(run, left)
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("signals", [1, 2])
def test_a_clean_up_that_hangs_is_cut_short_and_removes_half_written_files(tmp_path, signals):
    """A command whose clean-up never finishes (here: it swallows KeyboardInterrupt while an atomic write is
    open, as a pool waiting for a busy worker would): the second Ctrl-C, or the watchdog after the first, ends the
    process with exit 130 and removes the temporary file."""
    import textwrap

    script = textwrap.dedent(f"""
        import sys, time
        from routekit.segment import model_file
        from routekit.segment.plumbing import cli
        from routekit.segment.plumbing.atomic_write import atomic_output

        def stuck(path):
            with atomic_output({str(tmp_path / "half.txt")!r}) as fh:
                fh.write("half")
                fh.flush()
                print("writing", flush=True)
                while True:
                    try:
                        time.sleep(60)
                    except KeyboardInterrupt:
                        pass

        model_file.read_model_file = stuck  # segment tag reads its --model through it first
        sys.exit(cli.main(["segment", "tag", "--model", {str(OFFICE / "a1.jsonl")!r}, "go"]))
    """)
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        cwd=tmp_path,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline() == "writing\n"
    assert [p.name[:10] for p in tmp_path.iterdir()] == [".half.txt."]  # the write is under way
    for _k in range(signals):
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.3)
    _, err = proc.communicate(timeout=GIVE_UP_S)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["routekit: interrupted"]
    assert list(tmp_path.iterdir()) == []
