"""The HTML player on a 10^5-hole panel: frames per second in headless Chromium.

    python benchmarks/bench_player.py [--board PATH] [--panel 13x12] [--heads 2] [--time-limit 60]
                                      [--seconds 4] [--width 1280 --height 800] [--keep FILE | --page FILE]

Plans a real drill file stepped into a panel (default: the ULX3S's 662 holes, 13 x 12 copies with 5 mm
gaps: 103 272 holes) with ``coverplan.solve``, writes its player page (``--html``: the plan's passes and
the job report in the page, as ``coverplan plan --html --report`` writes it) and opens it in Debian's
``/usr/bin/chromium`` (headless, software rendering) through playwright.  Then, for each scenario, it
counts the page's animation frames over ``--seconds``:

* ``open``: from the page's request to its first drawn frame (``body[data-ready]``), in seconds;
* ``idle``: the page shown, nothing moving;
* ``play``: playing at its default speed (T / 20 steps a second, at most 10^5);
* ``play fast``: playing at the top speed (10^5 steps a second), measured from the start to the end of
  the plan (about half a second for the default panel);
* ``zoom``: wheel events at the mouse, one every 30 ms (the layers stretched, redrawn once it settles);
* ``pan``: a drag across the view, one move every 30 ms;
* ``scrub``: the step slider moved to a random step every 30 ms (the drawn holes rebuilt when going back).

For each: frames per second (frames / seconds), the median and the 95th-percentile frame interval and
the longest one, in milliseconds.  A frame is one ``requestAnimationFrame`` callback: Chromium runs
them at the display rate (60 Hz) while the page's work keeps up, fewer when a frame's drawing takes
longer.  ``--keep FILE`` keeps the page; ``--page FILE`` measures a page written before (no planning).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BOARD = REPO.parent / "shared" / "data" / "excellon" / "boards" / "ulx3s-PTH.drl"
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"]

#: counts animation frames in the page from now on (playwright's evaluate is not subject to the page's CSP)
_START = """() => { window.__frames = []; window.__count = true;
  const f = (t) => { if (!window.__count) return; window.__frames.push(t); requestAnimationFrame(f); };
  requestAnimationFrame(f); }"""
_STOP = "() => { window.__count = false; return window.__frames; }"


def plan_panel(board: Path, panel: str, heads: int, time_limit: float, html: Path) -> dict:
    import coverplan

    nx, ny = (int(v) for v in panel.lower().split("x"))
    ps = coverplan.panelise(coverplan.read_points(board), nx, ny, gap=(5.0, 5.0))
    t0 = time.perf_counter()
    plan = coverplan.solve(ps, coverplan.Machine(heads=heads), time_limit=time_limit, report=True).plan
    seconds = time.perf_counter() - t0
    coverplan.write_outputs(plan, ps, html=html)
    return {"holes": len(ps), "steps": plan.n_steps, "plan_s": seconds, "mb": html.stat().st_size / 1e6}


def frame_stats(stamps: list[float], seconds: float) -> tuple[float, float, float, float]:
    import numpy as np

    t = np.asarray(stamps, dtype=float)
    if t.size < 2:
        return 0.0, float("nan"), float("nan"), float("nan")
    dt = np.diff(t)
    return t.size / seconds, float(np.median(dt)), float(np.percentile(dt, 95)), float(dt.max())


def measure(page, name: str, seconds: float, action=None) -> tuple:
    page.evaluate(_START)
    t0 = time.perf_counter()
    i = 0
    while time.perf_counter() - t0 < seconds:
        if action is not None:
            action(i)
        i += 1
        page.wait_for_timeout(30)
    stamps = page.evaluate(_STOP)
    return (name, *frame_stats(stamps, time.perf_counter() - t0))


def run_scenarios(html: Path, seconds: float, width: int, height: int) -> tuple[float, list[tuple]]:
    import random

    from playwright.sync_api import sync_playwright

    rows = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page(viewport={"width": width, "height": height})
        t0 = time.perf_counter()
        page.goto(html.as_uri())
        page.wait_for_selector("body[data-ready='1']", timeout=120_000)
        open_s = time.perf_counter() - t0
        steps = int(page.get_attribute("#scrub", "max")) + 1
        cx, cy = (width - 300) // 2, height // 2
        rows.append(measure(page, "idle", seconds))
        page.click("#play")
        rows.append(measure(page, "play", seconds))
        page.click("#play")
        page.eval_on_selector("#scrub", "e => { e.value = 0; e.dispatchEvent(new Event('input')); }")
        page.eval_on_selector("#speed", "e => { e.value = e.max; e.dispatchEvent(new Event('input')); }")
        page.click("#play")
        rows.append(measure(page, "play fast", min(seconds, steps / 1e5)))
        if page.inner_text("#play") == "Pause":
            page.click("#play")
        page.mouse.move(cx, cy)
        rows.append(measure(page, "zoom", seconds, lambda i: page.mouse.wheel(0, -120 if (i // 20) % 2 == 0 else 120)))
        page.click("#fit")
        page.mouse.move(cx, cy)
        page.mouse.down()
        rows.append(measure(page, "pan", seconds, lambda i: page.mouse.move(cx + 200 * ((i % 40) / 40 - 0.5), cy)))
        page.mouse.up()
        rng = random.Random(1)

        def scrub(i):
            page.eval_on_selector(
                "#scrub", "(e, v) => { e.value = v; e.dispatchEvent(new Event('input')); }", str(rng.randrange(steps))
            )

        rows.append(measure(page, "scrub", seconds, scrub))
        browser.close()
    return open_s, rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--board", type=Path, default=BOARD, help="the drill file stepped into the panel")
    ap.add_argument("--panel", default="13x12", help="NXxNY copies (default 13x12: 103 272 holes of the ULX3S)")
    ap.add_argument("--heads", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds for the planning")
    ap.add_argument("--seconds", type=float, default=4.0, help="seconds each scenario is measured")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=800)
    ap.add_argument("--keep", type=Path, default=None, help="also copy the page here")
    ap.add_argument("--page", type=Path, default=None, help="measure this page instead of planning one")
    a = ap.parse_args(argv)
    if not CHROMIUM.exists():
        print(f"{CHROMIUM} is absent: install Debian's chromium (apt-get install -y chromium)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="coverplan-player-") as tmp:
        if a.page is not None:
            html = a.page.resolve()
            print(f"{html}: page {html.stat().st_size / 1e6:.1f} MB; viewport {a.width} x {a.height}", end="")
        else:
            html = Path(tmp) / "panel.html"
            job = plan_panel(a.board, a.panel, a.heads, a.time_limit, html)
            print(
                f"{a.board.name} panel {a.panel}: {job['holes']} holes, K = {a.heads}, {job['steps']} steps "
                f"(planned in {job['plan_s']:.1f} s); page {job['mb']:.1f} MB; viewport {a.width} x {a.height}",
                end="",
            )
            if a.keep is not None:
                shutil.copyfile(html, a.keep)
        print(f"; load {os.getloadavg()[0]:.2f}")
        open_s, rows = run_scenarios(html, a.seconds, a.width, a.height)
    print(f"open: first frame {open_s:.2f} s after the request")
    print()
    print("| scenario | frames/s | median ms | p95 ms | longest ms |")
    print("|---|---:|---:|---:|---:|")
    for name, fps, med, p95, worst in rows:
        print(f"| {name} | {fps:.1f} | {med:.1f} | {p95:.1f} | {worst:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
