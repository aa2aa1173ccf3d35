"""Wall-clock speeds that the unit tests check by counts and CPU seconds only: reading, the shift histogram, polls.

Each row is one measurement on the wall clock (and the process's CPU seconds
beside it), with the bound it is meant to keep and whether it did:

- reading a CSV of 2 * 10^5 and 10^6 random points (``coverplan.read_points``;
  ``tests/io/read/test_csvfile.py`` checks that a good file is parsed in one
  ``numpy.loadtxt`` call and never scanned line by line), bound 2 s per 2 * 10^5 rows;
- the shift histogram of a panel (``dominant_shift``) on 10^5 copies of one
  point (``tests/split/test_translation.py`` counts the pairs it reads: at
  most ``PAIRS``), bound 10 s;
- how often the TSP engine on two threads polls ``should_stop`` while its
  workers kick (``tests/tsp/test_solver.py`` checks that it polls and obeys
  the first yes), bound: at least 10 polls a second.

    python benchmarks/bench_speed.py
"""

from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))


def _timed(call):
    t, c = time.perf_counter(), time.process_time()
    out = call()
    return time.perf_counter() - t, time.process_time() - c, out


def main() -> None:
    import coverplan
    from coverplan.io import read_points, write_points_csv
    from coverplan.split.translation import dominant_shift
    from coverplan.tsp import solve as tsp_solve

    print(
        f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )
    print("| what | wall s | CPU s | measure | bound | held |")
    print("| --- | ---: | ---: | ---: | ---: | :---: |")
    rows = []

    def row(what, wall, cpu, measure, bound, held):
        rows.append(held)
        print(f"| {what} | {wall:.2f} | {cpu:.2f} | {measure} | {bound} | {'yes' if held else 'NO'} |", flush=True)

    rng = np.random.default_rng(2)
    with tempfile.TemporaryDirectory() as tmp:
        for n in (200_000, 1_000_000):
            path = Path(tmp) / f"p{n}.csv"
            write_points_csv(path, rng.uniform(0, 500, (n, 2)))
            wall, cpu, _ = _timed(lambda path=path: read_points(path))
            bound = 2.0 * n / 200_000
            row(f"read_points: CSV of {n} points", wall, cpu, f"{wall:.2f} s", f"{bound:g} s", wall < bound)

    copies = np.tile([[10.0, 20.0]], (100_000, 1))
    wall, cpu, _ = _timed(lambda: dominant_shift(copies, coverplan.Machine(2)))
    row("dominant_shift: 100000 copies of one point", wall, cpu, f"{wall:.2f} s", "10 s", wall < 10.0)

    c = np.random.default_rng(23).random((30000, 4))
    tsp_solve(c[:3000], time_limit=0.2, threads=2)  # the kernels loaded
    stages, polls = [], []

    def stop():
        if stages and stages[-1] == "kicks":
            polls.append(time.perf_counter())
        return len(polls) > 1 and polls[-1] - polls[0] >= 2.0  # two seconds of kicking

    wall, cpu, _ = _timed(
        lambda: tsp_solve(c, time_limit=60, threads=2, should_stop=stop, progress=lambda s, f: stages.append(s))
    )
    rate = (len(polls) - 1) / max(1e-9, polls[-1] - polls[0]) if len(polls) > 1 else 0.0
    row("tsp.solve: should_stop polls while kicking, 2 threads", wall, cpu, f"{rate:.0f} / s", ">= 10 / s", rate >= 10)
    print(f"\nheld in {sum(rows)} of {len(rows)}; load at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
