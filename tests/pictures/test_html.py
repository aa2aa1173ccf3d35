"""The HTML viewer: a self-contained page, checked as text and in headless Chromium."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA

from coverplan import InputError, Machine, Plan
from coverplan.io import read_points
from coverplan.pictures.html import html_text, write_html
from coverplan.plan import Metrics

pytestmark = pytest.mark.slow

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def plan_k2(xy: np.ndarray, order=None, *, metrics=None) -> Plan:
    """K = 2 plan valid by construction: one busy head per step, the idle one 1000 mm beside it."""
    n = len(xy)
    order = np.arange(n) if order is None else np.asarray(order)
    steps = np.full((n, 2), -1, dtype=np.int64)
    pos = np.empty((n, 4))
    even = np.arange(n) % 2 == 0
    p = order
    steps[even, 0] = p[even]
    steps[~even, 1] = p[~even]
    x, y = xy[p, 0], xy[p, 1]
    pos[:, 0] = np.where(even, x, x - 1000.0)
    pos[:, 1] = y
    pos[:, 2] = np.where(even, x + 1000.0, x)
    pos[:, 3] = y
    return Plan(Machine(heads=2), n, steps, pos, metrics=Metrics(**(metrics or {})))


def embedded(page: str) -> dict:
    m = re.search(r'<script type="application/json" id="plan-data">(.*?)</script>', page, re.S)
    assert m, "no embedded plan data"
    return json.loads(m.group(1))


@pytest.fixture
def board():
    return read_points(DATA / "excellon" / "boards" / "ulx3s-PTH.drl")


def test_page_is_self_contained_and_embeds_the_plan(tmp_path, board):
    plan = plan_k2(board.xy, metrics={"single_robot_travel": 1234.5, "gain": 1.5})
    out = tmp_path / "plan.html"
    write_html(out, plan, board, title="A </script><b>&")
    page = out.read_text()
    # no resource is fetched: no external script, style, font or image, nothing over the network
    assert not re.search(r"<(script|img|link|iframe)[^>]*\s(src|href)=", page, re.I)
    assert not re.search(r"url\(|@import|https?://", page)
    assert "default-src 'none'" in page
    assert page.count("</script>") == 2  # the title cannot close the script early
    assert "<title>A &lt;/script&gt;&lt;b&gt;&amp;</title>" in page
    d = embedded(page)
    assert d["title"] == "A </script><b>&"
    assert d["k"] == 2 and d["n"] == len(board) and d["T"] == plan.n_steps
    assert d["steps"] == plan.steps.ravel().tolist()
    np.testing.assert_allclose(d["pos"], plan.positions.ravel(), atol=1e-3)
    np.testing.assert_allclose(np.reshape(d["pts"], (-1, 2)), board.xy, atol=1e-3)
    assert d["metrics"]["gain"] == 1.5 and d["metrics"]["single_robot_travel"] == 1234.5
    # every step has an idle head: every point is a singleton; heads per point
    assert len(d["single"]) == len(board)
    assert d["head"][int(plan.steps[0, 0])] == 0 and d["head"][int(plan.steps[1, 1])] == 1
    assert 'id="step-counter"' in page and "<canvas" in page


def test_page_rejects_mismatched_points(board):
    plan = plan_k2(board.xy)
    with pytest.raises(InputError, match="points"):
        html_text(plan, board.xy[:-1])
    with pytest.raises(InputError, match="pass index per step"):
        html_text(plan, board, passes=[0, 1])


# ---------------------------------------------------------------------------
# headless Chromium
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip("/usr/bin/chromium is absent (install Debian's chromium: apt-get install -y chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail(
            "/usr/bin/chromium is there but the playwright Python package is not: pip install playwright"
            " (the test extra); never run 'playwright install', the Debian chromium is used"
        )
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


def open_page(browser, path: Path):
    """Open the page offline; return it with the list of problems seen (console errors, requests)."""
    page = browser.new_page(viewport={"width": 1100, "height": 750})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))

    def route(r):
        if r.request.url.startswith("file://"):
            r.continue_()
        else:
            problems.append(f"network request: {r.request.url}")
            r.abort()

    page.route("**/*", route)
    page.goto(path.as_uri())
    page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    return page, problems


def canvas_std(page) -> float:
    from PIL import Image

    png = page.locator("#view").screenshot()
    a = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    return float(a.std())


def current_step(page) -> int:
    return int(page.get_attribute("#step-counter", "data-step"))


def wait_step_above(page, t: int, timeout: float) -> int:
    """Poll the step counter until it passes ``t`` (no page-side eval: the page's CSP forbids it)."""
    waited = 0
    while current_step(page) <= t and waited < timeout * 1000:
        page.wait_for_timeout(50)
        waited += 50
    return current_step(page)


def test_chromium_draws_and_plays(tmp_path, browser, board):
    plan = plan_k2(
        board.xy, np.random.default_rng(1).permutation(len(board)), metrics={"single_robot_travel": 999.0, "gain": 1.25}
    )
    out = tmp_path / "plan.html"
    write_html(out, plan, board)
    page, problems = open_page(browser, out)
    try:
        assert canvas_std(page) > 5.0, "the canvas is blank"
        assert page.inner_text("#step-counter") == f"step 1 / {plan.n_steps}"
        assert current_step(page) == 0
        summary = page.inner_text("#summary")
        for word in ("Points", "Heads", "Steps", "Travel", "Single-head travel", "Gain", "1.250"):
            assert word in summary
        page.click("#play")
        assert wait_step_above(page, 3, 10) > 3, "play does not advance the step counter"
        page.click("#play")  # pause
        t = current_step(page)
        page.wait_for_timeout(300)
        assert current_step(page) == t, "pause does not stop the playback"
        assert page.inner_text("#step-counter").startswith(f"step {t + 1} /")
        # scrub to the end, step back, zoom and pan: still no errors and a drawn canvas
        page.eval_on_selector(
            "#scrub", "(e, v) => { e.value = v; e.dispatchEvent(new Event('input')); }", str(plan.n_steps - 1)
        )
        assert current_step(page) == plan.n_steps - 1
        page.click("#back")
        assert current_step(page) == plan.n_steps - 2
        page.mouse.move(400, 350)
        page.mouse.wheel(0, -400)
        page.mouse.down()
        page.mouse.move(450, 380)
        page.mouse.up()
        page.wait_for_timeout(400)
        assert canvas_std(page) > 5.0
        assert problems == []
    finally:
        page.close()


def test_chromium_big_plan_stays_responsive(tmp_path, browser):
    n = 100_000
    rng = np.random.default_rng(5)
    xy = np.column_stack([rng.uniform(0, 400, n), rng.uniform(0, 300, n)])
    plan = plan_k2(xy)
    out = tmp_path / "big.html"
    write_html(out, plan, xy)
    page, problems = open_page(browser, out)
    try:
        assert page.inner_text("#step-counter") == "step 1 / 100,000"
        assert canvas_std(page) > 5.0
        page.click("#play")
        assert wait_step_above(page, 1000, 15) > 1000, "play does not advance the step counter"
        # frames keep coming while playing: measure the mean frame interval
        dt = page.evaluate("""() => new Promise(res => {
            let n = 0, t0 = null;
            function f(t) { if (t0 === null) t0 = t; if (++n === 30) res((t - t0) / 29); else requestAnimationFrame(f); }
            requestAnimationFrame(f);
        })""")
        assert dt < 200, f"mean frame interval {dt:.0f} ms while playing a 10^5-step plan"
        assert problems == []
    finally:
        page.close()


def test_chromium_shows_the_time_strip(tmp_path, browser, board):
    from PIL import Image

    from coverplan.kinematics import preset, time_plan

    plan = plan_k2(board.xy, np.random.default_rng(2).permutation(len(board)))
    report = time_plan(plan, preset("laser"), policy="overlapped", geometry="paper")
    out = tmp_path / "timed.html"
    write_html(out, plan, board, report=report)
    assert embedded(out.read_text())["times"]["makespan"] == pytest.approx(report.makespan, rel=1e-6)
    page, problems = open_page(browser, out)
    try:
        png = page.locator("#gantt").screenshot()
        a = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
        assert a.std() > 5.0, "the Gantt strip is blank"
        assert "makespan" in page.inner_text("#time-info")
        page.click("#fwd")
        assert current_step(page) == 1
        assert problems == []
    finally:
        page.close()


def test_the_page_shows_the_job_report_table(tmp_path, browser):
    import coverplan
    from coverplan.drill.toolmap import ToolMap, parse_drills
    from coverplan.io import PointSet

    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 200, (60, 2))
    tools = [{"index": 0, "name": "T01", "diameter": 0.31, "plated": False}]
    tools.append({"index": 1, "name": "T02", "diameter": 0.79, "plated": False})
    ps = PointSet(xy=xy, tool=(np.arange(60) % 2).astype(np.int64), tools=tools)
    tm = ToolMap(parse_drills("0.3,0.8"), max_hits=10)
    p = coverplan.solve(ps, coverplan.Machine(2), drills=tm, report=True).plan
    assert p.report is not None and p.report.totals["bit_changes"] == len(p.bit_changes) > 0
    text = html_text(p, ps, job=p.report)
    data = json.loads(text.split('id="plan-data">', 1)[1].split("</script>", 1)[0])
    assert data["job"]["columns"][:3] == ["pass", "bit", "size_mm"]
    assert [r[0] for r in data["job"]["rows"]] == ["0", "1", "total"]
    assert 'id="job-report"' in text
    out = tmp_path / "job.html"
    out.write_text(text)
    page, problems = open_page(browser, out)
    try:
        assert page.locator("#job-report tr").count() == 4  # header, two passes, totals
        assert page.inner_text("#job-report").splitlines()[0].startswith("pass")
        assert problems == []
    finally:
        page.close()


# ---------------------------------------------------------------------------
# a job of several files: its title, and the whole job in view at first paint
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_file_job():
    """The ULX3S's PTH and NPTH files planned as one job on the two-head machine."""
    import coverplan

    boards = DATA / "excellon" / "boards"
    paths = [boards / "ulx3s-PTH.drl", boards / "ulx3s-NPTH.drl"]
    if not all(p.exists() for p in paths):
        pytest.skip(f"{boards} is missing (the tests read ../shared/data beside the checkout)")
    ps = read_points(paths)
    return coverplan.solve(ps, Machine(heads=2)).plan, ps  # the paper's machine: s_min 96 mm, wider than the board


def test_the_title_of_a_job_of_several_files_names_them_all(two_file_job):
    plan, ps = two_file_job
    page = html_text(plan, ps)
    d = embedded(page)
    names = "ulx3s-PTH.drl + ulx3s-NPTH.drl"
    assert d["title"] == f"{names}: {plan.n_points} points, K = 2, {plan.n_steps} steps"
    assert d["source"] == names
    assert f"<title>{names}: " in page
    # one file: its own name, as before
    one = read_points(DATA / "excellon" / "boards" / "ulx3s-NPTH.drl")
    assert embedded(html_text(plan_k2(one.xy), one))["title"].startswith("ulx3s-NPTH.drl: ")


def drawn_box(png: bytes) -> tuple[int, int, int, int, int, int]:
    """(left, top, right, bottom) of the pixels that are not white, and the picture's width and height."""
    from PIL import Image

    a = np.asarray(Image.open(io.BytesIO(png)).convert("L"))
    ys, xs = np.nonzero(a < 245)
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max()), a.shape[1], a.shape[0]


def test_chromium_opens_a_two_file_job_fitted_to_the_whole_job(tmp_path, browser, two_file_job):
    plan, ps = two_file_job
    out = tmp_path / "job.html"
    write_html(out, plan, ps)
    # the heads' centres leave the holes' extent (an idle head is parked beside the busy one): the whole
    # job is the holes and every footprint of every step
    pos = plan.positions.reshape(-1, 2)
    assert pos[:, 0].min() < ps.xy[:, 0].min() - 1 or pos[:, 0].max() > ps.xy[:, 0].max() + 1
    for size in ({"width": 1100, "height": 750}, {"width": 700, "height": 900}):
        page, problems = open_page(browser, out)
        try:
            page.set_viewport_size(size)
            page.wait_for_timeout(300)
            assert "ulx3s-PTH.drl + ulx3s-NPTH.drl" in page.title()
            assert "ulx3s-PTH.drl + ulx3s-NPTH.drl" in page.inner_text("#title")
            first = page.locator("#view").screenshot()
            x0, y0, x1, y1, w, h = drawn_box(first)
            # all of it inside the canvas, none of it cut at an edge, and filling it in one direction
            assert x0 > 5 and y0 > 5 and x1 < w - 6 and y1 < h - 6, (x0, y0, x1, y1, w, h)
            assert max((x1 - x0) / w, (y1 - y0) / h) > 0.8, (x0, y0, x1, y1, w, h)
            page.click("#fit")
            page.wait_for_timeout(200)
            assert drawn_box(page.locator("#view").screenshot()) == (x0, y0, x1, y1, w, h)
            assert problems == []
        finally:
            page.close()
