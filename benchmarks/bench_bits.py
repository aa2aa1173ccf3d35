"""The 16 real boards with a shop's stock of metric bits: passes before and after the tool map.

Each drill file of ../shared/data/excellon/boards is planned twice on K heads
(default 2, Δ = 8, s_min = 96, the mechanical preset for the seconds): with
its own tools (one pass per tool) and with ``drills`` = the stock below, a
plating allowance and a tolerance (plating from the file, else its name, else
assumed plated).  Prints per board: holes, passes before -> after, the largest
|bit - (finished + allowance)|, steps and synchronous seconds before -> after,
and whether both plans pass the contract check.

    python benchmarks/bench_bits.py [--time-limit 3] [--robots 2] [--stock 0.3,...] [--tolerance 0.1]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))

import coverplan  # noqa: E402
from coverplan.drill.toolmap import ToolMap, parse_drills  # noqa: E402
from coverplan.plan import check_plan  # noqa: E402
from coverplan.planner import SolveParams  # noqa: E402

DRILL = (".drl", ".txt", ".xnc", ".ncd", ".cnc", ".xln")
STOCK = "0.3,0.35,0.4,0.5,0.55,0.6,0.7,0.8,0.9,1.0,1.1,1.2,1.3,1.5,1.7,2.0,2.2,2.5,3.0,3.1,3.2,3.4,3.8,4.0,4.7,5.7"


def boards(shared: Path) -> list[Path]:
    """The drill files (side files such as nc_param.txt left out)."""
    d = shared / "data" / "excellon" / "boards"
    return sorted(p for p in d.iterdir() if p.suffix.lower() in DRILL and "nc_param" not in p.name)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=3.0)
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--stock", default=STOCK)
    ap.add_argument("--tolerance", type=float, default=0.1)
    ap.add_argument("--allowance", type=float, default=0.1)
    ap.add_argument("--shared", default=str(HERE.parent.parent / "shared"))
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    tm = ToolMap(parse_drills(a.stock), tolerance=a.tolerance, plating_allowance=a.allowance, plated=True)
    print(
        f"{time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} ({platform.processor() or platform.machine()}),"
        f" K = {a.robots}, time limit {a.time_limit:g} s a plan, machine mechanical"
    )
    print(
        f"stock of {len(tm.bits)} bits: {a.stock}; tolerance {a.tolerance:g} mm, plating allowance {a.allowance:g} mm\n"
    )
    print("| board | holes | passes before | after | max off mm | steps before | after | s before | after | valid |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    tot = np.zeros(6)
    for path in boards(Path(a.shared)):
        ps = coverplan.read_points(path)
        params = SolveParams(time_limit=a.time_limit, kinematics="mechanical", seed=0)
        machine = coverplan.Machine(a.robots)
        before = coverplan.solve(ps, machine, params).plan
        after = coverplan.solve(ps, machine, params, drills=tm).plan
        off = max(abs(m["bit_size"] - (m["size"] + (a.allowance if m["plated"] else 0.0))) for m in after.tools.map)
        ok = not check_plan(ps.xy, before.to_dict()) and not check_plan(ps.xy, after.to_dict())
        nb = len(np.unique(before.step_pass)) if before.step_pass is not None else 1
        na = len(np.unique(after.step_pass)) if after.step_pass is not None else 1
        sb, sa = before.metrics.time.synchronous, after.metrics.time.synchronous
        tot += [nb, na, before.n_steps, after.n_steps, sb, sa]
        print(
            f"| {path.name} | {ps.n} | {nb} | {na} | {off:.3f} | {before.n_steps} | {after.n_steps} |"
            f" {sb:.1f} | {sa:.1f} | {'yes' if ok else 'NO'} |",
            flush=True,
        )
    print(
        f"| **total** | | {tot[0]:.0f} | {tot[1]:.0f} | | {tot[2]:.0f} | {tot[3]:.0f} | {tot[4]:.1f} | {tot[5]:.1f} | |"
    )


if __name__ == "__main__":
    main()
