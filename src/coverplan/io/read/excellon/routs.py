"""Slots as rows of drilled hits: ``G85`` slots and ``M15``/``M16`` rout paths.

:func:`slot_pitch` is the largest distance of two neighbouring hits that
leaves a given cusp; :func:`slot_hits` the hits along a polyline, a hit at
both ends of each segment and at most a pitch apart (O(hits)).
:func:`_read_routs` chains the segments gerbonara read into paths (one tool,
connected, no lift, rapid move or tool change between them) and makes each
path a row of hits in mm (:class:`_Routs`); a zero-length slot is one hole.
Rout arcs cannot be drilled as hits: :func:`_take_out_arcs` refuses them
before parsing, or takes their paths out with ``skip_routes``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.excellon.prepare import DEFAULT_SLOT_CUSP, _Pre
from coverplan.io.read.excellon.settings import _NoUnits
from coverplan.resources import MAX_COORD, MAX_SLOT_HITS, MIN_SLOT_CUSP

__all__ = ["slot_hits", "slot_pitch"]


def _count_routs(objects) -> int:
    """Number of routed slots: chains of connected Line/Arc objects."""
    # lazy: gerbonara loads only for Excellon files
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


def slot_hits(vertices, diameter: float, cusp: float = DEFAULT_SLOT_CUSP, max_hits: int = MAX_SLOT_HITS) -> np.ndarray:
    """The drilled hits of a slot along the polyline ``vertices`` (mm), in drilling order.

    Each straight segment gets a hit at both ends and equally spaced hits in
    between, at most :func:`slot_pitch` apart; segments share their common
    vertex.  A slot of length 0 is one hit.  ValueError (before any hit is
    made) for a slot of more than ``max_hits`` hits, or hits that cannot be
    spaced.

    Returns
    -------
    numpy.ndarray
        ``(m, 2)`` float64 hit centres.
    """
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 2)
    p = slot_pitch(diameter, cusp)
    lengths = np.hypot(*(v[1:] - v[:-1]).T) if len(v) > 1 else np.zeros(0)
    if not (p > 0 and math.isfinite(p)):
        raise ValueError(f"a {diameter:g} mm drill at a cusp of {cusp:g} mm cannot space hits")
    count = 1 + sum(max(1, math.ceil(x / p - 1e-9)) for x in lengths.tolist() if x > 1e-9)
    if count > max_hits:
        raise ValueError(
            f"a slot of {float(lengths.sum()):.4g} mm drilled with {diameter:g} mm at a cusp of {cusp:g} mm is "
            f"{count} hits, more than {max_hits}: give a larger --slot-cusp"
        )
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
    # lazy: gerbonara loads only for Excellon files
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
    start = 0  # the hits so far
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
        room = MAX_SLOT_HITS if pre.max_points is None else min(MAX_SLOT_HITS, pre.max_points - start)
        try:
            hits = slot_hits(verts, dia, pre.slot_cusp, max_hits=max(room, 1))
        except ValueError as e:
            if room < MAX_SLOT_HITS and "more than" in str(e):
                raise InputError(
                    f"{where(ln0)}: the slots' hits would be more than {pre.max_points} points"
                    f" ({pre.max_points_why}): give a larger --slot-cusp"
                ) from None
            raise InputError(f"{where(ln0)}: {e}") from None
        if not np.isfinite(hits).all() or (np.abs(hits) > MAX_COORD).any():
            raise InputError(f"{where(ln0)}: slot coordinates beyond +-{MAX_COORD:g} mm")
        start += len(hits)
        xy.append(hits)
        carriers.extend(_Carrier(tool) for _ in range(len(hits)))
        if len(hits) == 1:
            notes.append(
                f"{where(ln0)}: a zero-length slot ({label} at {hits[0, 0]:.4f}, {hits[0, 1]:.4f}) is drilled as one hole"
            )
        else:
            slots.append(list(range(start - len(hits), start)))
    arr = np.vstack(xy) if xy else np.zeros((0, 2), dtype=np.float64)
    return _Routs(arr, carriers, slots, left_out, notes)


def _cusp(value) -> float:
    """The slot cusp height in mm (default :data:`DEFAULT_SLOT_CUSP`); InputError unless a number of at least
    :data:`~coverplan.resources.MIN_SLOT_CUSP`."""
    if value is None:
        return DEFAULT_SLOT_CUSP
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise InputError(f"slot cusp must be a number of mm, got {value!r}") from None
    if not math.isfinite(h) or h < MIN_SLOT_CUSP:
        raise InputError(f"slot cusp must be a finite number of mm >= {MIN_SLOT_CUSP:g}, got {value!r}")
    return h
