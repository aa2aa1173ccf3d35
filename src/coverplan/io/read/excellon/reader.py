"""The reading of an Excellon file's text: :func:`read_excellon_text`, the PointSet in mm and what it records.

The flow of the package: the kind of file and its preparation
(:mod:`~coverplan.io.read.excellon.prepare`, arcs taken out by
:mod:`~coverplan.io.read.excellon.routs`), the overrides and side files
(:mod:`~coverplan.io.read.excellon.settings`), one reading
(:mod:`~coverplan.io.read.excellon.parse`), its plausibility
(:mod:`~coverplan.io.read.excellon.plausible`); then the points, tools and
slots of the reading, and its ``meta`` (:func:`_meta`: the settings read and
their sources, what was guessed, :func:`_guessed`, the doubt and the warnings).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coverplan.drill.toolmap import MAX_HITS
from coverplan.exceptions import InputError
from coverplan.io.read.excellon.parse import _read_once, _Reading
from coverplan.io.read.excellon.plausible import _doubt, _outline_beside, _unread_error, _zeros_evidence
from coverplan.io.read.excellon.prepare import _Pre, _preprocess, _unit_ranges, sniff_kind
from coverplan.io.read.excellon.routs import _cusp, _take_out_arcs
from coverplan.io.read.excellon.settings import (
    _forced,
    _NoFormat,
    _norm_units,
    _norm_zeros,
    _NoUnits,
    _Side,
    _side_settings,
    _stated_units,
    parse_number_format,
)
from coverplan.io.read.pointset import PointSet

__all__ = ["read_excellon_text"]


def read_excellon_text(
    path, text: str, *, units=None, number_format=None, zeros=None, slot_cusp=None, skip_routes=False, limits=None
):
    """Read the text of an Excellon file into a PointSet in mm.

    Parameters
    ----------
    path : str or pathlib.Path
        The file's path: used in messages and to find Allegro side files and
        a board outline beside it.
    text : str
        The file's content.
    units : {None, "mm", "inch"}
        Override the units.
    number_format : str or tuple of int, optional
        Override the number format, ``"2.5"`` or ``(2, 5)``.
    zeros : {None, "leading", "trailing"}
        Override which zeros the file suppresses.
    slot_cusp : float, optional
        Cusp height in mm that spaces the hits of slots (default
        :data:`DEFAULT_SLOT_CUSP`), see :func:`slot_pitch`.
    skip_routes : bool
        Leave out routs that cannot be drilled as hits (arcs) instead of
        refusing the file; ``meta["left_out"]`` says what was left out.
    limits : coverplan.io.read.text.ReadLimits, optional
        The reading's limits: the slots' hits are refused (before they are
        made) past its ``max_points``, and past
        :data:`~coverplan.resources.MAX_SLOT_HITS` a slot.

    Returns
    -------
    coverplan.io.read.points.PointSet
        ``fmt="excellon"``: the holes in file order, then the hits of the
        slots, slot by slot (``slots`` lists each slot's hits in drilling
        order); ``meta`` has ``slots`` (the number of slots), ``slot_hits``,
        ``slot_cusp``, ``left_out`` (what was left out, one line each),
        ``slot_notes`` (zero-length slots drilled as one hole), ``units``, ``number_format``, ``zeros`` (as read),
        ``number_format_source``, ``units_source``, ``zeros_source``,
        ``side_file``, ``outline``, ``generator``, ``guessed`` (one line, or
        None when nothing was guessed), ``doubt`` and ``warnings``.

    Raises
    ------
    InputError
        If the file is a Gerber or route file, gerbonara cannot read it, it
        has no holes, or its reading is implausible (with the overrides that
        read it plausibly, when some do).
    """
    path = Path(path)
    u = _norm_units(units)
    z = _norm_zeros(zeros)
    nf = parse_number_format(number_format) if number_format is not None else None
    kind = sniff_kind(path, text)
    if kind == "gerber":
        raise InputError(
            f"{path}: a Gerber (RS-274X) file, not an Excellon drill file: give the drill file"
            " (.drl, .xln, .txt, ...) of the board"
        )
    pre = _preprocess(text)
    for num, h in pre.hits.items():  # a tool's H word: its bit's hit limit
        if h > MAX_HITS:
            raise InputError(
                f"{path}: tool T{num:02d} allows {h} hits (its H word), more than 10^9: no bit lasts that long"
            )
    pre.slot_cusp = _cusp(slot_cusp)
    if limits is not None and limits.max_points is not None:
        pre.max_points, pre.max_points_why = int(limits.max_points), limits.why or "the reading's limit"
    pre.skip_routes = bool(skip_routes)
    _take_out_arcs(path, pre)
    if kind == "route":
        raise InputError(
            f"{path}: an Excellon route file (routs with M15/M16, no drill hits): it mills outlines"
            " and slots; give the drill file"
        )
    if pre.before_tool is not None and pre.before_tool[3] is None:
        line, count, defined, _ = pre.before_tool
        raise InputError(
            f"{path}:{line}: {count} hits before the first tool selection (a T code), and the file defines"
            f" {len(defined) or 'no'} tools: which tool drills them is not said"
        )
    side = _side_settings(path)
    given = {k: v for k, v in (("unit", u), ("number_format", nf), ("zeros", z)) if v is not None}
    outline = _outline_beside(path)
    maxlen = int(pre.lengths.max()) if pre.lengths.size else 0
    try:
        r = _read_once(path, pre, side, _forced(given))
    except (_NoFormat, _NoUnits) as e:
        raise _unread_error(e, path, pre, side, given, maxlen, outline) from None
    doubt = _doubt(path, r, pre, side, given, maxlen, outline)
    meta = _meta(r, pre, side, outline, _guessed(r, pre), doubt)
    switches = _unit_ranges(pre)
    if switches is not None:
        # the units change in the body: re-read as the file says (no one override holds every hole)
        meta["units"] = None
        meta["unit_ranges"] = ", ".join(f"holes {a}-{b - 1} {u or 'unstated'}" for a, b, u in switches)
    if pre.before_tool is not None:
        line, count, _, tool = pre.before_tool
        meta["implied"] = (
            f"line {line}: {count} hits before the first tool selection drilled with T{tool}, the only tool"
        )
    routs = r.routs
    n = len(r.xy)
    return PointSet(
        xy=np.ascontiguousarray(np.vstack([r.xy, routs.xy])),
        tool=np.concatenate([r.tool, r.slot_tool]).astype(np.int64),
        tools=r.tools,
        dwell=None,
        source=str(path),
        fmt="excellon",
        meta=meta,
        slots=[[n + i for i in s] for s in routs.slots],
    )


def _guessed(r: _Reading, pre: _Pre) -> str | None:
    """One line saying which of the number format and zero suppression were guessed, or None."""
    guesses = []
    if r.fixed:
        if r.sources["number_format"] not in ("override", "file") and not r.sources["number_format"].startswith("side"):
            nfs = r.number_format
            guesses.append(f"number format {nfs[0]}.{nfs[1]} ({r.sources['number_format']})")
        if r.sources["zeros"] == "default":
            ev = _zeros_evidence(pre)
            why = "the digits agree" if ev == r.zeros else "the digits do not tell"
            guesses.append(f"{r.zeros} zeros suppressed (the file does not say; {why})")
    if not guesses:
        return None
    return (
        f"read as {r.settings_text()}, {len(r.xy)} holes on a {r.size_text()} board; guessed: "
        + "; ".join(guesses)
        + " -- give --number-format / --zeros if that is wrong"
    )


def _meta(r: _Reading, pre: _Pre, side: _Side, outline, guessed: str | None, doubt: str | None) -> dict:
    """The PointSet's ``meta`` of reading ``r`` (see :func:`read_excellon_text`)."""
    routs = r.routs
    # what the slots were read with: only where it matters, so that a file without slots reads as before
    slot_keys = {"slot_hits": int(sum(len(s) for s in routs.slots)), "slot_cusp": float(pre.slot_cusp)}
    return {
        "slots": len(routs.slots),
        "slots_g85": int(r.n_g85),
        "slots_routed": max(0, int(r.n_routs - r.n_g85)),
        **(slot_keys if routs.carriers else {}),
        **({"skip_routes": True} if pre.skip_routes else {}),
        "left_out": list(routs.left_out),
        "slot_notes": list(routs.notes),
        "units": r.units,
        "number_format": list(r.number_format) if r.number_format else None,
        "zeros": r.zeros if r.fixed else None,
        "number_format_source": r.sources["number_format"] if r.fixed else "decimal point",
        "units_source": r.sources["units"],
        "units_stated": _stated_units(pre, side),
        "zeros_source": r.sources["zeros"] if r.fixed else "decimal point",
        "side_file": side.used,
        "outline": outline[1] if outline else None,
        "generator": r.generator,
        "guessed": guessed,
        "doubt": doubt,
        "skipped_statements": int(pre.skipped),
        "warnings": r.notes + _dedup([m for m in r.msgs if "implicit number format" not in m])[:20],
    }


def _dedup(msgs):
    out, seen = [], set()
    for m in msgs:
        key = m.split('": ', 1)[-1]
        if key not in seen:
            seen.add(key)
            out.append(m)
    return out
