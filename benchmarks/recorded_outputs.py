"""Record what coverplan writes for a fixed set of commands, and compare two recordings byte for byte.

A change that should not change behaviour (a move of code between modules, a
new shape of the house) is checked by recording before and after it:

    python benchmarks/recorded_outputs.py record /tmp/before      # at the old commit
    python benchmarks/recorded_outputs.py record /tmp/after       # at the new one
    python benchmarks/recorded_outputs.py compare /tmp/before /tmp/after

Each case is one command line of ``coverplan`` (plan, verify, demo, tsp,
sweep) on real data from ``../shared/data`` or on the package's own demo
board, without a time limit and with ``--no-timings`` where the command takes
it, so the files it writes depend on the code alone.  A case's folder holds
every file the command wrote, its stdout and its exit code; stderr is kept
too.  ``compare`` masks what the clock writes (the seconds of summaries,
progress bars, the timings a plan or a sweep records) and the recording's own
folder, prints one line per file that still differs and exits 1 when any does.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
B = DATA / "excellon" / "boards"

# fmt: off
#: name -> (arguments after ``coverplan``; ``{out}`` is the case's folder)
CASES: dict[str, list[str]] = {
    "demo": ["demo", "--out", "{out}/demo"],
    "demo-k3-paper": ["demo", "--out", "{out}/demo", "-k", "3", "--spacing", "paper"],
    "ulx3s-two-files": [
        "plan",
        f"{B}/ulx3s-PTH.drl",
        f"{B}/ulx3s-NPTH.drl",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--points-out",
        "{out}/points.csv",
        "--steps-csv",
        "{out}/steps.csv",
        "--excellon-out",
        "{out}/heads",
        "--gcode-out",
        "{out}/prog.ngc",
        "--html",
        "{out}/plan.html",
        "--report",
        "{out}/report.md",
        "--kinematics",
        "mechanical",
        "--baseline",
    ],
    "ulx3s-report-json": [
        "plan",
        f"{B}/ulx3s-PTH.drl",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--report",
        "{out}/report.json",
        "--kinematics",
        "laser",
        "--objective",
        "time",
        "--baseline",
    ],
    "ulx3s-report-csv-merge": [
        "plan",
        f"{B}/ulx3s-PTH.drl",
        f"{B}/ulx3s-NPTH.drl",
        "--merge-files",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--report",
        "{out}/report.csv",
        "--steps-csv",
        "{out}/steps.csv",
    ],
    "a64-narrow-report": [
        "plan",
        f"{B}/olimex_a64-olinuxino_revG-PTH.drl",
        f"{B}/olimex_a64-olinuxino_revG-NPTH.drl",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--report",
        "{out}/report.md",
        "--baseline",
        "--excellon-out",
        "{out}/heads",
        "--gcode-out",
        "{out}/prog.ngc",
    ],
    "stm32-slots-bits": [
        "plan",
        f"{B}/olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--drills",
        "0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0,1.1,1.2,1.3,1.5,1.7,2.0,2.5,3.0,3.2,3.4,4.0",
        "--drill-tolerance",
        "0.15",
        "--plating-allowance",
        "0.1",
        "--max-hits",
        "120",
        "--kinematics",
        "mechanical",
        "--objective",
        "time",
        "--report",
        "{out}/report.md",
        "--excellon-out",
        "{out}/heads",
        "--gcode-out",
        "{out}/prog.ngc",
        "--points-out",
        "{out}/points.csv",
    ],
    "teres-slots-k3": [
        "plan",
        f"{B}/olimex_teres-a64-main_revB-PTH.drl",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "-k",
        "3",
        "--s-min",
        "40",
        "--baseline",
        "--steps-csv",
        "{out}/steps.csv",
        "--excellon-out",
        "{out}/heads",
    ],
    "power-unit-registered": [
        "plan",
        f"{B}/opencellular_power-unit_revA-PTH.drl",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--mirror",
        "x",
        "--rotate",
        "90",
        "--offset",
        "10,20",
        "--scale-ppm",
        "120,-80",
        "--points-out",
        "{out}/points.csv",
    ],
    "micro-panel-gain": [
        "plan",
        f"{B}/olimex_a20-olinuxino-micro_revL1-Drill.xnc",
        "--panel",
        "2x1",
        "--gap",
        "5",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--objective",
        "gain",
        "--baseline",
        "--tools",
        "merge",
    ],
    "lime2-k4": [
        "plan",
        f"{B}/olimex_a20-olinuxino-lime2_revK2-Drill.xnc",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "-k",
        "4",
        "--s-min",
        "30",
        "--kinematics",
        "laser",
        "--split",
        "greedy",
    ],
    "csv-exact": [
        "plan",
        f"{DATA}/excellon/csv/minnowmax_revA1-NCDRILL.drl.csv",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--split",
        "exact",
        "--baseline",
        "--seed",
        "3",
    ],
    "pcb-tsplib-fit": [
        "plan",
        f"{DATA}/tsplib/pcb1173.tsp",
        "--fit",
        "300",
        "-o",
        "{out}/plan.json",
        "--no-timings",
        "--baseline",
        "--report",
        "{out}/report.md",
    ],
    "tsp-engine": ["tsp", f"{DATA}/tsp/pla_r1k_2d.tsp", "-o", "{out}/tour.txt", "--seed", "1"],
    "sweep": [
        "sweep",
        f"{B}/ulx3s-PTH.drl",
        "--heads",
        "1,2,3",
        "--s-min",
        "40:80:40",
        "--delta",
        "8",
        "--out",
        "{out}/sweep",
    ],
}

#: name -> arguments of ``coverplan verify`` run after the case's plan (``{out}`` as above)
VERIFY: dict[str, list[str]] = {
    "ulx3s-two-files": [f"{B}/ulx3s-PTH.drl", f"{B}/ulx3s-NPTH.drl", "{out}/plan.json", "--kinematics", "mechanical"],
    "a64-narrow-report": [
        f"{B}/olimex_a64-olinuxino_revG-PTH.drl",
        f"{B}/olimex_a64-olinuxino_revG-NPTH.drl",
        "{out}/plan.json",
    ],
    "stm32-slots-bits": [f"{B}/olimex_stm32mp157-olinuxino-lime2_revB1-PTH.drl", "{out}/plan.json"],
    "power-unit-registered": [f"{B}/opencellular_power-unit_revA-PTH.drl", "{out}/plan.json"],
    "lime2-k4": [f"{B}/olimex_a20-olinuxino-lime2_revK2-Drill.xnc", "{out}/plan.json", "--kinematics", "laser"],
    "pcb-tsplib-fit": [f"{DATA}/tsplib/pcb1173.tsp", "--fit", "300", "{out}/plan.json"],
}
# fmt: on

#: what the clock writes: seconds in summaries and progress, and the timings a plan or a sweep records
_CLOCK = [
    (re.compile(rb"\d+(\.\d+)?\s?(s|ms)\b"), b"<s>"),
    (re.compile(rb"\b\d+:\d\d:\d\d\b"), b"<h:mm:ss>"),
    (re.compile(rb'"(timings|seconds|wall_s|elapsed_s)":\s?\{[^{}]*\}'), rb'"\1": {}'),
    (re.compile(rb'"(wall_s|elapsed_s|seconds|t_\w+)":\s?[0-9.eE+-]+'), rb'"\1": 0'),
]
#: the columns of a sweep's CSV tables that hold seconds
_CLOCK_COLUMNS = re.compile(r"^(seconds|t_\w+|wall_s|elapsed_s)$")


def _mask(data: bytes) -> bytes:
    for pat, rep in _CLOCK:
        data = pat.sub(rep, data)
    return data


def _mask_table_rows(data: bytes) -> bytes:
    """The summary table's ``seconds`` row (and the lines it wraps onto) without its figures, and the table's
    width (which that row sets) out of the comparison."""
    out, in_seconds = [], False
    for line in data.split(b"\n"):
        cells = line.split("│".encode())
        if len(cells) >= 4:
            label = cells[1].strip()
            in_seconds = label == b"seconds" or (in_seconds and not label)
            if in_seconds:
                line = "│".encode().join(cells[:2] + [b" <seconds> "] + cells[3:])
        out.append(
            re.sub(rb" +", b" ", re.sub(b"(?:" + "─".encode() + b")+", "─".encode(), line))
        )  # the width follows the row
    return b"\n".join(out)


def _mask_csv_columns(data: bytes) -> bytes:
    lines = data.decode("utf-8", "replace").split("\n")
    head = lines[0].split(",")
    drop = {i for i, name in enumerate(head) if _CLOCK_COLUMNS.match(name.strip())}
    if not drop:
        return data
    kept = [",".join(c for i, c in enumerate(ln.split(",")) if i not in drop) for ln in lines]
    return "\n".join(kept).encode()


def _normalised(path: Path, top: Path) -> bytes:
    """A recorded file as compared: the recording's own folder and the clock's readings masked."""
    data = path.read_bytes().replace(str(top).encode(), b"<recording>")
    data = _mask_table_rows(_mask(data))
    return _mask_csv_columns(data) if path.suffix == ".csv" else data


def record(dest: Path, names: list[str]) -> None:
    dest.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, COVERPLAN_WARMUP="0", NO_COLOR="1", COLUMNS="120")
    for name in names:
        out = dest / name
        out.mkdir(parents=True, exist_ok=True)
        args = [a.replace("{out}", str(out)) for a in CASES[name]]
        if args[0] == "plan":
            args += ["--threads", "2"]
        p = subprocess.run([sys.executable, "-m", "coverplan", *args], capture_output=True, env=env, check=False)
        (out / "_stdout").write_bytes(p.stdout)
        (out / "_stderr").write_bytes(_mask(p.stderr))
        (out / "_rc").write_text(f"{p.returncode}\n")
        if name in VERIFY:
            v = [a.replace("{out}", str(out)) for a in VERIFY[name]]
            q = subprocess.run([sys.executable, "-m", "coverplan", "verify", *v], capture_output=True, env=env)
            (out / "_verify").write_bytes(
                q.stdout + b"--- stderr\n" + _mask(q.stderr) + f"--- rc {q.returncode}\n".encode()
            )
        print(f"{name}: exit {p.returncode}", flush=True)


def _files(top: Path) -> dict[str, Path]:
    return {str(f.relative_to(top)): f for f in sorted(top.rglob("*")) if f.is_file()}


def compare(a: Path, b: Path) -> int:
    fa, fb = _files(a), _files(b)
    bad = 0
    for rel in sorted(set(fa) | set(fb)):
        if rel not in fa or rel not in fb:
            print(f"only in {'the first' if rel in fa else 'the second'}: {rel}")
            bad += 1
        elif not filecmp.cmp(fa[rel], fb[rel], shallow=False) and _normalised(fa[rel], a) != _normalised(fb[rel], b):
            print(f"differs: {rel}")
            bad += 1
    print(f"{len(set(fa) | set(fb))} files, {bad} differ")
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("record", help="run every case into DEST")
    r.add_argument("dest", type=Path)
    r.add_argument("--case", action="append", choices=sorted(CASES), help="only this case (repeatable)")
    c = sub.add_parser("compare", help="list the files that differ between two recordings")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args()
    if args.verb == "record":
        record(args.dest, args.case or list(CASES))
        return 0
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
