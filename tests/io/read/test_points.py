"""Tests of coverplan.io.read.points: read_points (detection, limits, scale/fit), the TSPLIB reader, atomic writes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA as SHARED_DATA
from conftest import ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reading import expect_error, write

from coverplan.exceptions import InputError
from coverplan.io import atomic_write, read_points, write_points_csv
from coverplan.machine import MAX_COORD

DATA = SHARED_DATA
TSPLIB = DATA / "tsplib"
VLSI = DATA / "vlsi"
needs_data = pytest.mark.skipif(not TSPLIB.is_dir(), reason="shared data not present")


def test_unreadable_paths(tmp_path):
    expect_error(tmp_path / "missing.csv", "no such file")
    d = tmp_path / "dir.csv"
    d.mkdir()
    expect_error(d, "directory")
    f = write(tmp_path, "file", "1,2\n")
    expect_error(f / "below.csv", "below.csv")


def test_permission_denied(tmp_path, monkeypatch):
    p = write(tmp_path, "p.csv", "1,2\n")
    import builtins

    real_open = builtins.open

    def fake_open(file, *a, **k):
        if str(file) == str(p):
            raise PermissionError(13, "Permission denied", str(p))
        return real_open(file, *a, **k)

    monkeypatch.setattr(builtins, "open", fake_open)
    expect_error(p, "permission denied")


def test_bad_options(tmp_path):
    p = write(tmp_path, "a.csv", "1,2\n")
    with pytest.raises(InputError, match="not both"):
        read_points(p, scale=2, fit=10)
    with pytest.raises(InputError):
        read_points(p, scale=0)
    with pytest.raises(InputError):
        read_points(p, fit=float("nan"))
    with pytest.raises(InputError):
        read_points(p, fmt="json")
    with pytest.raises(InputError, match="Excellon"):
        read_points(p, units="mm")


# ---------------------------------------------------------------- scale / fit


def test_scale_and_fit(tmp_path):
    p = write(tmp_path, "a.csv", "10,20\n30,60\n20,40\n")
    np.testing.assert_allclose(read_points(p, scale=0.5).xy, [[5, 10], [15, 30], [10, 20]])
    ps = read_points(p, fit=100)
    np.testing.assert_allclose(ps.xy.min(axis=0), [0, 0])
    ext = ps.xy.max(axis=0) - ps.xy.min(axis=0)
    assert max(ext) == pytest.approx(100)
    np.testing.assert_allclose(ps.xy, [[0, 0], [50, 100], [25, 50]])


def test_fit_single_point(tmp_path):
    ps = read_points(write(tmp_path, "a.csv", "10,20\n"), fit=100)
    np.testing.assert_array_equal(ps.xy, [[0, 0]])


def test_scale_overflow(tmp_path):
    expect_error(write(tmp_path, "a.csv", "1e8,1\n"), "exceed", scale=100)


# ---------------------------------------------------------------- TSPLIB


@needs_data
@pytest.mark.parametrize(
    "name, n", [("pcb3038", 3038), ("pcb442", 442), ("pla7397", 7397), ("rl11849", 11849), ("d1291", 1291)]
)
def test_tsplib_real(name, n):
    ps = read_points(TSPLIB / f"{name}.tsp")
    assert ps.fmt == "tsplib"
    assert len(ps) == n
    assert ps.meta["dimension"] == n
    assert np.isfinite(ps.xy).all()


@needs_data
def test_tsplib_pcb3038_values_and_fit():
    ps = read_points(TSPLIB / "pcb3038.tsp")
    np.testing.assert_array_equal(ps.xy[0], [2830.0, 40.0])
    np.testing.assert_array_equal(ps.xy[-1], [38.0, 3941.0])
    f = read_points(TSPLIB / "pcb3038.tsp", fit=450)
    assert f.xy.min() == 0.0
    assert (f.xy.max(axis=0) - f.xy.min(axis=0)).max() == pytest.approx(450)


@needs_data
def test_vlsi_real():
    ps = read_points(VLSI / "xqf131.tsp")
    assert len(ps) == 131


def test_tsplib_packaged_copy():
    p = ROOT / "src" / "coverplan" / "data" / "pcb3038.tsp"
    if p.exists():
        assert len(read_points(p)) == 3038


def test_tsplib_gzip(tmp_path):
    import gzip

    text = "NAME : t\nTYPE : TSP\nDIMENSION : 2\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 3 4\nEOF\n"
    p = tmp_path / "t.tsp.gz"
    p.write_bytes(gzip.compress(text.encode()))
    np.testing.assert_array_equal(read_points(p).xy, [[0, 0], [3, 4]])


HDR = "NAME : t\nTYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : {ewt}\n"


@pytest.mark.parametrize("ewt", ["EUC_2D", "CEIL_2D", "ATT", "GEO", "MAX_2D", "MAN_2D"])
def test_tsplib_types_ok(tmp_path, ewt):
    p = write(tmp_path, "t.tsp", HDR.format(n=2, ewt=ewt) + "NODE_COORD_SECTION\n1 1 2\n2 3 4\nEOF\n")
    assert len(read_points(p)) == 2


def test_tsplib_no_colon_and_no_eof(tmp_path):
    p = write(
        tmp_path,
        "t.tsp",
        "NAME: t\nTYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 1 2\n2 3 4\n",
    )
    assert len(read_points(p)) == 2


@pytest.mark.parametrize(
    "text, fragments",
    [
        (
            HDR.format(n=3, ewt="EUC_2D") + "NODE_COORD_SECTION\n1 0 0\n2 1 1\nEOF\n",
            [":3:", "DIMENSION is 3", "2 nodes"],
        ),
        (
            HDR.format(n=3, ewt="EXPLICIT")
            + "EDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n0 1 2\n1 0 1\n2 1 0\nEOF\n",
            [":4:", "wrong TSPLIB header", "EXPLICIT"],
        ),
        (
            "NAME : t\nTYPE : ATSP\nDIMENSION : 1\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n",
            [":2:", "wrong TSPLIB header", "ATSP"],
        ),
        (
            "NAME : t\nTYPE : TSP\nDIMENSION : 1\nNODE_COORD_SECTION\n1 0 0\n",
            ["wrong TSPLIB header", "EDGE_WEIGHT_TYPE"],
        ),
        (
            "NAME : t\nTYPE : TSP\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n",
            ["wrong TSPLIB header", "DIMENSION"],
        ),
        (HDR.format(n="two", ewt="EUC_2D") + "NODE_COORD_SECTION\n1 0 0\n", [":3:", "DIMENSION"]),
        (HDR.format(n=2, ewt="EUC_2D"), ["no NODE_COORD_SECTION"]),
        (HDR.format(n=2, ewt="EUC_2D") + "NODE_COORD_SECTION\n1 0 0\n2 1 x\nEOF\n", [":7:", "'x' is not a number"]),
        (HDR.format(n=2, ewt="EUC_2D") + "NODE_COORD_SECTION\n1 0 0\n2 1\nEOF\n", [":7:", "id x y"]),
        (HDR.format(n=2, ewt="EUC_2D") + "NODE_COORD_SECTION\n1 0 0\n2 1 nan\nEOF\n", [":7:", "finite"]),
        (HDR.format(n=1, ewt="EUC_2D") + "NODE_COORD_SECTION\nEOF\n", ["empty"]),
        ("NAME : t\nFOO : bar\n", [":2:", "wrong TSPLIB header"]),
    ],
)
def test_tsplib_bad(tmp_path, text, fragments):
    expect_error(write(tmp_path, "bad.tsp", text), *fragments)


def test_tsplib_detected_by_content(tmp_path):
    text = HDR.format(n=2, ewt="EUC_2D") + "NODE_COORD_SECTION\n1 1 2\n2 3 4\nEOF\n"
    ps = read_points(write(tmp_path, "noext", text))
    assert ps.fmt == "tsplib"


# ---------------------------------------------------------------- atomic_write


def _leftovers(d):
    return [p.name for p in Path(d).iterdir() if p.name.endswith(".tmp")]


def test_atomic_write_basic(tmp_path):
    p = tmp_path / "out.json"
    atomic_write(p, "hello")
    assert p.read_text() == "hello"
    atomic_write(p, b"bytes")
    assert p.read_bytes() == b"bytes"
    assert _leftovers(tmp_path) == []


def test_atomic_write_no_force(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    with pytest.raises(InputError, match="exists"):
        atomic_write(p, "new", force=False)
    assert p.read_text() == "old"
    atomic_write(tmp_path / "fresh", "x", force=False)
    assert (tmp_path / "fresh").read_text() == "x"


def test_atomic_write_parent_is_file(tmp_path):
    f = tmp_path / "regular"
    f.write_text("keep")
    with pytest.raises(InputError) as ei:
        atomic_write(f / "out.json", "x")
    assert "out.json" in str(ei.value) and "not a directory" in str(ei.value)
    assert f.read_text() == "keep"


def test_atomic_write_missing_dir(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        atomic_write(tmp_path / "nope" / "out.json", "x")


def test_atomic_write_target_is_dir(tmp_path):
    with pytest.raises(InputError, match="directory"):
        atomic_write(tmp_path, "x")


def test_atomic_write_failure_keeps_old_file(tmp_path, monkeypatch):
    p = tmp_path / "plan.json"
    p.write_text("old content")

    def boom(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(InputError, match="(?i)permission denied"):
        atomic_write(p, "new content")
    assert p.read_text() == "old content"
    assert _leftovers(tmp_path) == []


def test_atomic_write_failure_during_write(tmp_path, monkeypatch):
    p = tmp_path / "plan.json"
    p.write_text("old content")

    def boom(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(InputError, match="No space left"):
        atomic_write(p, "new content")
    assert p.read_text() == "old content"
    assert _leftovers(tmp_path) == []


def test_write_points_csv_bad_shape(tmp_path):
    with pytest.raises(ValueError):
        write_points_csv(tmp_path / "a.csv", np.zeros((3, 3)))


# ---------------------------------------------------------------- fuzz

SEED_TEXTS = [
    "x,y\n1,2\n3,4\n",
    "1.5;2.5\n-3;4e2\n",
    "x_mm,y_mm,diameter_mm,plated\n3.8,18.05,0.2,1\n3.8,18.575,0.2,\n",
    "1 2\n3 4\n",
]


@st.composite
def mutated(draw):
    base = draw(st.sampled_from(SEED_TEXTS))
    chars = list(base)
    for _ in range(draw(st.integers(0, 6))):
        op = draw(st.sampled_from(["ins", "del", "rep"]))
        pos = draw(st.integers(0, len(chars)))
        ch = draw(st.sampled_from(list('0123456789.,;-+eE \t\nxyabnaif#"\x00\xff') + ["nan", "inf", "1e400", "\r\n"]))
        if op == "ins" or not chars:
            chars.insert(pos, ch)
        elif op == "del":
            del chars[min(pos, len(chars) - 1)]
        else:
            chars[min(pos, len(chars) - 1)] = ch
    return "".join(chars)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=mutated())
def test_fuzz_csv_pointset_or_inputerror(tmp_path, text):
    p = tmp_path / "fuzz.csv"
    p.write_bytes(text.encode("utf-8", "surrogatepass"))
    try:
        ps = read_points(p)
    except InputError as e:
        assert "\n" not in str(e)
        return
    assert ps.xy.ndim == 2 and ps.xy.shape[1] == 2 and len(ps) >= 1
    assert np.isfinite(ps.xy).all() and (np.abs(ps.xy) <= MAX_COORD).all()
    assert ps.tool.shape == (len(ps),)


# ---------------------------------------------------------------- limits: refuse before the memory is spent


def test_dev_zero_is_refused_at_once():
    msg = expect_error("/dev/zero", "binary data")
    assert len(msg) < 200


def test_gzip_bomb_stops_at_the_point_cap(tmp_path):
    import gzip

    p = tmp_path / "bomb.csv.gz"
    with gzip.open(p, "wb") as f:
        f.write(b"x,y\n")
        for _ in range(64):
            f.write(b"0,0\n" * 2**16)  # 4 M points, 16 MB of text
    msg = expect_error(p, "more than 1000 points", max_points=1000)
    assert "stopped at line" in msg


def test_gzip_of_comments_stops_at_the_byte_cap(tmp_path):
    import gzip

    from coverplan.io import ReadLimits

    p = tmp_path / "comments.gz"
    with gzip.open(p, "wb") as f:
        f.write(b"x,y\n1,2\n")
        for _ in range(64):
            f.write((b"#" * 1000 + b"\n") * 1024)
    expect_error(p, "more than the 1.00 MB", limits=ReadLimits(10, 2**20, 4096, "a test limit"))


def test_long_line_is_refused_with_a_short_excerpt(tmp_path):
    p = write(tmp_path, "long.csv", "x,y\n" + "1" * 10**7 + ",2\n")
    msg = expect_error(p, ":2:", "longer than")
    assert len(msg) < 300 and "…" in msg
    p = write(tmp_path, "wide.csv", "x,y\n" + "1" * 5000 + ",2\n")  # a field of 5000 digits: infinite
    msg = expect_error(p, ":2:", "finite")
    assert len(msg) < 300
    p = write(tmp_path, "word.csv", "x,y\n" + "a" * 5000 + ",2\n")
    assert len(expect_error(p, ":2:")) < 300


def test_sparse_file_is_refused_from_its_size(tmp_path, monkeypatch):
    # 3 GB of holes: refused from the size the file system gives, unread (its first two bytes tell gzip apart)
    import builtins

    p = tmp_path / "sparse.csv"
    with open(p, "wb") as f:
        f.truncate(3 * 2**30)
    real_open, read = builtins.open, []

    class Counted:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return self.fh.__exit__(*exc)

        def __getattr__(self, name):
            method = getattr(self.fh, name)
            if name not in ("read", "read1", "readline", "readlines", "readinto", "readinto1"):
                return method

            def counted(*args):
                got = method(*args)
                read.append(len(got) if isinstance(got, (bytes, str, list)) else int(got or 0))
                return got

            return counted

    def counting_open(file, *args, **kwargs):
        fh = real_open(file, *args, **kwargs)
        return Counted(fh) if isinstance(file, (str, os.PathLike)) and Path(file) == p else fh

    monkeypatch.setattr(builtins, "open", counting_open)
    expect_error(p, "GB is more than", max_points=10**6)
    assert 0 < len(read) and sum(read) <= 2, read


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs a FIFO")
def test_endless_fifo_stops_at_the_cap(tmp_path):
    import subprocess
    import sys

    fifo = tmp_path / "points.fifo"
    os.mkfifo(fifo)
    w = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"f = open({str(fifo)!r}, 'w')\n"
            "try:\n    while True: f.write('1,2\\n' * 4096)\nexcept (BrokenPipeError, OSError): pass\n",
        ],
        stderr=subprocess.DEVNULL,
    )
    try:
        expect_error(fifo, "more than 5000 points", max_points=5000, fmt="csv")
    finally:
        w.kill()
        w.wait()


def test_tsplib_node_lines_have_three_fields(tmp_path):
    head = "NAME: t\nTYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n"
    p = write(tmp_path, "four.tsp", head + "1 0 0 5\n2 1 1 5\nEOF\n")
    expect_error(p, ":6:", "'id x y'", "4 field")
    p = write(tmp_path, "mixed.tsp", head + "1 0 0\n2 1 1 7\nEOF\n")
    expect_error(p, ":7:", "4 field")
    p = write(tmp_path, "two.tsp", head + "1 0 0\n2 1\nEOF\n")
    expect_error(p, ":7:", "2 field")


def test_tsplib_dimension_beyond_the_cap(tmp_path):
    p = write(
        tmp_path,
        "big.tsp",
        "NAME: t\nTYPE: TSP\nDIMENSION: 100000000\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n1 0 0\nEOF\n",
    )
    expect_error(p, "DIMENSION 100000000 is more than 1000 points", max_points=1000)


def test_read_limits_follow_the_memory_model():
    from coverplan.io import read_limits
    from coverplan.resources import estimate_memory_mb

    lim = read_limits(1000, 2)
    assert estimate_memory_mb(lim.max_points, 2) <= 1000 < estimate_memory_mb(lim.max_points + 2, 2)
    assert "--max-memory 1000 MB" in lim.why and f"{lim.max_points} points" in lim.why
    assert lim.max_bytes <= 1000 * 2**20 / 4
    none = read_limits(50, 2)
    assert none.max_points == 0 and "allows no points" in none.why
    assert read_limits(None).max_points > 0


def test_max_memory_refuses_while_reading(tmp_path):
    from coverplan.io import read_limits

    p = tmp_path / "pts.csv"
    p.write_text("x,y\n" + "1,2\n" * 300_000)
    lim = read_limits(300, 2)  # about 70 000 points
    msg = expect_error(p, "more than", "--max-memory 300 MB allows about", limits=lim)
    assert "stopped at line" in msg


def test_exactly_max_points_is_read(tmp_path):
    p = write(tmp_path, "pts.csv", "X,Y\n" + "1,2\n" * 100)
    assert len(read_points(p, max_points=100)) == 100
    expect_error(p, "more than 99", max_points=99)
