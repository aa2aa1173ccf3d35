"""Tests of coverplan.io.read.csvfile, the CSV reader (through read_points, which hands it the text)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA
from reading import expect_error, write

from coverplan.exceptions import InputError
from coverplan.io import PointSet, read_points, write_points_csv

# ---------------------------------------------------------------- CSV happy


def test_csv_with_header(tmp_path):
    p = write(tmp_path, "a.csv", "x,y\n1,2\n3.5,-4e1\n")
    ps = read_points(p)
    assert isinstance(ps, PointSet)
    assert ps.fmt == "csv"
    assert ps.xy.dtype == np.float64 and ps.xy.shape == (2, 2)
    np.testing.assert_array_equal(ps.xy, [[1, 2], [3.5, -40]])
    assert ps.tool.dtype == np.int64 and (ps.tool == 0).all()
    assert ps.tools[0]["index"] == 0
    assert ps.dwell is None
    assert ps.source == str(p)


def test_csv_without_header(tmp_path):
    p = write(tmp_path, "a.txt", "1,2\n3,4\n\n5,6\n")
    np.testing.assert_array_equal(read_points(p).xy, [[1, 2], [3, 4], [5, 6]])


def test_csv_extra_columns_chosen_by_name(tmp_path):
    p = write(tmp_path, "a.csv", "id,y_mm,x_mm,diameter,dwell\n1,2,3,0.3,0.5\n2,20,30,0.3,0.25\n")
    ps = read_points(p)
    np.testing.assert_array_equal(ps.xy, [[3, 2], [30, 20]])
    np.testing.assert_array_equal(ps.dwell, [0.5, 0.25])


def test_csv_extra_columns_unnamed_take_first_two(tmp_path):
    p = write(tmp_path, "a.csv", "1,2,abc\n3,4,\n")
    np.testing.assert_array_equal(read_points(p).xy, [[1, 2], [3, 4]])


@pytest.mark.parametrize("text", ["x;y\n1;2\n3;4\n", "1 2\n3   4\n", "x\ty\n1\t2\n3\t4\n", "x, y\n1, 2\n3, 4\n"])
def test_csv_other_delimiters(tmp_path, text):
    np.testing.assert_array_equal(read_points(write(tmp_path, "d.csv", text)).xy, [[1, 2], [3, 4]])


def test_derived_excellon_csv():
    p = DATA / "excellon" / "csv" / "limesdr-pcie_1v3-RoundHoles.TXT.csv"
    if not p.exists():
        pytest.skip("no data")
    ps = read_points(p)
    assert len(ps) == 1839


def test_csv_roundtrip_repr_exact(tmp_path):
    rng = np.random.default_rng(1)
    xy = rng.normal(size=(1000, 2)) * 1e3
    xy[0] = [0.1 + 0.2, 1 / 3]
    p = tmp_path / "pts.csv"
    write_points_csv(p, xy)
    text = p.read_text()
    assert text.startswith("x,y\n")
    assert text.splitlines()[1] == f"{float(xy[0, 0])!r},{float(xy[0, 1])!r}"
    np.testing.assert_array_equal(read_points(p).xy, xy)


def test_csv_large_is_parsed_in_one_call(tmp_path, monkeypatch):
    # a good file's rows go to numpy.loadtxt at once; the scan line by line, which only names a bad line, never
    # runs. No work per row beyond that: 2 * 10^5 rows take 0.2 s of CPU (counted for this process alone,
    # whatever else the machine runs); benchmarks/bench_speed.py times the reading on the wall clock
    import time

    from coverplan.io.read import csvfile

    rng = np.random.default_rng(2)
    xy = rng.uniform(0, 500, size=(200_000, 2))
    p = tmp_path / "big.csv"
    write_points_csv(p, xy)
    calls, loadtxt = [], np.loadtxt

    def counted(rows, *args, **kwargs):
        calls.append(len(rows))
        return loadtxt(rows, *args, **kwargs)

    def scan(*args):
        raise AssertionError("a good file was scanned line by line")

    monkeypatch.setattr(csvfile.np, "loadtxt", counted)
    monkeypatch.setattr(csvfile, "_csv_scan", scan)
    t = time.process_time()
    ps = read_points(p)
    cpu = time.process_time() - t
    np.testing.assert_array_equal(ps.xy, xy)
    assert calls == [200_000]  # the rows after the header, in one call
    assert cpu < 2.0, cpu


# ---------------------------------------------------------------- CSV errors


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("", ["empty"]),
        ("\n\n  \n", ["empty"]),
        ("x,y\n", ["no points"]),
        ("x,y\n1,2\n3,abc\n", [":3:", "'abc' is not a number"]),
        ("1,abc\n", [":1:", "'abc' is not a number"]),
        ("x,y\n1,2\nnan,3\n", [":3:", "'nan'", "finite"]),
        ("1,2\n3,inf\n", [":2:", "'inf'", "finite"]),
        ("1,2\n3,-Infinity\n", [":2:", "finite"]),
        ("1\n2\n", [":1:", "one column"]),
        ("x,y\n1,2\n3\n", [":3:", "one column"]),
        ("x\n1\n2\n", [":1:", "one column"]),
        ("1,2\n1e10,3\n", [":2:", "1e10", "beyond"]),
        ("x,y\n1,2\n3,,\n", [":3:", "empty field"]),
    ],
)
def test_csv_bad_input(tmp_path, text, fragments):
    expect_error(write(tmp_path, "bad.csv", text), *fragments)


def test_csv_binary_garbage(tmp_path):
    expect_error(write(tmp_path, "bin.csv", bytes(range(256)) * 4), "binary")


def test_csv_undecodable(tmp_path):
    expect_error(write(tmp_path, "u.csv", b"1,2\n\xff\xfe,3\n"), ":2:", "UTF-8")


def test_quoted_numbers_are_numbers(tmp_path):
    f = tmp_path / "q.csv"
    f.write_text('x,y\n"1","2"\n"3.5",4\n5,6\n')
    np.testing.assert_allclose(read_points(f).xy, [[1, 2], [3.5, 4], [5, 6]])


def test_cr_only_line_ends_over_64_kb(tmp_path):
    f = tmp_path / "cr.csv"
    f.write_bytes(("x,y\r" + "".join(f"{i * 0.37:.3f},{(i * 7) % 300:.3f}\r" for i in range(8000))).encode())
    assert f.stat().st_size > 65536
    ps = read_points(f)
    assert len(ps) == 8000 and ps.xy[1, 0] == pytest.approx(0.37)


def test_negative_dwell_names_its_line(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("x,y,dwell\n1,2,0.1\n\n3,4,-5\n200,6,0.1\n")
    with pytest.raises(InputError, match=r"d\.csv:4: dwell -5 s is negative"):
        read_points(f)
