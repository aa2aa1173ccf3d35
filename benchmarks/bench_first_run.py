"""The first run after install: `pip install .`, the first `coverplan demo` on an empty kernel cache, and more.

    python benchmarks/bench_first_run.py [--repeats 2] [--no-install] [--board PATH]

In a fresh virtual environment (a temporary folder) this times:

* ``pip install -q <this checkout>`` (the README's first command, without the demo);
* ``coverplan demo`` with an empty ``XDG_CACHE_HOME`` (an empty numba cache: every kernel compiled),
  ``--repeats`` times, each with a cache of its own, and once more on the cache of the last (warm);
* ``coverplan plan BOARD --fit 450 --time-limit 10`` on an empty cache (BOARD: TSPLIB rl5915, 5 915 holes).

Printed for each: wall seconds, the child's user CPU seconds (above wall: work side by side, the warm-up
process's among it) and the load average before it.  ``--no-install`` uses this interpreter's coverplan
instead of a fresh venv (for comparing two versions of the code under the same conditions).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_sweep import _cpu  # noqa: E402

REPO = HERE.parent
BOARD = REPO.parent / "shared" / "data" / "tsplib" / "rl5915.tsp"


def timed(cmd: list[str], env: dict | None = None) -> tuple[float, float, float]:
    """Run ``cmd``; its wall and user CPU seconds and the load average before it."""
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    return wall, resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - before, load


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2, help="cold demos, each on an empty cache")
    ap.add_argument("--no-install", action="store_true", help="use this interpreter's coverplan, no fresh venv")
    ap.add_argument("--board", type=Path, default=BOARD, help="the board planned at --time-limit 10")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats: at least 1 (the warm demo runs on the last cold run's cache)")
    print(f"# {_cpu()}, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.no_install:
            coverplan = [sys.executable, "-m", "coverplan"]
        else:
            subprocess.run([sys.executable, "-m", "venv", str(tmp / "V")], check=True)
            rows.append(
                (
                    "pip install -q .",
                    *timed([str(tmp / "V" / "bin" / "python"), "-m", "pip", "install", "-q", str(REPO)]),
                )
            )
            coverplan = [str(tmp / "V" / "bin" / "coverplan")]

        def cache(name: str) -> dict:
            (tmp / name).mkdir()
            return {**os.environ, "XDG_CACHE_HOME": str(tmp / name)}

        for r in range(args.repeats):
            env = cache(f"cold{r}")
            rows.append(
                ("coverplan demo, empty cache", *timed([*coverplan, "demo", "--out", str(tmp / "D"), "--quiet"], env))
            )
        rows.append(("coverplan demo, warm", *timed([*coverplan, "demo", "--out", str(tmp / "D"), "--quiet"], env)))
        if args.board.is_file():
            plan = [
                *coverplan,
                "plan",
                str(args.board),
                "--fit",
                "450",
                "--time-limit",
                "10",
                "-o",
                str(tmp / "p.json"),
            ]
            rows.append((f"plan {args.board.name} --time-limit 10, empty cache", *timed(plan, cache("board"))))
    print(f"{'what':<48} {'wall s':>7} {'user s':>7} {'load':>5}")
    for what, wall, user, load in rows:
        print(f"{what:<48} {wall:7.1f} {user:7.1f} {load:5.2f}")
    if not args.no_install:
        install = rows[0][1]
        demos = [w for what, w, _, _ in rows if what == "coverplan demo, empty cache"]
        print(f"install + first demo: {install + demos[0]:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
