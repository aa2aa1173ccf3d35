"""MkDocs hook: the gallery's pictures, made at every build from real runs of coverplan.

Each picture is the output of a ``coverplan`` command run by this hook (the installed command, as a
reader would run it) in a temporary folder: the demo board on two and on four heads, a real board
(PTH + NPTH with slots), a stepped panel, a machine design sweep and the player page (the page itself
and a screenshot of it in headless Chromium).  The files become part of the site under ``gallery/``;
none is written into ``docs/``.  The page ``gallery.md`` names each picture with a line
``<!-- gallery: NAME -->``, which this hook replaces with the picture, its command and the figures of
that run, read from the plan it made.

Real boards come from ``../shared/data`` beside the checkout (``COVERPLAN_SHARED`` overrides it), and
the player's screenshot needs Debian's ``/usr/bin/chromium``: where either is missing, the build says
so as a warning, which fails ``mkdocs build --strict``.
"""

from __future__ import annotations

import json
import logging
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from mkdocs.structure.files import File

log = logging.getLogger("mkdocs.hooks.gallery")

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("COVERPLAN_SHARED", ROOT.parent / "shared")).resolve()
CHROMIUM = Path("/usr/bin/chromium")
B = "../shared/data/excellon/boards"

#: name -> (title, the command's arguments after ``coverplan``, the plan file, the picture, what it shows)
RUNS: dict[str, tuple[str, str, str, str, str]] = {
    "demo": (
        "The demo: a drilled board on two heads",
        "demo --out demo",
        "demo/plan.json",
        "demo/plan.png",
        "TSPLIB pcb3038, a real drilled board shipped in the package, fitted to a 450 mm panel, on the paper's "
        "machine (Δ = 8 mm, s_min = 96 mm). Head 0 (blue) works the left half, head 1 (red) the right.",
    ),
    "k4": (
        "Four heads on one gantry",
        "demo --out demo-k4 -k 4",
        "demo-k4/plan.json",
        "demo-k4/plan.png",
        "The same board on K = 4 heads: under the gantry rule heads a < b keep (b − a)·s_min − 2Δ, so each "
        "head works its own band of the panel.",
    ),
    "board": (
        "A board: PTH and NPTH files with slots",
        f"plan {B}/olimex_a64-olinuxino_revG-PTH.drl {B}/olimex_a64-olinuxino_revG-NPTH.drl "
        "--s-min 40 -o board.json --plot board.png --html board.html",
        "board.json",
        "board.png",
        "The Olimex A64-OLinuXino's plated and non-plated drill files as one job on a two-head machine with "
        "s_min = 40 mm; its 13 slots are drilled as rows of hits, each slot by one head in consecutive steps.",
    ),
    "panel": (
        "A panel: one board stepped 2 × 2",
        f"plan {B}/ulx3s-PTH.drl --panel 2x2 --gap 5 -o panel.json --plot panel.png",
        "panel.json",
        "panel.png",
        "The ULX3S's plated holes stepped into a 2 × 2 panel with 5 mm between the boards; the two heads work "
        "the two columns of boards side by side, each hole paired with the same hole one pitch along the gantry.",
    ),
    "sweep": (
        "A machine design sweep",
        f"sweep {B}/ulx3s-PTH.drl {B}/olimex_a64-olinuxino_revG-PTH.drl --heads 1,2,4 --s-min 40,100 "
        "--delta 8 --time-limit 1 --out sweep --serial",
        "",
        "sweep/plots/corpus.png",
        "Gain (Eq. 5) against the number of heads K and the head spacing s_min, the mean over two real boards "
        "with its min–max band: what each machine would gain on these boards (each plan given 1 s; see "
        "[machine design studies](studies.md)).",
    ),
}


def _run(name: str, work: Path) -> tuple[str, float, str]:
    """Run one gallery command in ``work``; its name, seconds and the error text (empty when it ran)."""
    args = shlex.split(RUNS[name][1])
    env = dict(os.environ, COLUMNS="100")
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, "-m", "coverplan", *args, "--quiet"], cwd=work, capture_output=True, text=True, env=env
    )
    err = "" if r.returncode == 0 else f"exit {r.returncode}: {r.stderr.strip()[-2000:]}"
    return name, time.perf_counter() - t0, err


def _screenshot(page: Path, png: Path) -> str:
    """A screenshot of the player page in headless Chromium; the error text (empty when it was taken)."""
    if not CHROMIUM.exists():
        return f"{CHROMIUM} is absent (install Debian's chromium: apt-get install -y chromium)"
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return "the playwright package is missing (pip install -e '.[docs]')"
    args = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=args)
        try:
            tab = browser.new_page(viewport={"width": 1100, "height": 640})
            tab.goto(page.as_uri())
            tab.wait_for_selector("body[data-ready='1']", timeout=60_000)
            tab.eval_on_selector(
                "#scrub", "e => { e.value = Math.floor(e.max / 3); e.dispatchEvent(new Event('input')); }"
            )
            tab.wait_for_timeout(300)
            tab.screenshot(path=str(png))
        finally:
            browser.close()
    return ""


def _n(v: float) -> str:
    """A figure with a thin space between thousands, as the rest of the documentation writes them."""
    return f"{v:,.0f}".replace(",", "\u2009")


def _figures(plan_file: Path) -> str:
    """One line of the run's figures, read from the plan it wrote."""
    d = json.loads(plan_file.read_text())
    m = d["metrics"]
    parts = [f"{_n(d['n_points'])} points", f"K = {d['machine']['robots']}", f"{_n(m['steps'])} steps"]
    parts.append(f"travel {_n(m['travel'])} mm")
    if m.get("single_robot_travel"):
        parts.append(f"one head {_n(m['single_robot_travel'])} mm")
    if m.get("gain") is not None:
        parts.append(f"gain {m['gain']:.2f}")
    return ", ".join(parts)


class Gallery:
    def __init__(self) -> None:
        self.tmp = tempfile.TemporaryDirectory(prefix="coverplan-gallery-")
        self.work = Path(self.tmp.name) / "work"
        self.work.mkdir()
        self.errors: dict[str, str] = {}
        self.seconds: dict[str, float] = {}

    def make(self) -> None:
        if not SHARED.is_dir():
            self.errors = {n: f"{SHARED} is missing (the gallery plans real boards from ../shared/data)" for n in RUNS}
            return
        (self.work.parent / "shared").symlink_to(SHARED)  # the commands' ../shared/data, as in the guides
        with ThreadPoolExecutor(max_workers=2) as pool:
            for name, seconds, err in pool.map(lambda n: _run(n, self.work), RUNS):
                self.seconds[name] = seconds
                if err:
                    self.errors[name] = err
        if "board" not in self.errors:
            err = _screenshot(self.work / "board.html", self.work / "player.png")
            if err:
                self.errors["player"] = err

    def files(self, config) -> list[File]:
        out = []
        for name, (_, _, _, picture, _) in RUNS.items():
            if name not in self.errors:
                out.append(File.generated(config, f"gallery/{name}.png", abs_src_path=str(self.work / picture)))
        if "board" not in self.errors:
            out.append(File.generated(config, "gallery/board.html", abs_src_path=str(self.work / "board.html")))
        if (self.work / "player.png").exists():
            out.append(File.generated(config, "gallery/player.png", abs_src_path=str(self.work / "player.png")))
        return out

    def entry(self, name: str) -> str:
        """The Markdown of one gallery entry (a warning, and nothing shown, where its run failed)."""
        if name == "player":
            if "board" in self.errors or "player" in self.errors:
                log.warning("gallery: no player picture: %s", self.errors.get("player") or self.errors["board"])
                return ""
            return (
                "### The player\n\n"
                "[![the player page of the board above](gallery/player.png)](gallery/board.html)\n\n"
                "The page `--html board.html` wrote for the board above, in headless Chromium at a third of its "
                "steps: the holes drilled so far in full colour, each head's tour, the heads' footprints (2Δ) "
                "on the gantry line and the figures of the plan. It is one self-contained file: "
                "[open it](gallery/board.html) and press Play.\n"
            )
        title, command, plan, _, caption = RUNS[name]
        if name in self.errors:
            log.warning("gallery: %s failed: coverplan %s: %s", name, command, self.errors[name])
            return ""
        figures = f" *{_figures(self.work / plan)}.*" if plan else ""
        return (
            f"### {title}\n\n![{title}](gallery/{name}.png)\n\n{caption}{figures}\n\n"
            f"```text\ncoverplan {command}\n```\n\n"
            f"<small>Made by this build in {self.seconds[name]:.0f} s.</small>\n"
        )


_gallery: Gallery | None = None
_MARK = re.compile(r"^<!-- gallery: (\w+) -->$", re.M)


def on_files(files, config):
    global _gallery
    _gallery = Gallery()
    t0 = time.perf_counter()
    _gallery.make()
    log.info("gallery: made in %.1f s", time.perf_counter() - t0)
    for f in _gallery.files(config):
        files.append(f)
    return files


def on_page_markdown(markdown, page, config, files):
    if _gallery is None or "<!-- gallery: " not in markdown:
        return markdown
    return _MARK.sub(lambda m: _gallery.entry(m.group(1)), markdown)


def on_post_build(config):
    if _gallery is not None:
        _gallery.tmp.cleanup()
