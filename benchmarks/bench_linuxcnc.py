"""The plan's makespan against LinuxCNC's own clock: real boards run on LinuxCNC's simulated machine.

For every board: plan it (greedy split, no joint search, seed 0) on K heads with Δ = 8 mm and the
given s_min, time it on the machine spec (``--kinematics``: a preset or a TOML), write the G-code
program and its sample configuration with that spec, run it on LinuxCNC headless
(``tests/linuxcnc_run.py``), and read the controller's fire log (``coverplan.io.read.firelog``).  Prints one
row a board: steps, holes, the controller's seconds (first firing to the last acknowledge, on the
controller's clock), the plan's synchronous makespan, their ratio, and the checks: every hole fired
once by its head at its place (largest miss, µm), the largest spread of one step's firings (servo
periods).  With ``--calibrate`` it then fits the spec to each board's log (``coverplan calibrate``,
the other board held out) and prints how the fitted spec predicts the held-out board.

    python benchmarks/bench_linuxcnc.py --kinematics mechanical --keep /tmp/logs
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import linuxcnc_run  # noqa: E402

BOARDS = ROOT.parent / "shared" / "data" / "excellon" / "boards"
CASES = {
    "ulx3s-PTH": ("ulx3s-PTH.drl", 2, 40.0),
    "stm32mp157-lime2-PTH": ("olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl", 3, 40.0),
}


def plan_board(name: str, spec):
    import coverplan

    file, k, s_min = CASES[name]
    ps = coverplan.read_points(BOARDS / file)
    plan = coverplan.solve(
        ps, coverplan.Machine(heads=k, delta=8.0, s_min=s_min), split="greedy", search="none", seed=0
    ).plan
    return ps, plan


def check_log(log, plan, ps) -> tuple[float, int]:
    """Largest miss of a firing from its planned hole (mm) and the largest spread of a step (servo periods).

    Raises AssertionError when a hole is not fired exactly once by its head in the plan's order."""
    from coverplan.io.read.firelog import fire_events, step_events
    from coverplan.io.write.gcode import TABLE_AXIS, head_axes

    k = plan.machine.heads
    letters = head_axes(k)
    ev = fire_events(log)
    axes = ev.joint_axes
    miss = 0.0
    for r in range(k):
        holes = [int(p) for p in plan.steps[:, r] if p >= 0]
        assert len(ev.fire[r]) == len(holes), (r, len(ev.fire[r]), len(holes))
        x = ev.joints[r][:, axes.index(letters[r])] + ev.dx[r]
        y = ev.joints[r][:, axes.index(TABLE_AXIS)] + ev.dy[r]
        d = np.hypot(x - ps.xy[holes, 0], y - ps.xy[holes, 1])
        miss = max(miss, float(d.max()))
    st = step_events(log)
    assert len(st.t) == plan.n_steps, (len(st.t), plan.n_steps)
    assert (st.heads == (plan.steps >= 0)).all(), "the heads of every step fired together"
    period = float(np.min(np.diff(np.unique(log.col("t")))))
    return miss, int(round(float(st.spread.max()) / period))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kinematics", default="mechanical", help="preset name or machine TOML (default mechanical)")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated boards: " + ", ".join(CASES))
    ap.add_argument("--keep", type=Path, default=None, help="folder to keep every board's program, plan and log")
    ap.add_argument("--calibrate", action="store_true", help="fit the spec on each board's log, predict the other")
    args = ap.parse_args(argv)
    why = linuxcnc_run.missing()
    if why:
        print(f"LinuxCNC cannot run here: {why}")
        return 1
    from coverplan.io.read.firelog import read_fire_log
    from coverplan.io.write.gcode import write_gcode
    from coverplan.kinematics import resolve_machine_spec, time_plan

    spec = resolve_machine_spec(args.kinematics)
    rows, logs, plans = [], {}, {}
    print(
        "| board | K | holes | steps | controller s | plan s | plan / controller | miss µm | spread (servo periods) | wall s |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in args.cases.split(","):
        ps, plan = plan_board(name, spec)
        plan_s = time_plan(plan, spec, points=ps).makespan
        work = Path(tempfile.mkdtemp(prefix="coverplan-bench-linuxcnc-"))
        try:
            linuxcnc_run.prepare(work)
            prog = work / "board.ngc"
            write_gcode(prog, plan, ps, spec=spec, passes=plan.step_pass, title=name)
            cfg = work / "board-linuxcnc"
            linuxcnc_run.derive_sim(cfg)
            t0 = time.perf_counter()
            run = linuxcnc_run.run_linuxcnc(cfg, prog, work, timeout=1800)
            wall = time.perf_counter() - t0
            if run.result is None or run.result.get("error") or run.result.get("errors"):
                print(f"| {name} | run failed: {run.result or run.why_not} |")
                continue
            log = read_fire_log(run.log)
            from coverplan.kinematics.calibrate import log_steps

            st = log_steps([log])
            ctl_s = float(st.done[-1] - st.t[0])
            miss, spread = check_log(log, plan, ps)
            k = plan.machine.heads
            print(
                f"| {name} | {k} | {ps.n} | {plan.n_steps} | {ctl_s:.2f} | {plan_s:.2f} | {plan_s / ctl_s:.4f} |"
                f" {miss * 1000:.2f} | {spread} | {wall:.0f} |",
                flush=True,
            )
            rows.append((name, ctl_s, plan_s))
            logs[name], plans[name] = log, (plan, ps, ctl_s)
            if args.keep:
                dest = args.keep / name
                dest.mkdir(parents=True, exist_ok=True)
                shutil.copy(run.log, dest / "fire.log")
                shutil.copy(prog, dest / "board.ngc")
                (dest / "plan.json").write_text(plan.to_json_text())
        finally:
            shutil.rmtree(work, ignore_errors=True)
    if args.calibrate and len(logs) >= 2:
        from coverplan.kinematics.calibrate import calibrate

        print()
        print(
            "| fitted on | predicts | step_s ms | head_s ms | move_s ms | dwell s | held-out plan s | controller s | error |"
        )
        print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
        names = list(logs)
        for a in names:
            for b in names:
                if a == b:
                    continue
                cal = calibrate([logs[a]], spec, hold_out=0.0)
                plan, ps, ctl_s = plans[b]
                pred = time_plan(plan, cal.spec, points=ps).makespan
                c = cal.constants
                dw = c["dwell"] if not isinstance(c["dwell"], dict) else c["dwell"]["default"]
                print(
                    f"| {a} | {b} | {c['step_s'] * 1000:.2f} | {c['head_s'] * 1000:.2f} | {c['move_s'] * 1000:.2f} |"
                    f" {dw:.4f} | {pred:.2f} | {ctl_s:.2f} | {pred / ctl_s - 1:+.2%} |"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
