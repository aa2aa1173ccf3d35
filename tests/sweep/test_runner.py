"""Tests of :mod:`coverplan.sweep.runner`: outputs, failures, the task store and resume, serial vs distributed."""

from __future__ import annotations

import json

import pytest
from conftest import DATA

from coverplan.exceptions import InputError
from coverplan.sweep import COLUMNS, TIMING_COLUMNS, parse_values, read_table, run_sweep, runner

PCB442 = DATA / "tsplib" / "pcb442.tsp"
GRID = {"heads": [1, 2], "s_min": [60.0, 96.0], "delta": [8.0]}


def _without_timings(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


# -- serial: outputs, failures, resume ----------------------------------------------


def test_bad_input_fails_only_its_own_tasks(tmp_path, boards):
    out = tmp_path / "out"
    res = run_sweep(boards[:2], heads=[1, 2], s_min=[96.0], delta=[8.0], out=out, split="greedy", serial=True)
    assert len(res) == 2 * 2 and res.complete and res.ran == 4 and res.skipped == 0
    for r in res:
        if r["name"] == "broken":
            assert r["error"] and "banana" in r["error"] and r["steps"] is None
        else:
            assert r["error"] is None, r["error"]
            assert r["steps"] >= r["points"] / r["robots"] and r["travel"] > 0 and r["gain"] > 0
            if r["robots"] == 1:
                assert r["steps"] == r["points"] and r["gain"] == pytest.approx(1.0)
    assert res.failed == 2
    # the table on disk holds the same rows, in grid order
    table = read_table(out / "results.csv")
    assert list(table[0]) == list(COLUMNS)
    assert table == [dict(r) for r in res]
    assert [(r["name"], r["robots"]) for r in table] == [("rand200", 1), ("rand200", 2), ("broken", 1), ("broken", 2)]
    for name in ("rand200", "broken", "corpus"):
        png = out / "plots" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(list((out / "tasks").glob("*.json"))) == 4


def test_resume_runs_only_missing_tasks(tmp_path, boards):
    out = tmp_path / "out"
    good = [boards[2]]
    first = run_sweep(good, **GRID, out=out, split="greedy", serial=True, max_tasks=2, plots=False)
    assert first.ran == 2 and len(first) == 2 and not first.complete
    stored = {p.name: p.read_text() for p in (out / "tasks").glob("*.json")}
    assert len(stored) == 2
    seen = []
    second = run_sweep(good, **GRID, out=out, split="greedy", serial=True, progress=seen.append, plots=False)
    assert second.ran == 2 and second.skipped == 2 and len(second) == 4 and second.complete
    assert seen[0].skipped == 2 and seen[0].done == 2 and seen[-1].done == 4 and seen[-1].eta == 0.0
    for name, text in stored.items():  # the finished tasks were not run again
        assert (out / "tasks" / name).read_text() == text
    # a lost task file: only that task runs
    victim = sorted((out / "tasks").glob("*.json"))[1]
    lost = json.loads(victim.read_text())
    victim.unlink()
    third = run_sweep(good, **GRID, out=out, split="greedy", serial=True, plots=False)
    assert third.ran == 1 and third.skipped == 3
    assert _without_timings([r for r in third if r["task"] == lost["task"]]) == _without_timings([lost])
    assert _without_timings(third) == _without_timings(second)
    # other settings are other tasks
    fourth = run_sweep(good, **GRID, out=out, split="greedy", serial=True, seed=1, max_tasks=1, plots=False)
    assert fourth.ran == 1 and fourth.skipped == 0


def test_failed_tasks_are_retried_when_the_input_is_fixed(tmp_path, boards):
    out = tmp_path / "out"
    grid = {"heads": [2], "s_min": [96.0], "delta": [8.0]}
    res = run_sweep([boards[1]], **grid, out=out, split="greedy", serial=True, plots=False)
    assert res.failed == 1
    boards[1].write_text("x,y\n0,0\n100,1\n5,30\n110,31\n")
    again = run_sweep([boards[1]], **grid, out=out, split="greedy", serial=True, plots=False)
    assert again.ran == 1 and again.failed == 0 and again[0]["steps"] == 2


def test_without_distributed_runs_serially_and_says_so(tmp_path, boards, monkeypatch):
    monkeypatch.setattr(runner, "distributed_available", lambda: False)  # where run_sweep looks it up
    seen = []
    res = run_sweep(
        [boards[2]],
        heads=[2],
        s_min=[96.0],
        delta=[8.0],
        out=tmp_path / "o",
        split="greedy",
        progress=seen.append,
        plots=False,
    )
    assert res.mode == "serial" and "not installed" in res.message
    assert any(s.message and "serially" in s.message for s in seen)
    with pytest.raises(InputError, match="cluster"):
        run_sweep([boards[2]], heads=[2], s_min=[96.0], delta=[8.0], out=tmp_path / "o", serial=False)
    with pytest.raises(InputError, match="cluster"):
        run_sweep([boards[2]], heads=[2], s_min=[96.0], delta=[8.0], out=tmp_path / "o", scheduler="tcp://127.0.0.1:1")


# -- distributed --------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    c = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    yield c
    c.close()


@pytest.mark.slow
def test_cluster_gives_the_serial_table(tmp_path, boards, cluster):
    inputs = [boards[0], boards[1], PCB442] if PCB442.exists() else boards
    grid = {"heads": [1, 2], "s_min": [60.0, 96.0], "delta": [8.0]}
    serial = run_sweep(inputs, **grid, out=tmp_path / "serial", split="greedy", serial=True, plots=False)
    seen = []
    dist = run_sweep(
        inputs, **grid, out=tmp_path / "dist", split="greedy", scheduler=cluster.scheduler_address, progress=seen.append
    )
    assert dist.mode == "distributed" and dist.ran == len(serial) == 12
    assert _without_timings(dist) == _without_timings(serial)
    assert read_table(tmp_path / "dist") == [dict(r) for r in dist]
    assert dist.failed == serial.failed == 4
    # the work was shared, and each worker read each input at most once
    workers = {r["worker"] for r in dist if not r["error"]}
    assert len(workers) == 2
    for w in workers:
        for name in {r["name"] for r in dist if not r["error"]}:
            mine = [r for r in dist if r["worker"] == w and r["name"] == name]
            assert sum(1 for r in mine if not r["read_cached"]) <= 1
    assert seen[-1].done == 12 and seen[-1].failed == 4 and max(s.running for s in seen) == 2
    assert (tmp_path / "dist" / "plots" / "corpus.png").exists()


@pytest.mark.slow
def test_cluster_resumes_a_serial_sweep(tmp_path, boards, cluster):
    out = tmp_path / "out"
    first = run_sweep([boards[2]], **GRID, out=out, split="greedy", serial=True, max_tasks=2, plots=False)
    rest = run_sweep([boards[2]], **GRID, out=out, split="greedy", scheduler=cluster.scheduler_address, plots=False)
    assert rest.ran == 2 and rest.skipped == 2
    assert _without_timings(rest[:2]) == _without_timings(first)


def test_a_changed_input_is_planned_again(tmp_path, boards):
    out = tmp_path / "out"
    grid = {"heads": [2], "s_min": [96.0], "delta": [8.0]}
    first = run_sweep([boards[2]], **grid, out=out, split="greedy", serial=True, plots=False)
    assert first.ran == 1 and first[0]["points"] == 120
    boards[2].write_text("x,y\n" + "\n".join(f"{i},{i % 7}" for i in range(300)) + "\n")
    again = run_sweep([boards[2]], **grid, out=out, split="greedy", serial=True, plots=False)
    assert again.ran == 1 and again.skipped == 0 and again[0]["points"] == 300


def test_a_symlinked_duplicate_input_is_refused(tmp_path, boards):
    link = tmp_path / "same.csv"
    link.symlink_to(boards[0])
    with pytest.raises(InputError, match="same file"):
        run_sweep([boards[0], link], **GRID, out=tmp_path / "out", serial=True, plots=False)


def test_a_huge_grid_is_refused_at_once(tmp_path, boards, monkeypatch):
    # refused from the sizes of its factors: the 10^7 tasks are never built, the folder never made
    def never(*a, **k):
        raise AssertionError("the tasks of a grid too large were built")

    monkeypatch.setattr(runner, "_make_tasks", never)
    grid = {
        "heads": parse_values("1:100", kind=int),
        "s_min": parse_values("1:1000"),
        "delta": parse_values("1:100"),
    }
    with pytest.raises(InputError, match="10000000 tasks"):
        run_sweep([boards[0]], **grid, out=tmp_path / "out", serial=True)
    assert not (tmp_path / "out").exists()


def test_tables_never_replace_an_input(tmp_path, boards):
    out = tmp_path / "o"
    out.mkdir()
    mine = out / "results.csv"
    mine.write_text(boards[0].read_text())
    with pytest.raises(InputError, match="is the input"):
        run_sweep([mine], **GRID, out=out, serial=True, plots=False, force=True)
    assert mine.read_text() == boards[0].read_text() and not (out / "tasks").exists()


def test_a_users_table_needs_force(tmp_path, boards):
    out = tmp_path / "o"
    out.mkdir()
    (out / "results.csv").write_text("my own numbers\n")
    with pytest.raises(InputError, match="exists already"):
        run_sweep([boards[0]], **GRID, out=out, serial=True, plots=False)
    assert (out / "results.csv").read_text() == "my own numbers\n" and not (out / "tasks").exists()
    res = run_sweep([boards[0]], **GRID, out=out, serial=True, plots=False, force=True, split="greedy")
    assert res.complete
    again = run_sweep([boards[0]], **GRID, out=out, serial=True, plots=False, split="greedy")  # its own folder now
    assert again.skipped == len(again)


def test_an_unwritable_folder_is_refused_before_any_task(tmp_path, boards, monkeypatch):
    from coverplan.sweep import store

    def refuse(folder):
        raise InputError(f"{folder}: cannot write in the output folder: Read-only file system")

    monkeypatch.setattr(runner, "probe_folder", refuse)
    with pytest.raises(InputError, match="cannot write"):
        run_sweep([boards[0]], **GRID, out=tmp_path / "o", serial=True, plots=False)
    assert not list((tmp_path / "o" / "tasks").glob("*.json"))
    assert store.probe_folder(tmp_path) is None
