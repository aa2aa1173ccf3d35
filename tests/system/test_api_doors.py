"""Seeded fault trials of the public doors: each class of silent wrong result, lax type or internal error.

Every trial draws its values with a fixed seed from the whole class, not only from the examples that
found it, so a fix at the cause passes them all and a fix of the examples does not:

1. the API's entry points refuse bools where numbers go, text where bools go, NaN and infinity,
   wrong shapes and negative counts, with one line (InputError) before any work;
2. hit limits are whole numbers of at most MAX_HITS (10^9): more is one line, exit 2 on the CLI;
3. registration: a second side (``mirror``) is registered with fiducials, two or more; a fit whose
   handedness the fiducials contradict is refused; an exact fit passes a tolerance of 0;
4. several files stepped into a panel: ``input.files`` gives every copy's range, and verify checks it;
5. bit life: a head's bit of a tool goes on where it left off when the head returns to the tool;
6. the timings: reading, the makespans and writing are recorded; the compiled centres are the old ones.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import DATA, assert_valid_plan

import coverplan
from coverplan import Machine, SolveParams, Transform
from coverplan.cli.app import main
from coverplan.drill.bits import bit_changes, hits_per_bit
from coverplan.drill.toolmap import MAX_HITS, Bit, ToolMap
from coverplan.exceptions import InputError
from coverplan.io import write_points_csv
from coverplan.io.read.pointset import PointSet

SEED = 20261225
B = DATA / "excellon" / "boards"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def one_line_error(call):
    """``call()`` raises InputError with one line, and nothing else escapes."""
    with pytest.raises(InputError) as e:
        call()
    msg = str(e.value)
    assert msg and "\n" not in msg, msg
    return msg


def cli_error(r):
    text = r.output or ""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert r.exit_code == 2, (r.exit_code, text)
    assert "internal error" not in text and "Traceback" not in text, text
    assert lines and lines[-1].startswith("coverplan: error:"), text
    return lines[-1]


def small_board(rng, n=30, tools=2):
    xy = np.column_stack([rng.uniform(0, 150, n), rng.uniform(0, 90, n)])
    tool = rng.integers(0, tools, n)
    tl = [{"index": i, "name": f"T{i + 1:02d}", "diameter": 0.3 + 0.1 * i, "plated": True} for i in range(tools)]
    return PointSet(xy=xy, tool=tool.astype(np.int64), tools=tl, source="board.drl", fmt="excellon")


# ---------------------------------------------------------------------------
# 1. types at the doors
# ---------------------------------------------------------------------------

NAN, INF = float("nan"), float("inf")


def _bad_numbers(rng, *, text_ok=False, k=7):
    """Values that are no number: bools, text, NaN / infinity, containers, None."""
    pool = [True, False, np.True_, np.False_, NAN, INF, -INF, np.float64(NAN), None, [1.0], {"x": 1}, 1j]
    pool += ["x", "", "5 ppm", "nan?"] + ([] if text_ok else ["1.5", "2", " 3 "])
    picks = [pool[i] for i in rng.choice(len(pool), size=k, replace=False)]
    return picks


def _bad_flags(rng, k=6):
    pool = ["no", "yes", "false", "False", "", "0", 0, 1, 1.0, 0.0, None, [True], np.float64(1.0), np.int64(0)]
    return [pool[i] for i in rng.choice(len(pool), size=k, replace=False)]


def _bad_counts(rng, lo, k=6, text_ok=False):
    """Wrong counts: below ``lo`` (random negatives), fractions, bools, text, NaN / infinity."""
    pool = [int(rng.integers(-(10**6), lo)), lo - 1, float(rng.uniform(1.1, 9.9)) + 0.5, True, NAN, INF, None]
    pool += ["x", "2.5"] if text_ok else ["3"]
    return [pool[i] for i in rng.choice(len(pool), size=min(k, len(pool)), replace=False)]


#: (door, argument, kind, extra): ``door(name, value)`` calls the entry point with that argument
def _read(path):
    def door(name, v):
        return coverplan.read_points(path, **{name: v})

    return door


def _params(name, v):
    return SolveParams(**{name: v})


def _machine(name, v):
    return Machine(**{name: v})


def _compose(name, v):
    return Transform.compose(**{name: v})


def _toolmap(name, v):
    return ToolMap(bits=(Bit(0.3), Bit(0.5)), **{name: v})


def _bit(name, v):
    return Bit(**({"size": 0.3} | {name: v}))


def _panel(board):
    def door(name, v):
        kw = {"nx": 2, "ny": 2}
        kw[name] = v
        return coverplan.panelise(board, kw.pop("nx"), kw.pop("ny"), **kw)

    return door


def _combine(board):
    def door(name, v):
        return coverplan.combine([board, board], **{name: v})

    return door


def _fiducial_limit(name, v):
    f = np.array([[0, 0, 1, 1], [50, 0, 51, 1], [0, 40, 1, 41.0]])
    return Transform.from_fiducials(f, **{name: v})


def door_cases(csv_path, board):
    return [
        (_read(csv_path), "scale", "number"),
        (_read(csv_path), "fit", "number"),
        (_read(B / "ulx3s-NPTH.drl"), "slot_cusp", "number"),
        (_read(csv_path), "skip_routes", "flag"),
        (_read(csv_path), "merge_files", "flag"),
        (_read(csv_path), "max_points", ("count", 1)),
        (_params, "weight", "number"),
        (_params, "time_limit", "number"),
        (_params, "max_memory_mb", "number"),
        (_params, "seed", ("count", 0)),
        (_params, "optimum_up_to", ("count", 0)),
        (_params, "threads", ("count", 1)),
        (_params, "baseline", "flag"),
        (_params, "check", "flag"),
        (_params, "deterministic", "flag"),
        (_params, "report", "flag"),
        (_machine, "heads", ("count", 1)),
        (_machine, "delta", "number"),
        (_machine, "s_min", "number"),
        (_compose, "rotate", "number"),
        (_compose, "scale_ppm", "text-number"),  # "SX,SY" is its text form
        (_fiducial_limit, "max_residual", "number"),
        (_toolmap, "tolerance", "text-number"),
        (_toolmap, "plating_allowance", "text-number"),
        (_toolmap, "max_hits", ("count", 1, "text")),  # a tool map's cells are text
        (_toolmap, "plated", "flag"),
        (_bit, "size", "text-number"),
        (_bit, "dwell", "text-number"),
        (_bit, "feed", "text-number"),
        (_bit, "max_hits", ("count", 1, "text")),
        (_panel(board), "nx", ("count", 1)),
        (_panel(board), "ny", ("count", 1)),
        (_panel(board), "gap", "text-number"),  # "G" or "GX,GY" is its text form
        (_panel(board), "pitch", "text-number"),
        (_combine(board), "merge_files", "flag"),
    ]


def test_every_door_refuses_its_wrong_types_with_one_line(tmp_path):
    rng = np.random.default_rng(SEED)
    csv_path = tmp_path / "pts.csv"
    write_points_csv(csv_path, np.column_stack([rng.uniform(0, 300, 20), rng.uniform(0, 200, 20)]))
    board = small_board(rng)
    tried = 0
    for door, name, kind in door_cases(csv_path, board):
        if kind == "flag":
            values = _bad_flags(rng)
        elif isinstance(kind, tuple):
            values = _bad_counts(rng, kind[1], text_ok=len(kind) > 2)
        else:
            values = _bad_numbers(rng, text_ok=kind == "text-number")
        for v in values:
            if v is None and name in ("time_limit", "max_memory_mb", "threads", "max_hits", "scale", "fit"):
                continue  # None: not given
            if v is None and name in ("slot_cusp", "max_points", "gap", "pitch", "dwell", "feed", "plated"):
                continue
            msg = one_line_error(lambda door=door, name=name, v=v: door(name, v))
            tried += 1
            assert msg, (name, v)
    assert tried > 150


def test_array_doors_refuse_nan_bools_and_wrong_shapes():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(12):
        n = int(rng.integers(3, 7))
        f = np.column_stack([rng.uniform(0, 100, (n, 2)), rng.uniform(0, 100, (n, 2))])
        bad = f.copy()
        bad[rng.integers(n), rng.integers(4)] = rng.choice([NAN, INF, -INF])
        one_line_error(lambda bad=bad: Transform.from_fiducials(bad))
        one_line_error(lambda f=f: Transform.from_fiducials(f[:, :3]))
        one_line_error(lambda f=f: Transform.from_fiducials(f > 50))  # bools
        one_line_error(lambda f=f: Transform.from_fiducials(f.astype(str)))
        m = rng.uniform(-2, 2, (2, 2))
        m[rng.integers(2), rng.integers(2)] = rng.choice([NAN, INF])
        one_line_error(lambda m=m: Transform(m, (0.0, 0.0)))
        one_line_error(lambda: Transform(np.ones((2, 3)), (0.0, 0.0)))
        one_line_error(lambda: Transform([[True, False], [False, True]], (0.0, 0.0)))
        one_line_error(lambda: Transform.compose(offset=(rng.uniform(), True)))
        one_line_error(lambda: Transform.compose(mirror=rng.choice(["z", "X", ""])))
        xy = rng.uniform(0, 100, (n, 2))
        xy[rng.integers(n), rng.integers(2)] = rng.choice([NAN, INF])
        one_line_error(lambda xy=xy: coverplan.solve(xy, Machine(), SolveParams(search="none")))
        one_line_error(lambda xy=xy: coverplan.solve(xy[:, :1], Machine()))
        board = small_board(rng, n)
        for broken in (
            PointSet(xy=xy, tool=board.tool, tools=board.tools),
            PointSet(xy=board.xy, tool=board.tool[:-1], tools=board.tools),
            PointSet(xy=board.xy, tool=board.tool + 5, tools=board.tools),
            PointSet(xy=board.xy, tool=board.tool, tools=board.tools, dwell=np.full(n, -1.0)),
            PointSet(xy=board.xy, tool=board.tool, tools=board.tools, slots=[[0, n + 3]]),
        ):
            one_line_error(lambda b=broken: coverplan.solve(b, Machine()))
            one_line_error(lambda b=broken: coverplan.panelise(b, 2, 1))
            one_line_error(lambda b=broken, board=board: coverplan.combine([board, b]))
        one_line_error(lambda board=board: coverplan.solve(board, "machine"))
        one_line_error(lambda: ToolMap(bits="0.3,0.4"))
        one_line_error(lambda: ToolMap(bits=(Bit(0.3), [True, "big", NAN][int(rng.integers(3))])))
        one_line_error(lambda board=board: coverplan.solve(board, Machine(), params={"seed": 1}))


# ---------------------------------------------------------------------------
# 2. hit limits
# ---------------------------------------------------------------------------


def _too_many_hits(rng, k=8):
    ints = [MAX_HITS + 1, 2**63, 2**63 - 1, 2**64 + 5, 10**30] + [int(10 ** rng.uniform(9.1, 40)) for _ in range(3)]
    floats = [1e20, float(10 ** rng.uniform(9.1, 300)), 1e300]
    pool = ints + floats
    return [pool[i] for i in rng.choice(len(pool), size=k, replace=False)]


def test_hit_limits_are_bounded_everywhere(tmp_path):
    rng = np.random.default_rng(SEED + 2)
    drl = B / "ulx3s-PTH.drl"
    for v in _too_many_hits(rng):
        assert "10^9" in one_line_error(lambda v=v: ToolMap(max_hits=v))
        assert "10^9" in one_line_error(lambda v=v: Bit(0.3, max_hits=v))
        toml = tmp_path / "map.toml"
        toml.write_text(f"max_hits = {v!r}\n[[bit]]\nsize = 0.4\n")
        assert "10^9" in cli_error(cli("plan", drl, "-o", tmp_path / "p.json", "--tool-map", toml))
        csv = tmp_path / "map.csv"
        csv.write_text(f"size,max_hits\n0.4,{v!r}\n")
        assert "10^9" in cli_error(cli("plan", drl, "-o", tmp_path / "p.json", "--tool-map", csv))
        if isinstance(v, int):
            line = cli_error(cli("plan", drl, "-o", tmp_path / "p.json", "--max-hits", v))
            assert "--max-hits" in line and "10^9" in line
        assert not (tmp_path / "p.json").exists()
    for _ in range(4):  # within the bound: taken
        ok = int(rng.integers(1, MAX_HITS + 1))
        assert ToolMap(max_hits=ok).max_hits == ok and Bit(0.3, max_hits=float(ok)).max_hits == ok
    # a drill file's H word beyond the bound
    text = drl.read_text()
    big = int(10 ** rng.uniform(9.1, 25))
    h = tmp_path / "h.drl"
    h.write_text(re.sub(r"^(T0?1C[\d.]+)", rf"\g<1>H{big}", text, count=1, flags=re.M))
    assert "10^9" in one_line_error(lambda: coverplan.read_points(h))
    r = cli("plan", drl, "-o", tmp_path / "ok.json", "--max-hits", MAX_HITS, "-q")
    assert r.exit_code == 0, r.output


# ---------------------------------------------------------------------------
# 3. registration
# ---------------------------------------------------------------------------


def _random_side(rng, mirror):
    """A random machine transform of a second side (``mirror``) or a first (None): (A, t)."""
    ang = math.radians(rng.uniform(-180, 180))
    s = 1 + rng.uniform(-800, 800) * 1e-6
    rot = s * np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    m = np.diag([-1.0, 1.0] if mirror == "x" else [1.0, -1.0] if mirror == "y" else [1.0, 1.0])
    return rot @ m, rng.uniform(-400, 400, 2)


def _fiducials(rng, n, a, t, scale=100.0):
    d = rng.uniform(-scale, scale, (n, 2))
    while n >= 3 and abs(np.linalg.det(np.cov(d.T))) < (0.05 * scale**2) ** 2:
        d = rng.uniform(-scale, scale, (n, 2))
    return np.column_stack([d, d @ a.T + t])


def test_second_sides_register_with_fiducials_and_wrong_hands_are_refused():
    rng = np.random.default_rng(SEED + 3)
    holes = rng.uniform(-120, 120, (50, 2))
    for trial in range(24):
        mirror = ["x", "y", None][trial % 3]
        a, t = _random_side(rng, mirror)
        for n in (2, 3, 4, 6):
            f = _fiducials(rng, n, a, t)
            fits = ["affine", "similarity"] if n >= 3 else ["affine"]
            for fit in fits:
                tr = Transform.from_fiducials(f, fit=fit, mirror=mirror, max_residual=1e-6)
                assert np.abs(tr.apply(holes) - (holes @ a.T + t)).max() < 1e-6, (mirror, n, fit)
                assert tr.source.get("mirror") == mirror
                if n >= 3:
                    other = {"x": None, "y": None, None: rng.choice(["x", "y"])}[mirror]
                    msg = one_line_error(lambda f=f, fit=fit, o=other: Transform.from_fiducials(f, fit=fit, mirror=o))
                    assert "mirror" in msg
        # an exact three-point fit passes a tolerance of 0 at any magnitude of the coordinates
        big = 10 ** rng.uniform(0, 5)
        f = _fiducials(rng, 3, a, t * big / 100, scale=big)
        Transform.from_fiducials(f, mirror=mirror, max_residual=0)
        # and a real miss is still refused at 0
        f[rng.integers(3), 2] += 10 ** rng.uniform(-3, 0)
        n4 = np.vstack([f, _fiducials(rng, 1, a, t * big / 100, scale=big)])
        one_line_error(lambda n4=n4, m=mirror: Transform.from_fiducials(n4, mirror=m, max_residual=0))


def test_the_cli_registers_a_second_side_with_two_fiducials(tmp_path):
    rng = np.random.default_rng(SEED + 4)
    drl = B / "ulx3s-NPTH.drl"
    ps = coverplan.read_points(drl)
    for trial in range(3):
        mirror = ["x", "y"][trial % 2]
        a, t = _random_side(rng, mirror)
        f = _fiducials(rng, 2 + trial, a, t)
        csv = tmp_path / f"fid{trial}.csv"
        csv.write_text(
            "design_x,design_y,measured_x,measured_y\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in f)
        )
        out = tmp_path / f"plan{trial}.json"
        r = cli("plan", drl, "-o", out, "--fiducials", csv, "--mirror", mirror, "-q")
        assert r.exit_code == 0, r.output
        plan = json.loads(out.read_text())
        want = ps.xy @ a.T + t
        assert_valid_plan(want, plan)
        assert np.allclose(plan["input"]["transform"]["matrix"], a, atol=1e-9)
        r = cli("verify", drl, out)
        assert r.exit_code == 0 and r.output.startswith("ok"), r.output
        if len(f) >= 3:  # the other hand: refused
            line = cli_error(cli("plan", drl, "-o", tmp_path / "no.json", "--fiducials", csv))
            assert "mirror" in line
        assert "--rotate" in cli_error(
            cli("plan", drl, "-o", tmp_path / "no.json", "--fiducials", csv, "--mirror", mirror, "--rotate", 3)
        )
        assert not (tmp_path / "no.json").exists()


# ---------------------------------------------------------------------------
# 4. several files in a panel
# ---------------------------------------------------------------------------


def test_a_panel_of_several_files_records_every_copy(tmp_path):
    rng = np.random.default_rng(SEED + 5)
    for trial in range(4):
        paths, sizes = [], []
        for k in range(int(rng.integers(2, 4))):
            n = int(rng.integers(3, 25))
            p = tmp_path / f"t{trial}f{k}.csv"
            write_points_csv(p, np.column_stack([rng.uniform(0, 60, n), rng.uniform(0, 40, n)]))
            paths.append(p)
            sizes.append(n)
        nx, ny = (int(v) for v in rng.integers(1, 4, 2))
        out = tmp_path / f"t{trial}.json"
        gap = float(rng.uniform(1, 5))
        r = cli("plan", *paths, "-o", out, "--panel", f"{nx}x{ny}", "--gap", gap, "-q", "--no-timings")
        assert r.exit_code == 0, r.output
        plan = json.loads(out.read_text())
        files = plan["input"]["files"]
        board = sum(sizes)
        cover = []
        for k, f in enumerate(files):
            assert f["points"] == sizes[k] and f["stop"] - f["first"] == sizes[k]
            assert len(f["ranges"]) == nx * ny
            for c, (a, b) in enumerate(f["ranges"]):
                assert (a, b) == (c * board + f["first"], c * board + f["stop"])
                cover += list(range(a, b))
        assert sorted(cover) == list(range(plan["n_points"]))
        assert r.exit_code == 0
        r = cli("verify", *paths, out)
        assert r.exit_code == 0 and r.output.startswith("ok"), r.output
        # a plan whose ranges are not those of its files is refused
        bad = json.loads(out.read_text())
        f = bad["input"]["files"][int(rng.integers(len(files)))]
        f["ranges"][int(rng.integers(len(f["ranges"])))][0] += 1
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        assert "ranges" in cli_error(cli("verify", *paths, tmp_path / "bad.json"))


# ---------------------------------------------------------------------------
# 5. bit life on returns to a tool
# ---------------------------------------------------------------------------


def naive_bits(steps, tool, changes):
    """Per head and tool, the hits of each of its bits: a return to the tool goes on with its bit."""
    fresh = {(int(r), int(t)) for r, t in changes}
    out = {}
    for r in range(steps.shape[1]):
        pending = False
        for t in range(steps.shape[0]):
            pending = pending or (r, t) in fresh
            p = steps[t, r]
            if p < 0:
                continue
            bits = out.setdefault((r, int(tool[p])), [])
            if pending or not bits:
                bits.append(0)
                pending = False
            bits[-1] += 1
    return out


def interleaved_plan(rng, t=500, k=2, tools=5):
    steps = np.where(rng.random((t, k)) < 0.08, -1, 0)
    steps[np.all(steps < 0, axis=1), 0] = 0
    busy = steps >= 0
    steps[busy] = np.arange(busy.sum())
    runs = np.repeat(rng.integers(0, tools, t // 5 + 1), 5)[:t]  # tools interleave in runs of 5 steps
    tool = np.zeros(int(busy.sum()), dtype=np.int64)
    tool[steps[busy]] = np.repeat(runs, busy.sum(axis=1))
    return steps, tool


def test_a_bit_goes_on_where_it_left_off():
    rng = np.random.default_rng(SEED + 6)
    for trial in range(30):
        k, tools = int(rng.integers(1, 4)), int(rng.integers(2, 7))
        steps, tool = interleaved_plan(rng, k=k, tools=tools)
        limits = rng.integers(5, 120, tools)
        changes = bit_changes(steps, tool, limits)
        bits = naive_bits(steps, tool, changes)
        for (r, tl), hits in bits.items():
            assert max(hits) <= limits[tl], (trial, r, tl, hits)
            # a bit is changed only when worn: every bit but the last has used at least half its life
            assert all(h >= 0.5 * limits[tl] for h in hits[:-1]), (trial, r, tl, hits)
            total = sum(hits)
            assert len(hits) <= max(1, math.ceil(total / (0.5 * limits[tl]))) + 1
        assert sorted(h for hs in hits_per_bit(steps, tool, changes) for h in hs) == sorted(
            h for hs in bits.values() for h in hs
        )
        # no limit reached: one bit per head and tool, whatever the returns
        none = bit_changes(steps, tool, np.full(tools, 10**6))
        assert none == [] and all(len(h) == 1 for h in naive_bits(steps, tool, none).values())


def _program_hits(text):
    """Hits per T number of a head program, and the T numbers it defines."""
    defined = re.findall(r"^T(\d+)C", text, flags=re.M)
    hits, cur = {}, None
    for line in text.splitlines():
        m = re.match(r"^T(\d+)$", line)
        if m:
            cur = m[1]
        elif line.startswith("X") and cur is not None:
            hits[cur] = hits.get(cur, 0) + 1
    return defined, hits


def test_merged_tools_reuse_their_bits_in_the_head_programs(tmp_path):
    rng = np.random.default_rng(SEED + 7)
    drl = B / "ulx3s-PTH.drl"
    n_tools = len(coverplan.read_points(drl).tools)
    for trial, limit in enumerate([int(rng.integers(40, 400)) for _ in range(2)] + [10**6]):
        out, heads = tmp_path / f"m{trial}.json", tmp_path / f"h{trial}"
        r = cli("plan", drl, "-o", out, "--tools", "merge", "--max-hits", limit, "--excellon-out", heads, "-q")
        assert r.exit_code == 0, r.output
        plan = json.loads(out.read_text())
        assert_valid_plan(coverplan.read_points(drl).xy, plan)
        changes = plan.get("bit_changes") or []
        for h in range(2):
            defined, hits = _program_hits((heads / f"head{h}.drl").read_text())
            assert max(hits.values()) <= limit
            own = sum(1 for c in changes if c["head"] == h)
            assert len(defined) <= n_tools + own, (limit, h, len(defined), own)


# ---------------------------------------------------------------------------
# 6. timings and the compiled centres
# ---------------------------------------------------------------------------


def _centres_reference(xs, busy, delta, s_min):
    """The head centres as the numpy loop computed them step by step (the oracle of the compiled kernel)."""
    n, k = xs.shape
    c = np.empty((n, k))
    lo_b, hi_b = np.where(busy, xs - delta, -np.inf), np.where(busy, xs + delta, np.inf)
    gaps = (np.arange(k)[None, :] - np.arange(k)[:, None]) * s_min
    upper = np.triu(np.ones((k, k), dtype=bool))
    prev = xs[0].astype(np.float64).copy()
    for t in range(n):
        lt, ut = lo_b[t], hi_b[t]
        if k == 1:
            c[t, 0] = min(max(prev[0], lt[0]), ut[0])
            prev = c[t]
            continue
        need = np.maximum.reduce(
            [
                (prev[:, None] - prev[None, :] + gaps) / 2.0,
                lt[:, None] + gaps - prev[None, :],
                prev[:, None] + gaps - ut[None, :],
            ]
        )
        lam = max(0.0, float(np.max(np.where(upper, need, -np.inf))))
        bad = np.where(upper & ~np.eye(k, dtype=bool), lt[:, None] + gaps - ut[None, :], -np.inf)
        if bad.max() > 1e-9:
            return None
        left, right = np.maximum(prev - lam, lt), np.minimum(prev + lam, ut)
        for r in range(1, k):
            left[r] = max(left[r], left[r - 1] + s_min)
        for r in range(k - 2, -1, -1):
            right[r] = min(right[r], right[r + 1] - s_min)
        ct = np.minimum(np.maximum(prev, left), np.maximum(right, left))
        for r in range(1, k):
            ct[r] = max(ct[r], ct[r - 1] + s_min)
        c[t] = prev = ct
    return c


def test_compiled_centres_are_the_step_by_step_ones():
    from coverplan.kinematics.placement import _centres

    rng = np.random.default_rng(SEED + 8)
    refused = 0
    for _ in range(60):
        k, n = int(rng.integers(1, 6)), int(rng.integers(2, 80))
        s_min = float(rng.choice([0.0, 20.0, 96.0]))
        xs = np.sort(rng.uniform(0, 150 * k, (n, k)), axis=1)
        busy = rng.random((n, k)) < 0.7
        want = _centres_reference(xs, busy, 8.0, s_min)
        if want is None:
            one_line_error(lambda xs=xs, busy=busy, s=s_min: _centres(xs, busy, 8.0, s))
            refused += 1
        else:
            assert _centres(xs, busy, 8.0, s_min).tobytes() == want.tobytes()
    assert 0 < refused < 60


def test_reading_the_makespans_and_writing_are_recorded(tmp_path):
    rng = np.random.default_rng(SEED + 9)
    for trial in range(3):
        n = int(rng.integers(20, 80))
        pts = tmp_path / f"p{trial}.csv"
        write_points_csv(pts, np.column_stack([rng.uniform(0, 300, n), rng.uniform(0, 100, n)]))
        extra = [["--steps-csv", tmp_path / f"s{trial}.csv"], ["--html", tmp_path / f"h{trial}.html"], []][trial]
        out = tmp_path / f"p{trial}.json"
        r = cli("plan", pts, "-o", out, "--kinematics", "laser", "--time-limit", 30, *extra)
        assert r.exit_code == 0, r.output
        timings = json.loads(out.read_text())["timings"]
        assert {"read", "makespans", "write"} <= set(timings) and min(timings.values()) >= 0
        assert "writing is outside --time-limit" in r.output
        assert_valid_plan(np.loadtxt(pts, delimiter=",", skiprows=1), json.loads(out.read_text()))
