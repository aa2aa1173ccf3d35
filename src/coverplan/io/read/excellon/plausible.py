"""Whether a reading is plausible, and the search for the overrides that read a file plausibly.

:func:`_problem` says why a reading is likely wrong: a board larger than
1.5 m or smaller than 1 mm, implausible drills, digits that contradict the
zero suppression read (:func:`_zeros_evidence`), most holes overlapping their
nearest neighbour (:func:`overlap_fraction`, a k-d tree: O(n log n)), or holes
outside the outline of a Gerber file beside the drill file
(:func:`_outline_beside`).  :func:`_search` re-reads the file under the other
units, zero suppressions and number formats (:func:`_alternatives`, cheapest
first) and keeps, of the cheapest level with a plausible reading, the one
nearest the current reading's size.  :func:`_doubt` (a reading with a
problem) and :func:`_unread_error` (no number format or units) make of it a
refusal naming the overrides (:func:`_suggestion`), or a doubt the reading
keeps.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.excellon.parse import _read_once, _Reading
from coverplan.io.read.excellon.prepare import _Pre
from coverplan.io.read.excellon.settings import _forced, _NoFormat, _Side, _stated_units

__all__ = ["overlap_fraction", "MAX_BOARD_MM", "MIN_BOARD_MM", "MAX_OVERLAP"]

#: Largest plausible board (or panel) side, mm.
MAX_BOARD_MM = 1500.0
#: Smallest plausible board side, mm (checked when there are at least 2 holes).
MIN_BOARD_MM = 1.0
#: Largest plausible fraction of holes closer to their nearest neighbour than
#: the sum of both radii (checked with at least :data:`MIN_HOLES_OVERLAP` holes).
MAX_OVERLAP = 0.5
MIN_HOLES_OVERLAP = 10
#: Plausible median drill diameter, mm.
MIN_DRILL_MM = 0.05
MAX_DRILL_MM = 10.0
#: Largest plausible fraction of holes outside an outline file's extent.
MAX_OUTSIDE = 0.05

_OUTLINE_PATTERNS = ("edge_cuts", "edge.cuts", ".gko", ".gm1", ".gml", "outline", ".oln", "-edge")


def _zeros_evidence(pre: _Pre) -> str | None:
    """The zero suppression the digits show, or None when they do not tell.

    Numbers of differing lengths that never end in 0 but often start with 0
    keep their leading zeros: trailing zeros are suppressed (``"trailing"``);
    never starting with 0 but often ending with it: ``"leading"``.
    """
    if pre.lengths.size < 20 or np.unique(pre.lengths).size < 2:
        return None
    if pre.trail0 < 0.01 and pre.lead0 > 0.3:
        return "trailing"
    if pre.lead0 < 0.01 and pre.trail0 > 0.05:
        return "leading"
    return None


def overlap_fraction(xy, diameters) -> float:
    """Fraction of holes whose nearest neighbour is closer than the sum of both radii.

    Holes of unknown diameter (NaN) count with diameter 0.  A correctly read
    board of real drill files stays well below one half; read 10x too small,
    nearly every hole overlaps its neighbour.
    """
    # lazy: scipy loads only where its trees or solvers are needed
    from scipy.spatial import cKDTree

    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return 0.0
    d = np.nan_to_num(np.asarray(diameters, dtype=np.float64), nan=0.0)
    dist, idx = cKDTree(xy).query(xy, k=2)
    j = idx[:, 1]
    return float(np.mean(dist[:, 1] < 0.5 * (d + d[j])))


def _outline_beside(path: Path):
    """Extent (x0, y0, x1, y1) in mm of a Gerber board outline beside the drill file, and its name."""
    d = path.parent
    stem = path.name.lower()
    try:
        entries = sorted(d.iterdir())
    except OSError:
        return None
    best = None
    for f in entries:
        low = f.name.lower()
        if f == path or not f.is_file() or not any(p in low for p in _OUTLINE_PATTERNS):
            continue
        common = 0
        for a, b in zip(low, stem, strict=False):
            if a != b:
                break
            common += 1
        if common < 3:
            continue
        if best is None or common > best[0]:
            best = (common, f)
    if best is None:
        return None
    f = best[1]
    try:
        from gerbonara import GerberFile
        from gerbonara.utils import MM

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            g = GerberFile.open(f)
            (x0, y0), (x1, y1) = g.bounding_box(unit=MM)
    except Exception:
        return None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x1 <= x0 or y1 <= y0:
        return None
    return (float(x0), float(y0), float(x1), float(y1)), f.name


def _problem(r: _Reading, pre: _Pre, outline) -> str | None:
    """Why reading ``r`` is implausible, or None."""
    n = len(r.xy)
    side = r.side
    if side > MAX_BOARD_MM:
        return f"the board is {r.size_text()}, larger than {MAX_BOARD_MM / 1000:g} m"
    if n >= 2 and side < MIN_BOARD_MM:
        if side == 0:
            return "all holes are at one point"
        return f"the board is {r.size_text()}, smaller than {MIN_BOARD_MM:g} mm"
    dia = r.diameters()
    dia = dia[np.isfinite(dia) & (dia >= 0)]
    if dia.size:
        med = float(np.median(dia))
        if not MIN_DRILL_MM <= med <= MAX_DRILL_MM:
            return f"the drills are {med:.3g} mm across (median), not {MIN_DRILL_MM:g} to {MAX_DRILL_MM:g} mm"
    ev = _zeros_evidence(pre)
    if r.fixed and ev is not None and r.zeros != ev:
        kept = "leading" if ev == "trailing" else "trailing"
        return (
            f"the numbers keep their {kept} zeros and drop the {ev} ones, but were read as {r.zeros} zeros suppressed"
        )
    if n >= MIN_HOLES_OVERLAP:
        f = overlap_fraction(r.xy, r.diameters())
        if f > MAX_OVERLAP:
            return (
                f"{100 * f:.0f}% of the holes overlap their nearest neighbour on a {r.size_text()} board"
                f" (a correctly read board has far fewer)"
            )
    if outline is not None and n >= 2:
        (x0, y0, x1, y1), name = outline
        tol = max(0.5, 0.01 * max(x1 - x0, y1 - y0))
        out = (r.xy[:, 0] < x0 - tol) | (r.xy[:, 0] > x1 + tol) | (r.xy[:, 1] < y0 - tol) | (r.xy[:, 1] > y1 + tol)
        if out.mean() > MAX_OUTSIDE:
            return f"{100 * out.mean():.0f}% of the holes lie outside the board outline of {name}"
        ext = r.xy.max(axis=0) - r.xy.min(axis=0)
        if n >= MIN_HOLES_OVERLAP and (ext < 0.2 * np.array([x1 - x0, y1 - y0])).all():
            return (
                f"the holes span only {r.size_text()} of the {x1 - x0:.4g} x {y1 - y0:.4g} mm board outline of {name}"
            )
    return None


def _alternatives(pre: _Pre, cur: dict, given: dict, stated: dict, maxlen: int):
    """Candidate settings (gerbonara names) with their cost, cheapest first.

    ``cur`` holds the settings read now (``unit`` as "mm"/"inch"/None,
    ``number_format`` (a, b) or None, ``zeros``); ``given`` the overrides;
    ``stated`` which settings the file or a side file stated.
    """
    ev = _zeros_evidence(pre)
    unit_opts = [cur["unit"]] if cur["unit"] else ["inch", "mm"]
    unit_opts += [u for u in ("inch", "mm") if u not in unit_opts]
    zero_opts = [ev] if ev else [cur["zeros"] or "leading"]
    zero_opts += [z for z in ("leading", "trailing") if z not in zero_opts]
    if ev and (cur["zeros"] or "leading") != ev:
        zero_cost = {ev: 1, ("trailing" if ev == "leading" else "leading"): 2}
    else:
        zero_cost = {
            z: (0 if z == (cur["zeros"] or "leading") else (2 if stated.get("zeros") else 1)) for z in zero_opts
        }
    out = []
    for u in unit_opts:
        ucost = 0 if u == cur["unit"] else (1 if cur["unit"] is None or not stated.get("units") else 2)
        a_def, b_def = (2, 4) if u == "inch" else (3, 3)
        for z in zero_opts:
            nf = cur["number_format"]
            fmts = []
            if z == "leading":
                bs = range(max(0, nf[1] - 3), min(7, nf[1] + 3) + 1) if nf else range(2, 7)
                for b in bs:
                    a = min(6, max(nf[0] if nf else a_def, maxlen - b))
                    fmts.append((a, b))
            else:
                as_ = range(max(0, nf[0] - 3), min(6, nf[0] + 3) + 1) if nf else range(1, 7)
                for a in as_:
                    b = min(7, max(0, maxlen - a)) if not nf else (nf[1] if a + nf[1] >= maxlen else min(7, maxlen - a))
                    if a + b >= 1:
                        fmts.append((a, b))
            for f in fmts:
                same = nf is not None and (f[1] == nf[1] if z == "leading" else f[0] == nf[0])
                fcost = 0 if same else (2 if stated.get("number_format") and nf else 1)
                cost = ucost + zero_cost.get(z, 1) + fcost
                if cost == 0:
                    continue
                over = dict(given)
                if u != cur["unit"] or "unit" in given or cur["unit"] is None:
                    over["unit"] = u
                if z != (cur["zeros"] or "leading") or "zeros" in given:
                    over["zeros"] = z
                if not same:
                    over["number_format"] = f
                out.append((cost, over))
    out.sort(key=lambda c: c[0])
    return out


def _resting_on(problem: str) -> tuple[str, ...]:
    """The settings a plausibility problem of :func:`_problem` depends on."""
    if problem.startswith("the drills are"):
        return ("units",)  # tool sizes are decimal numbers in the file's units
    if problem.startswith("the numbers keep"):
        return ("zeros",)
    return ("units", "number_format", "zeros")


def _changes_kept(over: dict, cur: dict, keep: dict) -> bool:
    """Whether overrides ``over`` change a setting of ``cur`` that ``keep`` says the file states."""
    if keep.get("units") and over.get("unit") is not None and over["unit"] != cur["unit"]:
        return True
    if keep.get("zeros") and over.get("zeros") is not None and over["zeros"] != cur["zeros"]:
        return True
    nf = over.get("number_format")
    return bool(keep.get("number_format") and nf is not None and tuple(nf) != tuple(cur["number_format"] or ()))


def _search(path, pre, side, cur, given, stated, maxlen, *, outline, ref_side, keep=None):
    """The cheapest plausible re-reading: (overrides, reading), or None.

    Every candidate is really re-read; within the cheapest level that has a
    plausible reading, the one whose size is nearest the current reading
    (``ref_side``), or the smallest when there is none, wins.  With ``keep``
    (setting -> the file states it) no candidate changes a stated setting.
    """
    cands = _alternatives(pre, cur, given, stated, maxlen)
    seen = set()
    level = None
    found = []
    for cost, over in cands:
        if level is not None and cost > level:
            break
        if keep and _changes_kept(over, cur, keep):
            continue
        key = tuple(sorted((k, tuple(v) if isinstance(v, (list, tuple)) else v) for k, v in over.items()))
        if key in seen:
            continue
        seen.add(key)
        try:
            r = _read_once(path, pre, side, _forced(over), allegro_default=False)
        except InputError:
            continue
        if _problem(r, pre, outline) is None:
            level = cost
            found.append((over, r))
    if not found:
        return None

    def rank(item):
        s = max(item[1].side, 1e-9)
        return abs(math.log10(s / ref_side)) if ref_side else s

    return min(found, key=rank)


def _suggestion(path, found, what: str) -> str:
    over, r = found
    n = len(r.xy)
    return f"give {_options(over)} (tried: {n} holes on a {r.size_text()} board{what})"


def _options(over: dict) -> str:
    parts = []
    if over.get("number_format") is not None:
        a, b = over["number_format"]
        parts.append(f"--number-format {a}.{b}")
    if over.get("zeros") is not None:
        parts.append(f"--zeros {over['zeros']}")
    if over.get("unit") is not None:
        parts.append(f"--units {over['unit']}")
    return " ".join(parts)


def _unread_error(e: InputError, path, pre: _Pre, side: _Side, given: dict, maxlen: int, outline) -> InputError:
    """The error for a file without a number format or units (``e``), naming the readings that work.

    Each unit the file or an override allows (both when none is stated) is
    searched for a plausible reading; units the file states go unsaid in the
    suggestion.
    """
    file_units = _stated_units(pre, side)
    u = given.get("unit")
    cur = {"unit": u or file_units, "number_format": given.get("number_format"), "zeros": given.get("zeros")}
    found = []
    unit_opts = [cur["unit"]] if cur["unit"] else ["inch", "mm"]
    for unit in unit_opts:
        c = dict(cur, unit=unit)
        g = dict(given) if file_units and not u else dict(given, unit=unit)  # stated units go unsaid
        hit = _search(path, pre, side, c, g, {"units": True}, maxlen, outline=outline, ref_side=None)
        if hit is not None:
            found.append(hit)
    what = "number format" if isinstance(e, _NoFormat) else "units"
    if not found:
        return InputError(
            f"{e}; give the {what} with "
            + (
                "--number-format I.D (e.g. 2.4 or 2.5 for inch, 3.3 for mm), and --units mm|inch and"
                " --zeros leading|trailing if the file does not say"
                if what == "number format"
                else "--units mm|inch"
            )
            + " (no reading tried is plausible)"
        )
    tips = " or ".join(dict.fromkeys(_suggestion(path, f, "") for f in found))
    return InputError(f"{e}; {tips}")


def _doubt(path, r: _Reading, pre: _Pre, side: _Side, given: dict, maxlen: int, outline) -> str | None:
    """None when reading ``r`` is plausible, else why it is doubtful when no other reading does better.

    Raises
    ------
    InputError
        Naming the overrides of a plausible re-reading, if one is found; or
        when no other reading is plausible either and the problem is the
        board's size or some override was given.
    """
    problem = _problem(r, pre, outline)
    if problem is None:
        return None
    stated_side = {}
    if side.base is not None:
        stated_side = {"units": side.base.unit is not None, "number_format": True, "zeros": side.base.zeros is not None}
    stated = {
        k: r.sources[k] == "file" or r.sources[k].startswith("side") or stated_side.get(k, False)
        for k in ("units", "number_format", "zeros")
    }
    if not r.fixed:  # decimal coordinates: no number format or zero suppression to guess
        stated["number_format"] = stated["zeros"] = True
    if problem.startswith("the drills are 0 mm"):  # no units make a drill of nothing plausible
        raise InputError(f"{path}: {problem}: a drill of 0 mm drills nothing; give the tools their diameters")
    if all(stated[k] for k in _resting_on(problem)):
        # nothing the problem rests on was guessed or overridden: the file says so, a warning at most
        return f"{problem} (read as the file states)"
    cur = {"unit": r.units, "number_format": r.number_format, "zeros": r.zeros}
    hit = _search(path, pre, side, cur, given, stated, maxlen, outline=outline, ref_side=r.side, keep=stated)
    head = f"{path}: read as {r.settings_text()}, {problem}: the reading is likely wrong"
    if hit is not None:
        raise InputError(f"{head}; {_suggestion(path, hit, '')}")
    size_problem = "larger than" in problem or "smaller than" in problem or "one point" in problem
    if size_problem or given:
        raise InputError(
            f"{head}, and no other units, number format or zero suppression reads it"
            " plausibly; check --units / --number-format / --zeros"
        )
    return f"{problem} (no other reading is plausible; read as the file says)"
