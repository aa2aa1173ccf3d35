"""Interruptions, determinism and bad input through the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import VERIFY_SCRIPT, wait_for_signal_handlers

from coverplan.io import write_points_csv


def _start(args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "coverplan.cli.app", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


#: ``coverplan ARGS`` whose planner makes the file MARK when it first reports the progress of STAGE
_ANNOUNCING = """
import os, sys
import coverplan.planner as planner

solve, mark, stage = planner.solve, sys.argv[1], sys.argv[2]


def announcing(*args, progress=None, **kwargs):
    def report(name, fraction):
        if name == stage and not os.path.exists(mark):
            open(mark, "w").close()
        if progress is not None:
            progress(name, fraction)

    return solve(*args, progress=report, **kwargs)


planner.solve = announcing
from coverplan.cli.app import main
main(sys.argv[3:], prog_name="coverplan")
"""


def _start_announcing(mark, stage, args):
    """The command ``args`` started; ``mark`` appears once its planner reports the progress of ``stage``."""
    return subprocess.Popen(
        [sys.executable, "-c", _ANNOUNCING, str(mark), stage, *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(proc, ready, what: str, hang: float = 600.0) -> None:
    """Wait until ``ready()`` while ``proc`` runs, however busy the machine (``hang`` s: it hangs)."""
    end = time.monotonic() + hang
    while not ready():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the run ended (exit {proc.returncode}) before {what}: {err[-400:]!r}")
        if time.monotonic() > end:
            proc.kill()
            proc.communicate()
            pytest.fail(f"still not {what} after {hang:.0f} s")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def big_csv(tmp_path_factory):
    rng = np.random.default_rng(11)
    pts = np.column_stack([rng.uniform(0, 450, 40000), rng.uniform(0, 300, 40000)])
    path = tmp_path_factory.mktemp("big") / "big.csv"
    write_points_csv(path, pts)
    return path


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_mid_run_writes_the_best_valid_plan(tmp_path, big_csv, sig):
    # the signal lands once the planner reports the ordering (every pass is split: a valid plan exists), which
    # takes 40k points far longer than the moment the signal needs to arrive, however busy the machine
    work = tmp_path / "work"
    work.mkdir()
    out, ordering = work / "plan.json", tmp_path / "ordering"
    proc = _start_announcing(ordering, "order", ["plan", big_csv, "-o", out, "--baseline", "--split", "greedy"])
    _wait_for(proc, ordering.exists, "ordering")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert out.exists(), "interrupted while ordering: the best plan so far must be written"
    v = subprocess.run(
        [sys.executable, str(VERIFY_SCRIPT), str(big_csv), str(out)], capture_output=True, text=True, timeout=600
    )
    assert v.returncode == 0, v.stdout
    assert json.loads(out.read_text())["interrupted"] is True
    assert [p.name for p in work.iterdir()] == ["plan.json"]  # no temp files left


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs a FIFO")
def test_signal_before_any_plan_writes_nothing(tmp_path):
    # the input is a FIFO held open: the reader waits for the rest of it, so the signal lands while reading,
    # before any plan exists, however busy the machine; nothing may be written
    fifo = tmp_path / "points.fifo"
    os.mkfifo(fifo)
    out = tmp_path / "plan.json"
    proc = _start(["plan", fifo, "-o", out, "-q"])
    writer = []

    def reading() -> bool:  # the FIFO opens for writing once the command has opened it for reading
        try:
            writer.append(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:  # ENXIO: no reader yet
            return False
        return True

    _wait_for(proc, reading, "reading its input")
    try:
        os.write(writer[0], b"x,y\n" + b"1.5,2.5\n" * 1000)  # some of it, never the end
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=600)
    finally:
        os.close(writer[0])
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["points.fifo"]


#: the command line, with a mark (a file) made as the slot stage starts
_MARK_SLOT_STAGE = """
import sys
import coverplan.planner.flows as flows
real, mark = flows.slot_stage, sys.argv[1]
def marked(*a, **kw):
    open(mark, "w").close()
    return real(*a, **kw)
flows.slot_stage = marked
sys.argv = ["coverplan"] + sys.argv[2:]
from coverplan.cli.entry import main
main()
"""


@pytest.fixture(scope="module")
def slot_board(tmp_path_factory):
    """An Excellon file of 3000 G85 slots (1 mm, 2-4 mm long) and 2000 holes: about 10^5 hits at a 0.002 mm cusp."""
    rng = np.random.default_rng(15)
    lines = ["M48", "METRIC,TZ", "T1C1.000", "%", "G90", "G05", "T1"]
    lines += [f"X{x:.3f}Y{y:.3f}" for x, y in rng.uniform(2, [448, 298], (2000, 2))]
    for (x, y), n, along in zip(
        rng.uniform(5, [440, 290], (3000, 2)), rng.uniform(2, 4, 3000), rng.random(3000) < 0.5, strict=True
    ):
        lines.append(f"X{x:.3f}Y{y:.3f}G85X{x + n * along:.3f}Y{y + n * (not along):.3f}")
    path = tmp_path_factory.mktemp("slots") / "slots.drl"
    path.write_text("\n".join(lines + ["M30"]) + "\n")
    return path


@pytest.mark.parametrize("signals", [1, 2])
def test_a_signal_in_the_slot_stage(tmp_path, slot_board, signals):
    """One signal while the slots go in: every slot goes in by the quick rule, the plan is written, marked, exit
    130; a second one aborts: exit 130, no plan, no internal error (a signal inside a compiled kernel's call)."""
    mark, out, pts = tmp_path / "mark", tmp_path / "plan.json", tmp_path / "points.csv"
    args = ["plan", slot_board, "-o", out, "--points-out", pts, "--slot-cusp", "0.002", "-q"]
    proc = subprocess.Popen(
        [sys.executable, "-c", _MARK_SLOT_STAGE, str(mark), *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    waited = time.perf_counter()
    while not mark.exists() and proc.poll() is None and time.perf_counter() - waited < 600:
        time.sleep(0.005)
    assert mark.exists(), proc.communicate()[1][-500:]
    proc.send_signal(signal.SIGINT)
    if signals == 2:
        time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "internal error" not in err, err
    if signals == 1:
        assert json.loads(out.read_text())["interrupted"] is True
        v = subprocess.run([sys.executable, str(VERIFY_SCRIPT), str(pts), str(out)], capture_output=True, text=True)
        assert v.returncode == 0, v.stdout
    else:
        assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name not in ("mark", "plan.json", "points.csv")]


@pytest.mark.parametrize("delay", [0.15, 0.4, 0.8, 1.5])
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_while_starting_up_is_exit_130_without_a_traceback(tmp_path, delay, sig):
    # the signal may land while Python imports the command, numpy or numba: one line, exit 130, nothing written
    # (the interpreter's own start-up, before any of coverplan runs, is not the program's to handle: the delay
    # counts from the moment the program catches the signals, however long a busy machine takes to get there)
    rng = np.random.default_rng(14)
    src = tmp_path / "p.csv"
    write_points_csv(src, rng.uniform(0, 300, (3000, 2)))
    out = tmp_path / "plan.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "coverplan", "plan", str(src), "-o", str(out), "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_signal_handlers(proc, signal.SIGINT, signal.SIGTERM)  # the delay counts from the program's start
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=240)
    if proc.returncode == 0:  # finished before the signal: a whole plan
        assert out.exists()
        return
    assert proc.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 2, err
    if out.exists():  # interrupted while optimising: the best valid plan, marked
        assert json.loads(out.read_text())["interrupted"] is True
    assert not [p for p in tmp_path.iterdir() if p.name not in ("p.csv", "plan.json")]


def test_same_seed_byte_identical_plans_across_thread_settings(tmp_path):
    rng = np.random.default_rng(13)
    src = tmp_path / "p.csv"
    write_points_csv(src, rng.uniform(0, 300, (1500, 2)))
    outs = []
    for i, threads in enumerate(["1", "2", "1"]):
        out = tmp_path / f"plan{i}.json"
        env = dict(os.environ, NUMBA_NUM_THREADS=threads)
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "coverplan.cli.app",
                "plan",
                str(src),
                "-o",
                str(out),
                "-q",
                "--baseline",
                "--seed",
                "5",
                "--no-timings",
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert r.returncode == 0, r.stderr
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] == outs[2]
    assert b'"timings"' not in outs[0]


def test_max_memory_refuses_before_starting(tmp_path):
    rng = np.random.default_rng(14)
    src = tmp_path / "p.csv"
    write_points_csv(src, rng.uniform(0, 300, (5000, 2)))
    out = tmp_path / "plan.json"
    r = subprocess.run(
        [sys.executable, "-m", "coverplan.cli.app", "plan", str(src), "-o", str(out), "-q", "--max-memory", "50"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "--max-memory" in r.stderr and "MB" in r.stderr
    assert not out.exists()


def test_memory_estimate_grows_with_points_and_heads():
    from coverplan.resources import estimate_memory_mb

    assert estimate_memory_mb(10**6, 2) > estimate_memory_mb(10**5, 2) > estimate_memory_mb(10**3, 2)
    assert estimate_memory_mb(10**5, 4) > estimate_memory_mb(10**5, 2)


def test_interrupted_sweep_rebuilds_its_table(tmp_path):
    rng = np.random.default_rng(21)
    src = tmp_path / "a.csv"
    write_points_csv(src, np.column_stack([rng.uniform(0, 300, 3000), rng.uniform(0, 200, 3000)]))
    out = tmp_path / "o"
    proc = _start(["sweep", src, "--heads", "1:8", "--s-min", "60:120:4", "--out", out, "--serial"])
    _wait_for(proc, lambda: len(list((out / "tasks").glob("*.json"))) >= 2, "two tasks stored")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 130, err
    stored = len(list((out / "tasks").glob("*.json")))
    rows = (out / "results.csv").read_text().strip().splitlines()
    assert stored >= 2 and len(rows) == 1 + stored  # the header and every stored task
