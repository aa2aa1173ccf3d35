"""Time and peak memory against N: split, order, whole plan, K = 2 and 4.

Random points on a 450 x 300 mm panel (density grows with N, as on denser boards),
each size in its own subprocess so ru_maxrss is its own. Prints a Markdown table, the
fitted growth exponent of each column (least squares on log-log), and writes a log-log
plot to benchmarks/out/scale.png.

    python benchmarks/bench_scale.py [--sizes 1000,10000,100000,1000000] [--robots 2,4]
                                     [--time-limit 600] [--split best]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

CHILD = r"""
import json, resource, sys, time
import numpy as np
import coverplan
n, k, split, tl = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
tl = None if tl == "none" else float(tl)
rng = np.random.default_rng(n)
pts = np.column_stack([rng.uniform(0, 450, n), rng.uniform(0, 300, n)])
coverplan.solve(pts[:200], coverplan.Machine(k), split=split, baseline=True)  # compile outside the clock
t0 = time.perf_counter()
p = coverplan.solve(pts, coverplan.Machine(k), split=split, baseline=True, time_limit=tl)
wall = time.perf_counter() - t0
print(json.dumps({"n": n, "k": k, "steps": p.n_steps, "travel": p.metrics.travel,
  "gain": p.metrics.gain, "t": p.timings, "wall": wall,
  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--robots", default="2,4")
    ap.add_argument("--time-limit", default="600")
    ap.add_argument("--split", default="best")
    a = ap.parse_args()
    rows = []
    print(f"split={a.split} time_limit={a.time_limit}\n")
    print("| N | K | steps | gain | split s | order s | baseline s | wall s | peak MB |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for k in map(int, a.robots.split(",")):
        for n in map(int, a.sizes.split(",")):
            r = subprocess.run(
                [sys.executable, "-c", CHILD, str(n), str(k), a.split, a.time_limit], capture_output=True, text=True
            )
            if r.returncode != 0:
                print(f"| {n} | {k} | failed: {(r.stderr.strip().splitlines() or ['?'])[-1]} |", flush=True)
                continue
            d = json.loads(r.stdout.strip().splitlines()[-1])
            rows.append(d)
            t = d["t"]
            print(
                f"| {n} | {k} | {d['steps']} | {d['gain']:.3f} | {t['split']:.2f} | {t['order'] + t['insert']:.1f} | "
                f"{t['baseline']:.1f} | {d['wall']:.1f} | {d['peak_mb']:.0f} |",
                flush=True,
            )
    print()
    for k in sorted({d["k"] for d in rows}):
        sel = [d for d in rows if d["k"] == k]
        if len(sel) < 2:
            continue
        ln = np.log([d["n"] for d in sel])
        for name, vals in (
            ("split", [d["t"]["split"] for d in sel]),
            ("order", [d["t"]["order"] + d["t"]["insert"] for d in sel]),
            ("whole plan", [d["wall"] for d in sel]),
            ("peak memory", [d["peak_mb"] for d in sel]),
        ):
            slope = np.polyfit(ln, np.log(np.maximum(vals, 1e-4)), 1)[0]
            print(f"K = {k}: {name} grows as N^{slope:.2f}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for k in sorted({d["k"] for d in rows}):
            sel = [d for d in rows if d["k"] == k]
            ns = [d["n"] for d in sel]
            ax[0].loglog(ns, [d["wall"] for d in sel], "o-", label=f"whole plan, K={k}")
            ax[0].loglog(ns, [d["t"]["split"] for d in sel], "s--", label=f"split, K={k}")
            ax[1].loglog(ns, [d["peak_mb"] for d in sel], "o-", label=f"K={k}")
        ax[0].set_xlabel("N"), ax[0].set_ylabel("seconds"), ax[0].legend(fontsize=8)
        ax[1].set_xlabel("N"), ax[1].set_ylabel("peak MB"), ax[1].legend(fontsize=8)
        (HERE / "out").mkdir(exist_ok=True)
        fig.tight_layout()
        fig.savefig(HERE / "out" / "scale.png", dpi=100)
    except Exception as e:  # noqa: BLE001 - the table is the result; the plot is a convenience
        print(f"(no plot: {e})")


if __name__ == "__main__":
    main()
