"""Every real board of ../shared/data/excellon, alone and as a 3x4 panel, K = 2 and K = 4.

Reads each drill file (with its side files), plans each drill tool as its own pass, and
prints: holes, passes (tools), steps, travel, single-head travel, ratio, gain (w = 0.5),
seconds. Each plan gets --time-limit seconds (default 10).

    python benchmarks/bench_boards.py [--time-limit 10] [--robots 2,4] [--shared ../shared]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))

import coverplan  # noqa: E402
from coverplan.io.read.panel import panelise  # noqa: E402
from coverplan.planner import tool_passes  # noqa: E402

DRILL = (".drl", ".txt", ".xnc", ".ncd", ".cnc", ".xln")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--robots", default="2,4")
    ap.add_argument("--shared", default=str(HERE.parent.parent / "shared"))
    a = ap.parse_args()
    boards = sorted(p for p in (Path(a.shared) / "data" / "excellon" / "boards").iterdir() if p.suffix.lower() in DRILL)
    print(f"time limit {a.time_limit:g} s per plan, Δ = 8 mm, s_min = 96 mm ({time.strftime('%Y-%m-%d %H:%M')})\n")
    print("| board | layout | K | holes | passes | steps | travel mm | 1-head mm | ratio | gain | seconds |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for path in boards:
        try:
            ps0 = coverplan.read_points(path)
        except coverplan.InputError as e:
            print(f"| {path.name} | - | - | unreadable: {e} |")
            continue
        for layout in ("board", "3x4 panel"):
            ps = ps0 if layout == "board" else panelise(ps0, 3, 4, gap=(5.0, 5.0))
            passes, tools = tool_passes(ps, "passes")
            n_pass = 1 if passes is None else len(np.unique(passes))
            for k in map(int, a.robots.split(",")):
                t0 = time.perf_counter()
                p = coverplan.solve(
                    ps.xy, coverplan.Machine(k), baseline=True, time_limit=a.time_limit, passes=passes
                ).plan
                dt = time.perf_counter() - t0
                m = p.metrics
                ratio = m.travel / m.single_robot_travel if m.single_robot_travel else float("nan")
                gain = "-" if m.gain is None else f"{m.gain:.3f}"
                print(
                    f"| {path.name} | {layout} | {k} | {p.n_points} | {n_pass} | {p.n_steps} | {m.travel:.0f} | "
                    f"{m.single_robot_travel:.0f} | {ratio:.3f} | {gain} | {dt:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
