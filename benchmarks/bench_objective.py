"""--objective time against --objective travel through the CLI: makespan, travel, K = 2.

python benchmarks/bench_objective.py [--shared ../shared]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SETS = [
    ("pcb442", "tsplib/pcb442.tsp", ["--fit", "450"]),
    ("pcb1173", "tsplib/pcb1173.tsp", ["--fit", "450"]),
    ("rl5915", "tsplib/rl5915.tsp", ["--fit", "450"]),
    ("minnowboard-turbot", "excellon/boards/minnowboard-turbot_F200-ThruHolePlated.ncd", []),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default=str(HERE.parent.parent / "shared"))
    a = ap.parse_args()
    data = Path(a.shared) / "data"
    print(f"K = 2, Δ = 8, s_min = 96, synchronous makespan ({time.strftime('%Y-%m-%d %H:%M')})\n")
    print(
        "| set | machine | makespan s (travel) | makespan s (time) | time saves % | travel mm (travel) | travel mm (time) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, rel, extra in SETS:
            for mach in ("laser", "mechanical"):
                res = {}
                for obj in ("travel", "time"):
                    out = Path(tmp) / f"{name}-{mach}-{obj}.json"
                    subprocess.run(
                        [
                            sys.executable,
                            "-m",
                            "coverplan.cli.app",
                            "plan",
                            str(data / rel),
                            *extra,
                            "-o",
                            str(out),
                            "--machine",
                            mach,
                            "--objective",
                            obj,
                            "-q",
                            "--force",
                        ],
                        check=True,
                    )
                    d = json.loads(out.read_text())["metrics"]
                    res[obj] = (d["time"]["synchronous"], d["travel"])
                save = (1 - res["time"][0] / res["travel"][0]) * 100
                print(
                    f"| {name} | {mach} | {res['travel'][0]:.2f} | {res['time'][0]:.2f} | {save:.1f} | "
                    f"{res['travel'][1]:.0f} | {res['time'][1]:.0f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
