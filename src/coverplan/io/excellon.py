"""Excellon drill files, read with gerbonara, made safe for planning.

:func:`read_excellon_text` turns the text of an Excellon file into a
:class:`~coverplan.io.points.PointSet` in mm, with one tool per drill
diameter.  It wraps :class:`gerbonara.excellon.ExcellonParser` and adds what
real files need:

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
* **Routed slots**: ``G85`` canned slots (which gerbonara rejects) are removed
  before parsing and counted; ``G00``/``G01`` routs parsed by gerbonara are
  counted too.  Both go into ``meta["slots"]`` and are not drilled.
* **Allegro** ``;Tnn Holesize k.`` **comments** whose two tool numbers differ
  (which gerbonara rejects) are removed; their plated flag is kept for tool
  ``Tnn``.
* **Sanity check**: a board larger than 1.5 m or smaller than 1 mm is refused
  with a message naming the likely cause (the number format) and the override
  to use, with the size it would give.
* Any exception from gerbonara becomes a one-line
  :class:`~coverplan.machine.InputError` naming the file and line.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from coverplan.machine import MAX_COORD, InputError

__all__ = ["read_excellon_text", "read_excellon", "parse_number_format", "MAX_BOARD_MM", "MIN_BOARD_MM"]

#: Largest plausible board (or panel) side, mm.
MAX_BOARD_MM = 1500.0
#: Smallest plausible board side, mm (checked when there are at least 2 holes).
MIN_BOARD_MM = 1.0

_G85 = re.compile(r"^[XY][-+]?[\d.]*.*G85.*$")
_ALLEGRO_TOOLDEF = re.compile(
    r"^;\s*T(?P<i1>\d+)\s+Holesize\s+(?P<i2>\d+)\.\s*=\s*(?P<dia>[\d/.]+).*?"
    r"(?P<plated>NON_PLATED|PLATED|OPTIONAL)\s+(?P<unit>MILS|MM)\b"
)
# tool definition with feed/speed parameters in implied-decimal form (PADS: T1C.015F095S3)
_TOOLDEF_FS = re.compile(r"^(T\d+C[\d.]+)((?:[FSBHZ]\d+)+)\s*$")
_KICAD_FUNCTION = re.compile(r"TF\.FileFunction,(NonPlated|Plated)", re.IGNORECASE)
_SIDE_NAMES = ("nc_param.txt", "ncdrill.log")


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
            raise InputError(
                f"{source} must be (integer_digits, decimal_digits), got {value!r}"
            ) from None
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


def _forced_settings(base, forced: dict):
    """A gerbonara FileSettings whose ``forced`` fields cannot be changed by the file."""
    from gerbonara.cam import FileSettings

    class _Forced(FileSettings):
        def __setattr__(self, name, value):
            if name in forced:
                value = forced[name]
            super().__setattr__(name, value)

    s = _Forced()
    if base is not None:
        for k in ("notation", "unit", "zeros", "number_format"):
            setattr(s, k, getattr(base, k))
    else:
        s.number_format = (None, None)
        s.zeros = "leading"
    for k, v in forced.items():
        setattr(s, k, v)
    return s


def _preprocess(text: str):
    """Remove G85 slot lines and mismatching Allegro tool comments.

    Also strips feed/speed parameters from tool definitions (gerbonara cannot
    parse them without a number format and they do not affect the holes) and,
    in files without an ``M48`` header (PADS), makes an in-body tool
    definition also select that tool, as those files intend.

    Returns
    -------
    text : str
        The cleaned text.
    lines : list of int
        Original (1-based) line number of every line of the cleaned text.
    n_g85 : int
        Number of G85 slots removed.
    allegro_plated : dict
        Tool number -> plated flag from removed Allegro comments.
    """
    out = []
    where = []
    n_g85 = 0
    plated = {}
    src = text.splitlines()
    headerless = not any(ln.strip() in ("M48", "%M48") for ln in src[:200])
    for no, ln in enumerate(src, start=1):
        s = ln.strip()
        if "G85" in s and _G85.match(s):
            n_g85 += 1
            continue
        if s.startswith(";") and "Holesize" in s:
            m = _ALLEGRO_TOOLDEF.match(s)
            if m and int(m["i1"]) != int(m["i2"]):
                plated[int(m["i1"])] = m["plated"] in ("PLATED", "OPTIONAL")
                continue
        m = _TOOLDEF_FS.match(s)
        if m:
            out.append(m[1])
            where.append(no)
            if headerless:
                out.append(re.match(r"T\d+", m[1])[0])
                where.append(no)
            continue
        out.append(ln)
        where.append(no)
    return "\n".join(out), where, n_g85, plated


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


def _parse(path, text, where, settings, external_tools):
    from gerbonara.excellon import ExcellonParser

    parser = ExcellonParser(settings, external_tools=external_tools)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            parser.do_parse(text, filename=str(path))
        except Exception as e:  # gerbonara raises many kinds; never let one escape
            raise _parse_error(path, parser, e, where) from None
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
        return InputError(
            f"{where}:{shown} the file gives no number format for coordinates without a decimal point"
            " (and no nc_param.txt / ncdrill.log is beside it); give it with --number-format I.D"
            " (e.g. 2.4 or 2.5 for inch, 3.3 for mm), and --units mm|inch and --zeros leading|trailing"
            " if the file does not say"
        )
    if "unary -" in detail or "NoneType" in detail:
        detail = "unsupported statement or number syntax (gerbonara: " + detail[:80] + ")"
    if len(detail) > 160:
        detail = detail[:157] + "..."
    return InputError(f"{where}: cannot read Excellon file:{shown} {detail}")


def read_excellon_text(path, text: str, *, units=None, number_format=None, zeros=None):
    """Read the text of an Excellon file into a PointSet in mm.

    Parameters
    ----------
    path : str or pathlib.Path
        The file's path: used in messages and to find Allegro side files.
    text : str
        The file's content.
    units : {None, "mm", "inch"}
        Override the units.
    number_format : str or tuple of int, optional
        Override the number format, ``"2.5"`` or ``(2, 5)``.
    zeros : {None, "leading", "trailing"}
        Override which zeros the file suppresses.

    Returns
    -------
    coverplan.io.points.PointSet
        ``fmt="excellon"``; ``meta`` has ``slots`` (routed slots, not
        drilled), ``units``, ``number_format``, ``zeros``,
        ``number_format_source``, ``side_file``, ``generator`` and
        ``warnings``.

    Raises
    ------
    InputError
        If gerbonara cannot read the file, it has no holes, or the board size
        is implausible.
    """
    from gerbonara.excellon import parse_allegro_logfile, parse_allegro_ncparam
    from gerbonara.graphic_objects import Flash
    from gerbonara.utils import MM, Inch

    from coverplan.io.points import PointSet

    path = Path(path)
    u = _norm_units(units)
    z = _norm_zeros(zeros)
    nf = parse_number_format(number_format) if number_format is not None else None

    cleaned, where, n_g85, allegro_plated = _preprocess(text)

    base = None
    external_tools = None
    side_used = None
    nf_source = "file"
    notes = []
    for sf in _side_files(path):
        try:
            side_text = sf.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        try:
            s = parse_allegro_ncparam(side_text)
        except Exception as e:
            raise InputError(f"{sf}: cannot read Allegro parameter file: {e}") from None
        if base is None and s.number_format != (None, None) and None not in s.number_format:
            base = s
            side_used = str(sf)
            nf_source = f"side file {sf.name}"
        if sf.name.lower().endswith("ncdrill.log") and external_tools is None:
            try:
                external_tools = parse_allegro_logfile(side_text) or None
            except Exception:
                external_tools = None

    forced = {}
    if u is not None:
        forced["unit"] = MM if u == "mm" else Inch
    if nf is not None:
        forced["number_format"] = nf
        nf_source = "override"
    if z is not None:
        forced["zeros"] = z

    def settings_for(extra=None):
        f = dict(forced)
        if extra:
            for k, v in extra.items():
                f.setdefault(k, v)
        if not f:
            if base is None:
                return None
            from copy import deepcopy

            return deepcopy(base)
        return _forced_settings(base, f)

    parser, msgs = _parse(path, cleaned, where, settings_for(), external_tools)
    implicit = any("implicit number format" in m for m in msgs) and nf is None and base is None
    if (
        implicit
        and "allegro" in parser.generator_hints
        and parser.settings.unit == Inch
        and parser.settings._file_has_fixed_width_coordinates
    ):
        parser, msgs = _parse(path, cleaned, where, settings_for({"number_format": (2, 5)}), external_tools)
        nf_source = "Allegro default 2.5 (no format in the file)"
        notes.append("no number format in the file: read as Allegro's default 2.5")
    elif implicit:
        nf_source = "implicit 2.4 (bare INCH, no format in the file)"

    objs = parser.objects
    flashes = [o for o in objs if isinstance(o, Flash)]
    n_routs = _count_routs(objs)
    slots = n_g85 + n_routs
    st = parser.settings
    unit_name = "mm" if st.unit == MM else ("inch" if st.unit == Inch else None)

    if not flashes:
        extra = f" (only {slots} routed slot(s), which are not drilled)" if slots else ""
        raise InputError(f"{path}: no drill holes in the Excellon file{extra}")

    if any(o.unit is None for o in flashes):
        raise InputError(
            f"{path}: the Excellon file does not state its units (no INCH / METRIC / M71 / M72);"
            " give them with --units mm|inch"
        )

    # coordinates in mm
    n = len(flashes)
    xy = np.empty((n, 2), dtype=np.float64)
    for k, o in enumerate(flashes):
        xy[k, 0] = MM(o.x, o.unit)
        xy[k, 1] = MM(o.y, o.unit)
    if not np.isfinite(xy).all():
        raise InputError(f"{path}: Excellon coordinates are not finite numbers")
    if (np.abs(xy) > MAX_COORD).any():
        raise InputError(f"{path}: Excellon coordinates beyond +-{MAX_COORD:g} mm")

    # tools
    number_of = {}
    for idx, t in list((external_tools or {}).items()) + list(parser.tools.items()):
        number_of[id(t)] = idx
    kicad_plated = None
    m = _KICAD_FUNCTION.search(text[:5000])
    if m:
        kicad_plated = m[1].lower() == "plated"
    keys = []
    seen = {}
    for o in flashes:
        t = o.tool
        if id(t) not in seen:
            seen[id(t)] = t
            keys.append(id(t))
    first = {k: j for j, k in enumerate(keys)}
    keys.sort(key=lambda k: (number_of.get(k, 10**9), first[k]))
    tools = []
    index_of = {}
    for i, k in enumerate(keys):
        t = seen[k]
        num = number_of.get(k)
        dia = getattr(t, "diameter", None)
        if dia is not None:
            dia = float(MM(dia, t.unit if t.unit is not None else st.unit))
        plated = getattr(t, "plated", None)
        if plated is None and num is not None and num in allegro_plated:
            plated = allegro_plated[num]
        if plated is None and kicad_plated is not None:
            plated = kicad_plated
        tools.append(
            {
                "index": i,
                "name": f"T{num:02d}" if num is not None else f"T{i + 1:02d}",
                "diameter": dia,
                "plated": plated,
            }
        )
        index_of[k] = i
    tool = np.fromiter((index_of[id(o.tool)] for o in flashes), dtype=np.int64, count=n)

    # sanity check of the board size
    ext = xy.max(axis=0) - xy.min(axis=0)
    side = float(ext.max())
    if side > MAX_BOARD_MM or (n >= 2 and side < MIN_BOARD_MM):
        raise InputError(_size_message(path, ext, side, st, unit_name, nf_source, nf is not None))

    fmt_now = st.number_format
    meta = {
        "slots": int(slots),
        "slots_g85": int(n_g85),
        "slots_routed": int(n_routs),
        "units": unit_name,
        "number_format": list(fmt_now) if fmt_now and None not in fmt_now else None,
        "zeros": st.zeros,
        "number_format_source": nf_source if st._file_has_fixed_width_coordinates else "decimal point",
        "side_file": side_used,
        "generator": parser.generator_hints[0] if parser.generator_hints else None,
        "warnings": notes + _dedup(msgs)[:20],
    }
    return PointSet(
        xy=xy, tool=tool, tools=tools, dwell=None, source=str(path), fmt="excellon", meta=meta
    )


def _dedup(msgs):
    out, seen = [], set()
    for m in msgs:
        key = m.split('": ', 1)[-1]
        if key not in seen:
            seen.add(key)
            out.append(m)
    return out


def _size_message(path, ext, side, st, unit_name, nf_source, overridden):
    big = side > MAX_BOARD_MM
    what = (
        f"larger than {MAX_BOARD_MM / 1000:g} m" if big else f"smaller than {MIN_BOARD_MM:g} mm"
    )
    size = f"{ext[0]:.4g} x {ext[1]:.4g} mm" if side > 0 else "a single point (all holes at one point)"
    fixed = st._file_has_fixed_width_coordinates
    fmt = st.number_format
    if fixed and fmt and None not in fmt:
        a, b = fmt
        # leading zeros suppressed: value = digits / 10**b; trailing: integer part = first a digits
        if st.zeros == "leading":
            sug = (a, b + 1) if big else (a, max(b - 1, 0))
        else:
            sug = (max(a - 1, 0), b) if big else (a + 1, b)
        factor = 10.0 if big else 0.1
        new = ext / factor
        shown_fmt = f"{a}.{b}"
        src = "given" if overridden else f"from {nf_source}" if nf_source != "file" else "from the file"
        return (
            f"{path}: board is {size}, {what}: the number format is probably wrong"
            f" ({unit_name or 'unknown units'}, {shown_fmt} {src}, {st.zeros} zeros suppressed);"
            f" give the right one with --number-format, e.g. --number-format {sug[0]}.{sug[1]}"
            f" (gives {new[0]:.4g} x {new[1]:.4g} mm), or check --units / --zeros"
        )
    return (
        f"{path}: board is {size}, {what}: the units are probably wrong"
        f" (read as {unit_name or 'unknown'}); give them with --units mm|inch,"
        f" or a number format with --number-format I.D"
    )


def read_excellon(path, *, units=None, number_format=None, zeros=None):
    """Read an Excellon file from disk (see :func:`read_excellon_text`).

    Parameters
    ----------
    path : str or os.PathLike
        The drill file.
    units, number_format, zeros
        Overrides, as for :func:`read_excellon_text`.

    Returns
    -------
    coverplan.io.points.PointSet
    """
    from coverplan.io.points import read_points

    return read_points(path, fmt="excellon", units=units, number_format=number_format, zeros=zeros)
