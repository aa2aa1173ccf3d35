"""Fuzzed input files through the CLI: a valid plan, or one clear error and exit 2.

Mutations of real files from ../shared/data (CSV, TSPLIB, Excellon): truncations,
byte flips, numbers replaced by NaN / inf / huge / negative / garbage, wrong units,
lines (tool definitions, coordinates) dropped or doubled. Run in-process with click's CliRunner so that many examples stay cheap;
a longer run: ``COVERPLAN_FUZZ_EXAMPLES=500 pytest tests/test_fuzz_cli.py``.
"""

from __future__ import annotations

import os
import re

import pytest
from click.testing import CliRunner
from conftest import DATA, contract_problems
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from coverplan.cli.app import main
from coverplan.io import read_points

BASES = {
    "csv": DATA / "excellon" / "csv" / "olimex_a64-olinuxino_revG-NPTH.drl.csv",
    "tsp": DATA / "tsplib" / "pcb442.tsp",
    "drl": DATA / "excellon" / "boards" / "olimex_teres-a64-main_revB-NPTH.drl",
}
EXAMPLES = int(os.environ.get("COVERPLAN_FUZZ_EXAMPLES", "40"))
NUM = re.compile(rb"-?\d+(\.\d+)?(e[+-]?\d+)?", re.IGNORECASE)


@st.composite
def mutated(draw):
    kind = draw(st.sampled_from(sorted(BASES)))
    data = bytearray(BASES[kind].read_bytes())
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "flip", "number", "drop", "double", "units"]))
        if op == "truncate" and data:
            del data[draw(st.integers(0, len(data) - 1)) :]
        elif op == "flip" and data:
            for _ in range(draw(st.integers(1, 8))):
                i = draw(st.integers(0, len(data) - 1))
                data[i] = draw(st.integers(0, 255))
        elif op == "number":
            nums = list(NUM.finditer(bytes(data)))
            if nums:
                m = nums[draw(st.integers(0, len(nums) - 1))]
                rep = draw(
                    st.sampled_from([b"nan", b"inf", b"-inf", b"1e300", b"abc", b"", b"-0", b"1e9", b"-1000", b"-3.5"])
                )
                data[m.start() : m.end()] = rep
        elif op == "units":  # wrong units: metric <-> inch, in the header or the M71/M72 codes
            swaps = [(b"METRIC", b"INCH"), (b"INCH", b"METRIC"), (b"M71", b"M72"), (b"M72", b"M71")]
            a, b = swaps[draw(st.integers(0, len(swaps) - 1))]
            data = bytearray(bytes(data).replace(a, b, 1))
        else:
            lines = bytes(data).split(b"\n")
            if lines:
                i = draw(st.integers(0, len(lines) - 1))
                if op == "drop":
                    del lines[i]
                else:
                    lines.insert(i, lines[i])
                data = bytearray(b"\n".join(lines))
    return kind, bytes(data)


@pytest.mark.skipif(not DATA.is_dir(), reason="needs ../shared/data")
@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(case=mutated())
def test_mutated_files_give_a_valid_plan_or_one_clear_error(tmp_path_factory, case):
    kind, data = case
    d = tmp_path_factory.mktemp("fuzz")
    src = d / f"input.{kind}"
    src.write_bytes(data)
    out = d / "plan.json"
    r = CliRunner().invoke(
        main,
        ["plan", str(src), "-o", str(out), "-q", "--split", "greedy", "--time-limit", "2"]
        + (["--fit", "300"] if kind == "tsp" else []),
    )
    text = r.output or ""
    event(f"{kind} exit {r.exit_code}")
    assert "Traceback" not in text
    assert r.exit_code in (0, 2), (r.exit_code, text)
    if r.exit_code == 2:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("coverplan: error:"), text
        assert not out.exists()
    else:
        import json

        pts = read_points(src, fit=300 if kind == "tsp" else None).xy
        assert contract_problems(pts, json.loads(out.read_text())) == []
    assert all(p.name in (src.name, "plan.json") for p in d.iterdir())  # no temp files left
