"""Excellon drill files, read with gerbonara, made safe for planning.

:func:`read_excellon_text` turns the text of an Excellon file into a
:class:`~coverplan.io.read.points.PointSet` in mm, with one tool per drill
diameter.  It wraps :class:`gerbonara.excellon.ExcellonParser` and adds what
real files need, so that a file is either read with the right count and scale
or refused with one line that names the overrides which read it right:

* **Overrides** ``units``, ``number_format`` and ``zeros`` for files that do
  not state them.  They win over anything the file (or a side file) says.
  ``zeros`` names the zeros the *file suppresses* (gerbonara's convention):
  ``"leading"`` for Excellon ``TZ`` files, ``"trailing"`` for ``LZ``.
* **Allegro side files**: ``nc_param.txt`` or ``ncdrill.log`` next to the drill
  file, also under a renamed form sharing the drill file's prefix
  (``board-nc_param.txt`` beside ``board-NCDRILL.drl``), give the number
  format, units and zero suppression (and the log the tool table).
* **Allegro default format**: an Allegro file (``;HEADER:`` / ``Holesize``
  comments) in inch with no number format anywhere is read as 2.5, Allegro's
  default, instead of gerbonara's implicit 2.4 (which makes boards 10x too
  large).
* **Tool T0**: a ``T0`` (``T00``) defined in the header is a real drill; gerbonara
  takes every ``T0`` for "unload the tool" and would drop the holes drilled
  with it, so such a tool is renumbered before parsing and named ``T00`` again.
* **Statements real files carry**: ``R,H`` / ``R,C`` / ``R,T`` (reset counters),
  a lone ``/`` (block delete) or a ``/`` before a statement, blanks inside a
  statement (``X-001000 Y030000``), ``;`` comments after a statement and
  ``( ... )`` comments anywhere are read or skipped on purpose.
* **Slots**: a ``G85`` drilled slot (``X..Y..G85X..Y..``, which gerbonara
  rejects) is handed to gerbonara as the rout it stands for (``G00``, ``M15``,
  ``G01``, ``M16``, ``G05``); rout-mode paths of straight ``G01`` segments
  (KiCad's oval holes) are read as they are.  Each slot becomes a row of
  drilled hits along its centre line (:func:`slot_hits`: the pitch leaves a
  cusp of at most ``slot_cusp`` mm between neighbouring hits, a hit at both
  ends), appended after the holes; ``PointSet.slots`` lists each slot's hits
  in drilling order.  A zero-length slot is one hole.  Rout arcs
  (``G02``/``G03``) are refused naming the file and line, or left out with
  ``skip_routes`` (``meta["left_out"]``).  A file of routs only (an Allegro
  ``.rou`` route file) is refused as such.
* **Gerber files** given as drill files are refused as Gerber files.
* **Allegro** ``;Tnn Holesize k.`` **comments** whose two tool numbers differ
  (which gerbonara rejects) are removed; their plated flag is kept for tool
  ``Tnn``.
* **Plausibility check**: a board larger than 1.5 m or smaller than 1 mm, more
  than half of the holes overlapping their nearest neighbour (closer than the
  sum of their radii; a correctly read board stays far below), holes outside
  the board outline of a Gerber outline file beside the drill file, or digits
  that contradict the zero suppression read (``X01095`` keeps leading zeros, so
  trailing zeros are suppressed) mean a likely wrong reading.  Such a file is
  refused with one line naming the overrides that read it plausibly: they are
  found by re-reading the file with the other units, zero suppressions and
  number formats, and only a tried reading is suggested.
* **Guesses said**: ``meta["guessed"]`` tells, in one line, which of the units,
  number format and zero suppression were not stated by the file, a side file
  or an override (the CLI prints it even with ``--quiet``).
* Any exception from gerbonara becomes a one-line
  :class:`~coverplan.machine.InputError` naming the file and line.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.resources import MAX_COORD

__all__ = [
    "read_excellon_text",
    "slot_hits",
    "slot_pitch",
    "DEFAULT_SLOT_CUSP",
    "parse_number_format",
    "overlap_fraction",
    "sniff_kind",
    "MAX_BOARD_MM",
    "MIN_BOARD_MM",
    "MAX_OVERLAP",
]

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
_KICAD_FUNCTION = re.compile(r"TF\.FileFunction,(NonPlated|Plated)", re.IGNORECASE)
_SIDE_NAMES = ("nc_param.txt", "ncdrill.log")
_T0_DEF = re.compile(r"^T0+(?=C[\d.])")
_T0_SEL = re.compile(r"^T0+(?=$|[XYM])")
_RESET = re.compile(r"^R,[A-Z]+$")
_PAREN = re.compile(r"\([^()]*\)")
_SQUEEZE = re.compile(r"^[XYGTMR][-+\d.\sXYGTMRAIJCFSZ]*$")
_NUM = re.compile(r"[XY][-+]?(\d+)(?![\d.])")
_GERBER = re.compile(
    r"^%(?:FS[LT][AI]|MO(?:IN|MM)|ADD\d|TF\.|LP[DC]|IP(?:POS|NEG))|^G04\b.*\*$|^[XYD].*D0?[123]\*$", re.MULTILINE
)
_OUTLINE_PATTERNS = ("edge_cuts", "edge.cuts", ".gko", ".gm1", ".gml", "outline", ".oln", "-edge")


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


def parse_number_format(value, source: str = "number format") -> tuple[int, int]:
    """Parse a number format override.

    Parameters
    ----------
    value : str or tuple of int
        ``"2.5"``, ``"2:5"`` or ``(2, 5)``: integer and decimal digits.
    source : str
        Name used in the error message.

    Returns
    -------
    tuple of int
        ``(integer_digits, decimal_digits)``.

    Raises
    ------
    InputError
        If the value is not two digit counts within Excellon's limits (6.7).
    """
    if isinstance(value, str):
        m = re.fullmatch(r"\s*(\d+)\s*[.:]\s*(\d+)\s*", value)
        if not m:
            raise InputError(f"{source} must look like 2.5 (integer.decimal digits), got {value!r}")
        a, b = int(m[1]), int(m[2])
    else:
        try:
            a, b = value
            if isinstance(a, bool) or isinstance(b, bool) or int(a) != a or int(b) != b:
                raise ValueError
            a, b = int(a), int(b)
        except (TypeError, ValueError):
            raise InputError(f"{source} must be (integer_digits, decimal_digits), got {value!r}") from None
    if not (0 <= a <= 6 and 0 <= b <= 7 and a + b >= 1):
        raise InputError(f"{source} {a}.{b} is out of range (at most 6 integer and 7 decimal digits)")
    return a, b


def _norm_units(units):
    if units is None:
        return None
    u = str(units).strip().lower()
    if u in ("mm", "metric", "millimeter", "millimeters", "millimetre"):
        return "mm"
    if u in ("inch", "in", "inches", "english", "imperial"):
        return "inch"
    raise InputError(f"units must be 'mm' or 'inch', got {units!r}")


def _norm_zeros(zeros):
    if zeros is None:
        return None
    z = str(zeros).strip().lower()
    if z in ("leading", "trailing"):
        return z
    raise InputError(f"zeros must be 'leading' or 'trailing' (the zeros the file suppresses), got {zeros!r}")


def _side_files(path: Path) -> list[Path]:
    """Allegro parameter files beside ``path``: exact names, then renamed ones."""
    d = path.parent
    found = []
    for name in _SIDE_NAMES:
        if (d / name).is_file():
            found.append(d / name)
    if found:
        return found
    stem = path.name.lower()
    best: dict[str, tuple[int, Path]] = {}
    try:
        entries = list(d.iterdir())
    except OSError:
        return []
    for f in entries:
        low = f.name.lower()
        for name in _SIDE_NAMES:
            if low.endswith(name) and low != name and f.is_file():
                prefix = low[: -len(name)].rstrip("-_. ")
                if prefix and stem.startswith(prefix):
                    if name not in best or len(prefix) > best[name][0]:
                        best[name] = (len(prefix), f)
    return [best[n][1] for n in _SIDE_NAMES if n in best]


def _tracked_settings(base, forced: dict):
    """A gerbonara FileSettings that keeps the ``forced`` fields and logs what the file sets.

    ``_log`` maps ``unit``, ``zeros`` and ``number_format`` to the values the
    parser assigned while reading (after :attr:`_armed` is set);
    ``_implicit`` is set by the parser's warning about gerbonara's implicit
    2.4 format, so an assignment made right after it is known as a guess.
    """
    from gerbonara.cam import FileSettings

    class _Tracked(FileSettings):
        def __setattr__(self, name, value):
            if name in forced:
                value = forced[name]
            if name in ("unit", "zeros", "number_format") and self.__dict__.get("_armed"):
                implicit = name == "number_format" and self.__dict__.get("_implicit", False)
                self.__dict__["_log"].setdefault(name, []).append((value, implicit))
                self.__dict__["_implicit"] = False
            super().__setattr__(name, value)

    s = _Tracked()
    s.__dict__["_log"] = {}
    s.__dict__["_armed"] = False
    if base is not None:
        for k in ("notation", "unit", "zeros", "number_format"):
            setattr(s, k, getattr(base, k))
    else:
        s.number_format = (None, None)
        s.zeros = "leading"
    for k, v in forced.items():
        setattr(s, k, v)
    s.__dict__["_armed"] = True
    return s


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


class _NoFormat(InputError):
    """Coordinates without a decimal point and no number format anywhere."""


class _NoUnits(InputError):
    """The file states no units."""


def _count_routs(objects) -> int:
    """Number of routed slots: chains of connected Line/Arc objects."""
    from gerbonara.graphic_objects import Flash

    n = 0
    prev_end = None
    for o in objects:
        if isinstance(o, Flash):
            prev_end = None
            continue
        start = (getattr(o, "x1", None), getattr(o, "y1", None))
        if prev_end is None or start != prev_end:
            n += 1
        prev_end = (getattr(o, "x2", None), getattr(o, "y2", None))
    return n


class _Objects(list):
    """gerbonara's object list, also noting the line of the text each object came from (``lines``)."""

    def __init__(self, parser):
        super().__init__()
        self.parser = parser
        self.lines: list[int] = []

    def append(self, obj):
        super().append(obj)
        self.lines.append(int(self.parser.lineno or 0))


def _parse(path, pre: _Pre, settings, external_tools):
    from gerbonara.excellon import ExcellonParser

    parser = ExcellonParser(settings, external_tools=external_tools)
    parser.objects = _Objects(parser)
    original_warn = parser.warn

    def warn(msg):
        if "implicit number format" in msg:
            settings.__dict__["_implicit"] = True
        original_warn(msg)

    parser.warn = warn
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            parser.do_parse(pre.text, filename=str(path))
        except Exception as e:  # gerbonara raises many kinds; never let one escape
            raise _parse_error(path, parser, e, pre.where) from None
    msgs = [str(w.message) for w in caught]
    return parser, msgs


def _parse_error(path, parser, e, where_map=()) -> InputError:
    cause = e.__cause__ if e.__cause__ is not None else e
    if isinstance(cause, ValueError) and cause.args and cause.args[0] == "Unknown excellon statement:":
        detail = "unknown Excellon statement"
    else:
        detail = " ".join(str(cause).split()) or type(cause).__name__
    line = getattr(parser, "line", None)
    lineno = getattr(parser, "lineno", None)
    if lineno and 0 < lineno <= len(where_map):
        lineno = where_map[lineno - 1]
    where = f"{path}:{lineno}" if lineno else f"{path}"
    shown = ""
    if line:
        shown = f" {line[:60]!r}:"
    if "No number format set" in detail:
        return _NoFormat(
            f"{where}:{shown} the file gives no number format for coordinates without a decimal point"
            " (and no nc_param.txt / ncdrill.log is beside it)"
        )
    if "unary -" in detail or "NoneType" in detail:
        detail = "unsupported statement or number syntax (gerbonara: " + detail[:80] + ")"
    if len(detail) > 160:
        detail = detail[:157] + "..."
    return InputError(f"{where}: cannot read Excellon file:{shown} {detail}")


@dataclass
class _Side:
    base: object = None
    external_tools: dict | None = None
    used: str | None = None


def _side_settings(path: Path) -> _Side:
    from gerbonara.excellon import parse_allegro_logfile, parse_allegro_ncparam

    side = _Side()
    for sf in _side_files(path):
        try:
            side_text = sf.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        try:
            s = parse_allegro_ncparam(side_text)
        except Exception as e:
            raise InputError(f"{sf}: cannot read Allegro parameter file: {e}") from None
        if side.base is None and s.number_format != (None, None) and None not in s.number_format:
            side.base = s
            side.used = str(sf)
        if sf.name.lower().endswith("ncdrill.log") and side.external_tools is None:
            try:
                side.external_tools = parse_allegro_logfile(side_text) or None
            except Exception:
                side.external_tools = None
    return side


@dataclass
class _Reading:
    """One reading of the file under given settings."""

    xy: np.ndarray
    tool: np.ndarray
    tools: list
    units: str | None
    number_format: tuple | None
    zeros: str | None
    fixed: bool
    sources: dict
    n_g85: int
    n_routs: int
    generator: str | None
    msgs: list
    notes: list
    routs: _Routs | None = None
    slot_tool: np.ndarray | None = None

    @property
    def side(self) -> float:
        return float((self.xy.max(axis=0) - self.xy.min(axis=0)).max()) if len(self.xy) else 0.0

    def size_text(self) -> str:
        if not len(self.xy):
            return "0 x 0 mm"
        ext = self.xy.max(axis=0) - self.xy.min(axis=0)
        return f"{ext[0]:.4g} x {ext[1]:.4g} mm"

    def diameters(self) -> np.ndarray:
        d = np.array([t["diameter"] if t["diameter"] is not None else np.nan for t in self.tools], dtype=float)
        return d[self.tool] if len(self.tools) else np.full(len(self.xy), np.nan)

    def settings_text(self) -> str:
        parts = [self.units or "no units"]
        if self.fixed:
            nf = self.number_format
            parts.append(f"number format {nf[0]}.{nf[1]}" if nf else "no number format")
            parts.append(f"{self.zeros} zeros suppressed")
        return ", ".join(parts)


def _read_once(path: Path, pre: _Pre, side: _Side, forced: dict, *, allegro_default=True) -> _Reading:
    """Parse once with ``forced`` settings (gerbonara names) and build the holes in mm."""
    from gerbonara.graphic_objects import Flash
    from gerbonara.utils import MM, Inch

    settings = _tracked_settings(side.base, forced)
    parser, msgs = _parse(path, pre, settings, side.external_tools)
    sources = _setting_sources(forced, settings.__dict__["_log"], side)
    st = parser.settings
    if allegro_default and _allegro_default_applies(sources, parser):
        r = _read_once(path, pre, side, {**forced, "number_format": (2, 5)}, allegro_default=False)
        r.sources["number_format"] = "Allegro default 2.5 (no format in the file)"
        r.notes.append("no number format in the file: read as Allegro's default 2.5")
        return r

    objs = parser.objects
    flashes = [o for o in objs if isinstance(o, Flash)]
    n_routs = _count_routs(objs)
    routs = _read_routs(path, pre, parser)
    if not flashes and not routs.carriers:
        raise _no_holes_error(path, pre, n_routs)
    xy = _hole_coordinates(path, flashes)
    tools, tool = _tool_table(pre, side, parser, flashes + routs.carriers)
    tool, slot_tool = tool[: len(flashes)], tool[len(flashes) :]
    fmt_now = st.number_format
    return _Reading(
        xy=xy,
        tool=tool,
        tools=tools,
        units="mm" if st.unit == MM else ("inch" if st.unit == Inch else None),
        number_format=tuple(fmt_now) if fmt_now and None not in fmt_now else None,
        zeros=st.zeros,
        fixed=bool(st._file_has_fixed_width_coordinates),
        sources=sources,
        n_g85=pre.n_g85,
        n_routs=n_routs,
        generator=parser.generator_hints[0] if parser.generator_hints else None,
        msgs=msgs,
        notes=[],
        routs=routs,
        slot_tool=slot_tool,
    )


# statements that end a rout path: tool up or down, a rapid move, drill mode, a tool change, the end
_ROUT_BREAK = re.compile(r"^(?:M1[5-7]|G0[05]|T\d|M30|M00)")


def slot_pitch(diameter: float, cusp: float) -> float:
    """Largest distance of two neighbouring hits of a drill of ``diameter`` mm leaving a cusp of ``cusp`` mm.

    Two circles of radius ``r`` whose centres are ``p`` apart leave, on the
    edge of the slot they cut, a cusp of height ``h`` with
    ``p = 2 * sqrt(2*r*h - h**2)``; ``h`` is at most ``r`` (then ``p = 2r``).
    """
    r = 0.5 * float(diameter)
    h = min(float(cusp), r)
    return 2.0 * math.sqrt(max(2.0 * r * h - h * h, 0.0))


def slot_hits(vertices, diameter: float, cusp: float = DEFAULT_SLOT_CUSP) -> np.ndarray:
    """The drilled hits of a slot along the polyline ``vertices`` (mm), in drilling order.

    Each straight segment gets a hit at both ends and equally spaced hits in
    between, at most :func:`slot_pitch` apart; segments share their common
    vertex.  A slot of length 0 is one hit.

    Returns
    -------
    numpy.ndarray
        ``(m, 2)`` float64 hit centres.
    """
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 2)
    p = slot_pitch(diameter, cusp)
    out = [v[0]]
    for a, b in zip(v[:-1], v[1:], strict=True):
        length = float(np.hypot(*(b - a)))
        if length <= 1e-9:
            continue
        n = max(1, math.ceil(length / p - 1e-9))
        f = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        out.extend(a + f * (b - a))
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)


class _Carrier:
    """Stands for a slot hit in the tool table: the tool it is drilled with."""

    __slots__ = ("tool",)

    def __init__(self, tool):
        self.tool = tool


@dataclass
class _Routs:
    """The slots of a file as hits: coordinates in mm, their tools, the slots' hit indices, what was left out."""

    xy: np.ndarray
    carriers: list
    slots: list
    left_out: list
    notes: list


def _tool_label(parser, tool) -> str:
    for num, t in parser.tools.items():
        if t is tool:
            return f"T{num:02d}"
    return "a tool"


_ARC = re.compile(r"^G0[23](?:[XYAIJ]|$)")


def _take_out_arcs(path, pre: _Pre) -> None:
    """Refuse, or with ``pre.skip_routes`` take out, the rout paths (``M15`` .. ``M16``) that hold an arc.

    An arc (``G02``/``G03``) cannot be drilled as a row of hits.  A path left
    out keeps its ``G00`` (the position) and loses its plunge and cuts;
    ``pre.left_out`` gets one line naming it.
    """
    lines = pre.text.split("\n")
    drop = np.zeros(len(lines), dtype=bool)
    tool, start, arc = None, None, None
    for i, ln in enumerate(lines):
        if re.match(r"^T\d+$", ln):
            tool = ln
        if ln == "M15":
            start, arc = i, None
        elif ln in ("M16", "M17", "G05") or ln.startswith("G00"):
            if start is not None and arc is not None:
                drop[start:i] = True
            start, arc = None, None
        elif start is not None and arc is None and _ARC.match(ln):
            arc = i
            what = f"{path}:{pre.where[i]}: a rout arc (G02/G03) with {tool or 'the tool'}"
            if not pre.skip_routes:
                raise InputError(f"{what} cannot be drilled as hits; give --skip-routes to leave such routs out")
            pre.left_out.append(f"{what} (the rout from line {pre.where[start]}): left out")
    if start is not None and arc is not None:
        drop[start:] = True
    if drop.any():
        keep = np.flatnonzero(~drop)
        pre.text = "\n".join(lines[i] for i in keep)
        pre.where = [pre.where[i] for i in keep]


def _read_routs(path, pre: _Pre, parser) -> _Routs:
    """The rout paths gerbonara read (``G85`` slots and ``M15``/``M16`` routs) as rows of drilled hits.

    Consecutive connected segments of one tool, with no tool lift, rapid move
    or tool change between them, are one path.  A path with an arc is
    refused (or left out with ``pre.skip_routes``); so is one whose tool has
    no diameter.
    """
    from gerbonara.graphic_objects import Arc, Flash, Line
    from gerbonara.utils import MM

    objs = parser.objects
    lines = getattr(objs, "lines", None) or [0] * len(objs)
    text_lines = pre.text.splitlines()
    brk = np.zeros(len(text_lines) + 2, dtype=np.int64)
    for i, ln in enumerate(text_lines, start=1):
        if _ROUT_BREAK.match(ln):
            brk[i] = 1
    cum = np.cumsum(brk)
    chains: list[list] = []
    prev, prev_line = None, 0
    for o, ln in zip(objs, lines, strict=False):
        if not isinstance(o, (Line, Arc)):
            prev = None if isinstance(o, Flash) else prev
            continue
        joined = (
            prev is not None
            and o.aperture is prev.aperture
            and (o.x1, o.y1) == (prev.x2, prev.y2)
            and cum[max(ln - 1, 0)] - cum[prev_line] == 0
        )
        if joined:
            chains[-1].append((o, ln))
        else:
            chains.append([(o, ln)])
        prev, prev_line = o, ln

    def where(ln):
        return f"{path}:{pre.where[ln - 1]}" if 0 < ln <= len(pre.where) else f"{path}"

    xy, carriers, slots, left_out, notes = [], [], [], list(pre.left_out), []
    for chain in chains:
        first, ln0 = chain[0]
        tool = first.aperture
        label = _tool_label(parser, tool)
        arc = next(((o, ln) for o, ln in chain if isinstance(o, Arc)), None)
        if arc is not None:
            what = f"{where(arc[1])}: a rout arc (G02/G03) with {label}"
            if not pre.skip_routes:
                raise InputError(f"{what} cannot be drilled as hits; give --skip-routes to leave such routs out")
            left_out.append(f"{what}: left out")
            continue
        if first.unit is None:
            raise _NoUnits(f"{path}: the Excellon file does not state its units (no INCH / METRIC / M71 / M72)")
        dia = getattr(tool, "diameter", None)
        if dia is not None:
            dia = float(MM(dia, tool.unit if tool.unit is not None else parser.settings.unit))
        if dia is None or not math.isfinite(dia) or dia <= 0:
            raise InputError(
                f"{where(ln0)}: a slot drilled with {label}, which has no diameter: its hits cannot be spaced"
            )
        verts = [(MM(first.x1, first.unit), MM(first.y1, first.unit))]
        verts += [(MM(o.x2, o.unit), MM(o.y2, o.unit)) for o, _ in chain]
        hits = slot_hits(verts, dia, pre.slot_cusp)
        if not np.isfinite(hits).all() or (np.abs(hits) > MAX_COORD).any():
            raise InputError(f"{where(ln0)}: slot coordinates beyond +-{MAX_COORD:g} mm")
        start = sum(len(h) for h in xy)
        xy.append(hits)
        carriers.extend(_Carrier(tool) for _ in range(len(hits)))
        if len(hits) == 1:
            notes.append(
                f"{where(ln0)}: a zero-length slot ({label} at {hits[0, 0]:.4f}, {hits[0, 1]:.4f}) is drilled as one hole"
            )
        else:
            slots.append(list(range(start, start + len(hits))))
    arr = np.vstack(xy) if xy else np.zeros((0, 2), dtype=np.float64)
    return _Routs(arr, carriers, slots, left_out, notes)


def _setting_sources(forced: dict, log: dict, side: _Side) -> dict:
    """Where each of ``units``, ``number_format`` and ``zeros`` came from.

    An override, the file (a value the parser set, not gerbonara's implicit
    2.4), the side file, gerbonara's implicit 2.4, or a default.
    """
    base = side.base
    sources = {}
    for key, name in (("unit", "units"), ("number_format", "number_format"), ("zeros", "zeros")):
        if key in forced:
            sources[name] = "override"
        elif log.get(key) and not log[key][-1][1]:
            sources[name] = "file"
        elif base is not None and getattr(base, key, None) is not None:
            sources[name] = f"side file {Path(side.used).name}" if side.used else "side file"
        elif log.get(key):
            sources[name] = "implicit 2.4 (bare INCH, no format in the file)"
        else:
            sources[name] = "default"
    return sources


def _allegro_default_applies(sources: dict, parser) -> bool:
    """An Allegro file in inch with fixed-width coordinates read with gerbonara's implicit 2.4 format."""
    from gerbonara.utils import Inch

    st = parser.settings
    return (
        sources["number_format"].startswith("implicit")
        and "allegro" in parser.generator_hints
        and st.unit == Inch
        and st._file_has_fixed_width_coordinates
    )


def _no_holes_error(path, pre: _Pre, n_routs: int) -> InputError:
    """The error for a file without drill hits: a route file, or a file of slots or nothing."""
    slots = pre.n_g85 + n_routs
    if n_routs and not pre.n_g85:
        return InputError(
            f"{path}: an Excellon route file ({n_routs} routed paths with M15/M16, no drill"
            " hits): it mills outlines and slots; give the drill file"
        )
    extra = f" (only {slots} routed slot(s), which are not drilled)" if slots else ""
    return InputError(f"{path}: no drill holes in the Excellon file{extra}")


def _hole_coordinates(path, flashes) -> np.ndarray:
    """(n, 2) hole coordinates in mm; refused without units, when not finite or beyond the machine's range."""
    from gerbonara.utils import MM

    if any(o.unit is None for o in flashes):
        raise _NoUnits(f"{path}: the Excellon file does not state its units (no INCH / METRIC / M71 / M72)")
    n = len(flashes)
    xy = np.empty((n, 2), dtype=np.float64)
    for k, o in enumerate(flashes):
        xy[k, 0] = MM(o.x, o.unit)
        xy[k, 1] = MM(o.y, o.unit)
    if not np.isfinite(xy).all():
        raise InputError(f"{path}: Excellon coordinates are not finite numbers")
    if (np.abs(xy) > MAX_COORD).any():
        raise InputError(f"{path}: Excellon coordinates beyond +-{MAX_COORD:g} mm")
    return xy


def _tool_table(pre: _Pre, side: _Side, parser, flashes) -> tuple[list, np.ndarray]:
    """The tools the holes use and each hole's tool index.

    Tools are ordered by their number (a renumbered ``T0`` first, tools
    without a number last, ties by first use); each has its name, its
    diameter in mm and whether it is plated (from the file, an Allegro
    tool comment or a KiCad file function), or None.
    """
    from gerbonara.utils import MM

    number_of = {}
    for idx, t in list((side.external_tools or {}).items()) + list(parser.tools.items()):
        number_of[id(t)] = idx
    kicad_plated = _kicad_plated(pre)
    keys = []
    seen = {}
    for o in flashes:
        t = o.tool
        if id(t) not in seen:
            seen[id(t)] = t
            keys.append(id(t))
    first = {k: j for j, k in enumerate(keys)}

    def order(k):
        num = number_of.get(k, 10**9)
        return (0 if num == pre.t0_index else 1, num, first[k])

    keys.sort(key=order)
    unit = parser.settings.unit
    tools = []
    index_of = {}
    for i, k in enumerate(keys):
        t = seen[k]
        num = number_of.get(k)
        dia = getattr(t, "diameter", None)
        if dia is not None:
            dia = float(MM(dia, t.unit if t.unit is not None else unit))
        plated = getattr(t, "plated", None)
        if plated is None and num is not None and num in pre.allegro_plated:
            plated = pre.allegro_plated[num]
        if plated is None and kicad_plated is not None:
            plated = kicad_plated
        tools.append({"index": i, "name": _tool_name(num, i, pre.t0_index), "diameter": dia, "plated": plated})
        if num is not None and num in pre.hits:
            tools[-1]["max_hits"] = pre.hits[num]
        index_of[k] = i
    tool = np.fromiter((index_of[id(o.tool)] for o in flashes), dtype=np.int64, count=len(flashes))
    return tools, tool


def _kicad_plated(pre: _Pre) -> bool | None:
    """Whether a KiCad file says its holes are plated (``TF.FileFunction``), or None."""
    m = _KICAD_FUNCTION.search(pre.text[:5000])
    return m[1].lower() == "plated" if m else None


def _tool_name(num: int | None, i: int, t0_index: int | None) -> str:
    """``Tnn`` of tool number ``num`` (``T00`` for the renumbered ``T0``), or of its place ``i`` without one."""
    if num is not None and num == t0_index:
        return "T00"
    return f"T{num:02d}" if num is not None else f"T{i + 1:02d}"


# ---------------------------------------------------------------------------
# plausibility
# ---------------------------------------------------------------------------


def overlap_fraction(xy, diameters) -> float:
    """Fraction of holes whose nearest neighbour is closer than the sum of both radii.

    Holes of unknown diameter (NaN) count with diameter 0.  A correctly read
    board of real drill files stays well below one half; read 10x too small,
    nearly every hole overlaps its neighbour.
    """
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


def _unit_obj(name):
    from gerbonara.utils import MM, Inch

    return MM if name == "mm" else Inch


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


def _stated_units(pre: _Pre, side: _Side) -> str | None:
    """The units the file (or its side file) states, read from the text."""
    from gerbonara.utils import MM, Inch

    if side.base is not None and side.base.unit in (MM, Inch):
        return "mm" if side.base.unit == MM else "inch"
    m = re.search(r"^(METRIC|M71|INCH|M72)\b", pre.text, re.MULTILINE)
    if m:
        return "mm" if m[1] in ("METRIC", "M71") else "inch"
    m = re.search(r"^;FORMAT=\{[^}]*/ (inch|metric|mm) /", pre.text, re.MULTILINE)
    if m:
        return "inch" if m[1] == "inch" else "mm"
    return None


def _forced(over: dict) -> dict:
    """Overrides (``unit`` "mm"/"inch", ``number_format``, ``zeros``) in gerbonara's terms."""
    f = {}
    if over.get("unit") is not None:
        f["unit"] = _unit_obj(over["unit"])
    if over.get("number_format") is not None:
        f["number_format"] = tuple(over["number_format"])
    if over.get("zeros") is not None:
        f["zeros"] = over["zeros"]
    return f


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


def read_excellon_text(
    path, text: str, *, units=None, number_format=None, zeros=None, slot_cusp=None, skip_routes=False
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
    from coverplan.io.read.pointset import PointSet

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
    pre.slot_cusp = _cusp(slot_cusp)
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


def _cusp(value) -> float:
    """The slot cusp height in mm (default :data:`DEFAULT_SLOT_CUSP`); InputError unless a number > 0."""
    if value is None:
        return DEFAULT_SLOT_CUSP
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise InputError(f"slot cusp must be a number of mm, got {value!r}") from None
    if not math.isfinite(h) or h <= 0:
        raise InputError(f"slot cusp must be a finite number of mm > 0, got {value!r}")
    return h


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
