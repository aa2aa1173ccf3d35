"""The text of an Excellon file made ready for gerbonara, and what the text tells before it is parsed.

:func:`sniff_kind` tells a Gerber file or an Excellon route file given as a
drill file.  :func:`_preprocess` rewrites what gerbonara cannot read (a
``G85`` slot becomes the rout it stands for; mismatching Allegro tool
comments, feed/speed parameters of tool definitions, ``R,H`` resets, block
deletes, comments and blanks inside statements go) and renumbers a
header-defined ``T0``; the :class:`_Pre` it returns also holds the digit
strings of the coordinates (the zero-suppression evidence), the plated flags
of Allegro tool comments, the hit limits of tool definitions and the hits
before the first tool selection (:func:`_implied_tool`).  :func:`_unit_ranges`
says which holes are in which units when the body switches units.  Text only:
nothing here imports gerbonara.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["sniff_kind", "DEFAULT_SLOT_CUSP"]

#: Default cusp height of drilled slots, mm: the most material a row of hits
#: leaves standing between two neighbouring hits, on the slot's edge.
DEFAULT_SLOT_CUSP = 0.01

_G85 = re.compile(r"^[XY][-+]?[\d.]*.*G85.*$")
_ALLEGRO_TOOLDEF = re.compile(
    r"^;\s*T(?P<i1>\d+)\s+Holesize\s+(?P<i2>\d+)\.\s*=\s*(?P<dia>[\d/.]+).*?"
    r"(?P<plated>NON_PLATED|PLATED|OPTIONAL)\s+(?P<unit>MILS|MM)\b"
)
# tool definition with feed/speed parameters in implied-decimal form (PADS: T1C.015F095S3)
_TOOLDEF_FS = re.compile(r"^(T\d+C[\d.]+)((?:[FSBHZ]\d+)+)\s*$")
_T0_DEF = re.compile(r"^T0+(?=C[\d.])")
_T0_SEL = re.compile(r"^T0+(?=$|[XYM])")
_RESET = re.compile(r"^R,[A-Z]+$")
_PAREN = re.compile(r"\([^()]*\)")
_SQUEEZE = re.compile(r"^[XYGTMR][-+\d.\sXYGTMRAIJCFSZ]*$")
_NUM = re.compile(r"[XY][-+]?(\d+)(?![\d.])")
_GERBER = re.compile(
    r"^%(?:FS[LT][AI]|MO(?:IN|MM)|ADD\d|TF\.|LP[DC]|IP(?:POS|NEG))|^G04\b.*\*$|^[XYD].*D0?[123]\*$", re.MULTILINE
)


def sniff_kind(path, text: str) -> str | None:
    """Say whether a would-be drill file is something else.

    Returns
    -------
    ``"gerber"`` for a Gerber (RS-274X) file, ``"route"`` for an Excellon
    route file (Allegro ``.rou``: routs with ``M15``/``M16``, no drill hits),
    or None.
    """
    head = text[:200000]
    if len(_GERBER.findall(head[:50000])) >= 2:
        return "gerber"
    lines = [ln.strip() for ln in head.splitlines() if ln.strip() and not ln.strip().startswith(";")]
    routs = sum(1 for ln in lines if re.match(r"^G0[0-3](?:X|Y|$)", ln))
    plunge = any(ln in ("M15", "M14") for ln in lines)
    drill = 0
    routing = False
    for ln in lines:
        if re.match(r"^G0[0-3]", ln):
            routing = True
        elif ln == "G05":
            routing = False
        elif re.match(r"^[XY][-+]?[\d.]", ln) and not routing and "G85" not in ln:
            drill += 1
    if Path(path).suffix.lower() == ".rou" and drill == 0:
        return "route"
    # KiCad's oval holes are routs too, each back in drill mode (G05) after it: drilled as slots
    if plunge and routs >= 2 and drill == 0 and "G05" not in lines:
        return "route"
    return None


@dataclass
class _Pre:
    """The text as handed to gerbonara, and what was taken out of it."""

    text: str
    where: list
    n_g85: int
    allegro_plated: dict
    t0_index: int | None
    skipped: int
    lengths: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    lead0: float = 0.0
    trail0: float = 0.0
    slot_cusp: float = DEFAULT_SLOT_CUSP
    max_points: int | None = None  # the reading's limit (ReadLimits), which bounds the slots' hits
    max_points_why: str = ""
    skip_routes: bool = False
    left_out: list = field(default_factory=list)
    hits: dict = field(default_factory=dict)  # tool number -> the H word of its definition (hits allowed)
    before_tool: tuple | None = None  # hits before the first tool selection (see _implied_tool)


def _preprocess(text: str) -> _Pre:
    """Prepare the text for gerbonara.

    Turns each ``G85`` slot into the rout it stands for; removes mismatching Allegro tool comments; strips
    feed/speed parameters from tool definitions (gerbonara cannot parse them
    without a number format and they do not affect the holes); in files
    without an ``M48`` header (PADS) makes an in-body tool definition also
    select that tool, as those files intend; renumbers a header-defined ``T0``;
    skips ``R,H``-style resets and lone ``/``; removes ``( ... )`` comments,
    moves a ``;`` comment after a statement onto a line of its own, and closes
    up blanks inside statements.  Also collects the digit strings of the
    coordinates without a decimal point, for the zero-suppression evidence.
    """
    out: list[str] = []
    where: list[int] = []
    n_g85 = 0
    skipped = 0
    plated = {}
    src = text.splitlines()
    headerless = not any(ln.strip() in ("M48", "%M48") for ln in src[:200])
    # a T0 defined in the header is a drill: give it a free number for gerbonara
    defined = set()
    t0 = False
    for ln in src[:2000]:
        s = ln.strip()
        m = re.match(r"^T(\d+)C[\d.]", s)
        if m:
            defined.add(int(m[1]))
            if int(m[1]) == 0:
                t0 = True
        if s in ("%", "M95") and defined:
            break
    t0_index = (max(defined) + 1 if defined else 1) if t0 else None
    digits: list[str] = []
    hits: dict = {}

    def emit(line, no):
        out.append(line)
        where.append(no)

    for no, ln in enumerate(src, start=1):
        s = ln.strip()
        if not s:
            continue
        if not s.startswith(";"):
            if "(" in s:
                s = _PAREN.sub("", s).strip()
                if not s:
                    skipped += 1
                    continue
            if ";" in s:
                s, _, comment = s.partition(";")
                s = s.strip()
                emit(";" + comment, no)
                if not s:
                    continue
            if s.startswith("/"):
                s = s[1:].strip()  # block delete: off, so the block is executed
                if not s:
                    skipped += 1
                    continue
            if _RESET.match(s):
                skipped += 1
                continue
            if (" " in s or "\t" in s) and _SQUEEZE.match(s):
                s = re.sub(r"\s+", "", s)
            if t0_index is not None:
                s = _T0_DEF.sub(f"T{t0_index}", s)
                s = _T0_SEL.sub(f"T{t0_index}", s)
            if s[0] in "XYGR":
                digits.extend(_NUM.findall(s))
        if "G85" in s and _G85.match(s):
            n_g85 += 1
            start, _, end = s.partition("G85")
            for part in (f"G00{start}", "M15", f"G01{end}", "M16", "G05"):
                emit(part, no)
            continue
        if s.startswith(";") and "Holesize" in s:
            m = _ALLEGRO_TOOLDEF.match(s)
            if m and int(m["i1"]) != int(m["i2"]):
                plated[int(m["i1"])] = m["plated"] in ("PLATED", "OPTIONAL")
                continue
        m = _TOOLDEF_FS.match(s)
        if m:
            h = re.search(r"H(\d+)", m[2])
            if h and int(h[1]) > 0:
                hits[int(re.match(r"T(\d+)", m[1])[1])] = int(h[1])
            emit(m[1], no)
            if headerless:
                emit(re.match(r"T\d+", m[1])[0], no)
            continue
        emit(s, no)
    long = [d for d in digits if len(d) >= 2 and d.strip("0")]
    lead0 = sum(d[0] == "0" for d in long) / len(long) if long else 0.0
    trail0 = sum(d[-1] == "0" for d in long) / len(long) if long else 0.0
    lengths = np.fromiter((len(d) for d in digits), dtype=np.int64, count=len(digits))
    before = _implied_tool(out, where, headerless)
    return _Pre(
        "\n".join(out), where, n_g85, plated, t0_index, skipped, lengths, lead0, trail0, before_tool=before, hits=hits
    )


_UNIT_STATEMENT = re.compile(r"^(M71|M72|METRIC|INCH)\b")


def _unit_ranges(pre: _Pre) -> list | None:
    """``[(first hole, end hole, units), ...]`` when the body switches units (M71/M72, METRIC/INCH), else None."""
    lines = pre.text.split("\n")
    body = not any(ln in ("M48", "%M48") for ln in lines[:200])
    header = False  # inside M48 .. % (or M95)
    unit = None
    ranges: list = []
    start = holes = 0
    switched = False
    for s in lines:
        m = _UNIT_STATEMENT.match(s)
        if m:
            new = "mm" if m[1] in ("M71", "METRIC") else "inch"
            if body and new != unit:
                switched = True
                if holes > start:
                    ranges.append((start, holes, unit))
                start = holes
            unit = new
            continue
        if not body:
            if s in ("M48", "%M48"):
                header = True
            elif header and s in ("%", "M95"):
                body = True
            continue
        if _HIT.match(s):
            holes += 1
    if not switched:
        return None
    if holes > start:
        ranges.append((start, holes, unit))
    return ranges


_HIT = re.compile(r"^[XY][-+]?[\d.]")
_TOOL_SELECT = re.compile(r"^T(\d+)(?=$|C|[XYM])")


def _implied_tool(out: list, where: list, headerless: bool) -> tuple | None:
    """Hits before the body's first tool selection: ``(first line, count, tools defined, implied tool)``.

    gerbonara drops such hits.  When the header defines exactly one tool, a
    selection of it is put before them (in ``out`` and ``where``, in place) and
    the implied tool is returned; with several tools (or none) it is None and
    the caller refuses the file.  None when every hit follows a selection.
    """
    defined: list[int] = []
    body = headerless
    header = False  # inside M48 .. % (or M95)
    first = None
    count = 0
    for i, s in enumerate(out):
        if not body:
            m = re.match(r"^T(\d+)C[\d.]", s)
            if m and int(m[1]) not in defined:
                defined.append(int(m[1]))
            if s in ("M48", "%M48"):
                header = True
            elif header and s in ("%", "M95"):
                body = True
            continue
        if s.startswith(";"):
            continue
        if _TOOL_SELECT.match(s):
            break
        if _HIT.match(s):
            if first is None:
                first = i
            count += 1
    if first is None:
        return None
    line = where[first]
    if len(defined) == 1:
        out.insert(first, f"T{defined[0]}")
        where.insert(first, line)
        return (line, count, defined, defined[0])
    return (line, count, defined, None)
