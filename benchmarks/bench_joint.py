"""Real boards on the machine's time: K = 2 against the single-head plan, each board alone.

    python benchmarks/bench_joint.py [--machines laser,mechanical] [--time-limit 20] [--shared ../shared]
                                     [--boards NAME,...]

Every drill file of ``../shared/data/excellon/boards`` read by ``coverplan.read_points``, one pass per drill
tool, planned by ``coverplan.solve(ps, Machine(2), objective="time", kinematics=<preset>, baseline=True,
time_limit=...)``; the time gain is the synchronous makespan of the single-head plan (the baseline's
order, K = 1) over the synchronous makespan of the returned plan.  ``chosen`` is what the plan says it
is (``metrics.chosen``, "-" where the planner does not say).  Prints one Markdown row per board and
machine, then per machine the mean gain, the smallest and the number of boards slower than one head.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DRILL = (".drl", ".txt", ".xnc", ".ncd", ".cnc", ".xln")


def main() -> None:
    import coverplan

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machines", default="laser,mechanical")
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--boards", default=None, help="comma-separated file names (default: all)")
    ap.add_argument("--shared", default=str(HERE.parent.parent / "shared"))
    a = ap.parse_args()
    boards = sorted(p for p in (Path(a.shared) / "data" / "excellon" / "boards").iterdir() if p.suffix.lower() in DRILL)
    if a.boards:
        keep = set(a.boards.split(","))
        boards = [b for b in boards if b.name in keep]
    coverplan.solve(
        np.random.default_rng(1).uniform(0, 200, (60, 2)),
        coverplan.Machine(2),
        objective="time",
        kinematics="laser",
        baseline=True,
    )  # compile outside the clock
    print(
        f"K = 2, Δ = 8 mm, s_min = 96 mm, --objective time --baseline --time-limit {a.time_limit:g}, tool passes "
        f"({time.strftime('%Y-%m-%d %H:%M')}, coverplan at {Path(coverplan.__file__).parent})\n"
    )
    print("| board | machine | holes | steps | 1-head s | K = 2 s | time gain | chosen | seconds |")
    print("|---|---|---:|---:|---:|---:|---:|---|---:|")
    gains: dict[str, list[float]] = {}
    for mach in a.machines.split(","):
        for path in boards:
            try:
                ps = coverplan.read_points(path)
            except coverplan.InputError:
                continue
            t0 = time.perf_counter()
            p = coverplan.solve(
                ps, coverplan.Machine(2), objective="time", kinematics=mach, baseline=True, time_limit=a.time_limit
            ).plan
            dt = time.perf_counter() - t0
            tm = p.metrics.time
            g = tm.gain_synchronous
            gains.setdefault(mach, []).append(g)
            print(
                f"| {path.name} | {mach} | {p.n_points} | {p.n_steps} | {tm.single_head:.2f} | "
                f"{tm.synchronous:.2f} | {g:.3f} | {p.metrics.chosen or '-'} | {dt:.1f} |",
                flush=True,
            )
    print()
    print("| machine | boards | mean time gain | min | slower than one head |")
    print("|---|---:|---:|---:|---:|")
    for mach, g in gains.items():
        arr = np.array(g)
        print(f"| {mach} | {arr.size} | {arr.mean():.3f} | {arr.min():.3f} | {int((arr < 1 - 1e-9).sum())} |")


if __name__ == "__main__":
    main()
