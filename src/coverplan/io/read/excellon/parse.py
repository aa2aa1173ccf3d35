"""One reading of the prepared text with gerbonara: the holes in mm, their tools, the slots, the settings read.

:func:`_read_once` parses under given settings (:func:`_parse`; any exception
from gerbonara becomes one line naming the file and its line,
:func:`_parse_error`), re-reads an Allegro file in inch without a number
format as Allegro's default 2.5, and builds a :class:`_Reading`: the hole
coordinates (:func:`_hole_coordinates`), the tool table
(:mod:`~coverplan.io.read.excellon.tools`), the slot hits
(:mod:`~coverplan.io.read.excellon.routs`), and the units, number format and
zeros read with where each came from
(:mod:`~coverplan.io.read.excellon.settings`).  A file without drill hits is
refused (:func:`_no_holes_error`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.excellon.prepare import _Pre
from coverplan.io.read.excellon.routs import _count_routs, _read_routs, _Routs
from coverplan.io.read.excellon.settings import (
    _allegro_default_applies,
    _NoFormat,
    _NoUnits,
    _setting_sources,
    _Side,
    _tracked_settings,
)
from coverplan.io.read.excellon.tools import _check_diameters, _tool_table
from coverplan.resources import MAX_COORD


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
    # lazy: gerbonara loads only for Excellon files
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
    # lazy: gerbonara loads only for Excellon files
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
    _check_diameters(path, tools)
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
    # lazy: gerbonara loads only for Excellon files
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
