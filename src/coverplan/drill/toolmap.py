"""The shop's drills: which stock bit drills each finished hole size, and each bit's life.

A drill file names *finished* hole sizes; a shop drills them with the bits it
stocks.  A :class:`ToolMap` holds the stock (:class:`Bit`: size, hit limit,
optional dwell / feed / speed), the tolerance, the plating allowance and the
default hit limit; :func:`map_tools` maps a :class:`~coverplan.io.PointSet`
onto it:

* the drilled size of a file tool is its finished size, plus the plating
  allowance when its holes are plated;
* it maps to the nearest stock bit; none within the tolerance, or two
  equally near, is an error naming the size;
* file tools that map to the same bit become one tool of the mapped point
  set (so they share one pass), named ``T01``, ``T02``, ... by bit size.

Plated or not comes from the file's own attribute (KiCad's
``TF.FileFunction,Plated/NonPlated``, ``;TYPE=PLATED`` / ``;TYPE=NON_PLATED``
headers, Allegro tool comments; the Excellon reader records it per tool),
else -- a documented fallback -- from the file name (``-PTH`` / ``-NPTH``,
``ThruHolePlated``, ``RoundHoles`` not used), else from :attr:`ToolMap.plated`.

Each tool of the result carries ``"max_hits"``: the bit's own limit (tool map),
else :attr:`ToolMap.max_hits` (``--max-hits``), else the smallest Excellon
``H`` word of the file tools it serves, else None (no limit).  Without stock
bits (``bits=()``) the tools stay as they are and only get their limits.

Tool map files (``--tool-map``): CSV with a header naming ``size`` and
optionally ``max_hits``, ``dwell`` (s), ``feed`` (mm/min), ``speed`` (rpm);
or TOML ``[[bit]]`` tables with the same keys (plus optional top-level
``tolerance``, ``plating_allowance`` and ``max_hits``).
"""

from __future__ import annotations

import csv
import io
import math
import numbers
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from coverplan.checks import flag, number
from coverplan.exceptions import InputError

__all__ = [
    "Bit",
    "ToolMap",
    "ToolMapping",
    "map_tools",
    "apply_mapping",
    "prepare_bits",
    "read_tool_map",
    "parse_drills",
    "DEFAULT_TOLERANCE",
    "MAX_HITS",
    "check_hits",
]

#: Default ``--drill-tolerance`` (mm).
DEFAULT_TOLERANCE = 0.05
#: The largest hit limit a bit may have: a billion hits, far beyond any drill bit's life (a bigger
#: number is a typing error, and the counts stay well inside 64-bit integers).
MAX_HITS = 10**9
#: Sizes closer than this are the same (mm): ties and tolerance edges.
EPS = 1e-6
_BIT_KEYS = ("size", "max_hits", "dwell", "feed", "speed")
_PTH_NAME = re.compile(r"(?i)(?:[-_.](?:N?PTH)(?:[-_.]|$)|thruholeplated|thruholenonplated)")


def _number(v, what: str) -> float:
    """A finite number; the text of a tool map's cell or of ``--drills`` too (a bool is not a number)."""
    return number(what, v, text=True)


def check_hits(v, what: str = "max hits") -> int:
    """A hit limit: a whole number of hits in ``1 ..`` :data:`MAX_HITS` (an integral float or its text too)."""
    if isinstance(v, str):
        v = _number(v, what)
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise InputError(f"{what} must be a whole number of hits > 0, got {v!r}")
    if isinstance(v, numbers.Integral):
        x = int(v)
    else:
        f = float(v)
        if not math.isfinite(f) or f != math.floor(f):
            raise InputError(f"{what} must be a whole number of hits > 0, got {v!r}")
        x = int(f)
    if x <= 0:
        raise InputError(f"{what} must be a whole number of hits > 0, got {v!r}")
    if x > MAX_HITS:
        raise InputError(f"{what} must be at most 10^9 hits (no bit lasts longer), got {v!r}")
    return x


_hits = check_hits


@dataclass(frozen=True)
class Bit:
    """One stock bit.

    Attributes
    ----------
    size
        Diameter, mm (> 0).
    max_hits
        Hits before the bit is replaced (> 0), or None (the map's default).
    dwell
        Seconds per hole with this bit, or None (the machine's dwell).
    feed, speed
        Plunge feed (mm/min) and spindle speed (rpm), recorded only.
    """

    size: float
    max_hits: int | None = None
    dwell: float | None = None
    feed: float | None = None
    speed: float | None = None

    def __post_init__(self) -> None:
        size = _number(self.size, "bit size")
        if size <= 0:
            raise InputError(f"bit size must be > 0 mm, got {self.size!r}")
        object.__setattr__(self, "size", size)
        if self.max_hits is not None:
            object.__setattr__(self, "max_hits", _hits(self.max_hits, f"max hits of the {size:g} mm bit"))
        for name in ("dwell", "feed", "speed"):
            v = getattr(self, name)
            if v is not None:
                x = _number(v, f"{name} of the {size:g} mm bit")
                if x < 0 or (name != "dwell" and x == 0):
                    raise InputError(f"{name} of the {size:g} mm bit must be {'>= 0' if name == 'dwell' else '> 0'}")
                object.__setattr__(self, name, x)

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in _BIT_KEYS if getattr(self, k) is not None}


@dataclass(frozen=True)
class ToolMap:
    """The shop's drills and how finished sizes map onto them.

    Attributes
    ----------
    bits
        The stock bits (sizes distinct); empty: the file's sizes are drilled
        as written (only the hit limits apply).
    tolerance
        Largest ``|bit - (finished + allowance)|`` accepted, mm (>= 0).
    plating_allowance
        Added to the finished size of plated holes, mm (>= 0).
    plated
        Plating of tools the file and its name say nothing about (None:
        unknown, an error when the allowance is not 0).
    max_hits
        Hit limit of bits that have none of their own (None: the ``H`` word
        of the file tool, else no limit).
    """

    bits: tuple = ()
    tolerance: float = DEFAULT_TOLERANCE
    plating_allowance: float = 0.0
    plated: bool | None = None
    max_hits: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.bits, (list, tuple)):
            raise InputError(f"bits must be a list of Bit (or sizes in mm), got {type(self.bits).__name__}")
        bits = tuple(b if isinstance(b, Bit) else Bit(b) for b in self.bits)
        sizes = sorted(b.size for b in bits)
        for a, b in zip(sizes, sizes[1:], strict=False):
            if b - a < EPS:
                raise InputError(f"the stock lists the {a:g} mm bit twice")
        object.__setattr__(self, "bits", tuple(sorted(bits, key=lambda b: b.size)))
        tol = _number(self.tolerance, "drill tolerance")
        if tol < 0:
            raise InputError(f"drill tolerance must be >= 0 mm, got {self.tolerance!r}")
        object.__setattr__(self, "tolerance", tol)
        pa = _number(self.plating_allowance, "plating allowance")
        if pa < 0:
            raise InputError(f"plating allowance must be >= 0 mm, got {self.plating_allowance!r}")
        object.__setattr__(self, "plating_allowance", pa)
        if self.plated is not None:
            object.__setattr__(self, "plated", flag("plated", self.plated))
        if self.max_hits is not None:
            object.__setattr__(self, "max_hits", _hits(self.max_hits, "max hits"))

    def bit_for(self, target: float) -> tuple[int | None, float]:
        """Index of the nearest bit to ``target`` mm within the tolerance (None: none) and its distance.

        Raises
        ------
        InputError
            Two bits equally near and within the tolerance.
        """
        if not self.bits:
            return None, math.inf
        d = np.array([abs(b.size - target) for b in self.bits])
        i = int(np.argmin(d))
        if d[i] > self.tolerance + EPS:
            return None, float(d[i])
        near = np.flatnonzero(d <= d[i] + EPS)
        if near.size > 1:
            a, b = (self.bits[j].size for j in near[:2])
            raise InputError(
                f"hole size {target:.4g} mm is as near to the {a:g} mm bit as to the {b:g} mm bit;"
                " give a smaller --drill-tolerance or another stock"
            )
        return i, float(d[i])


@dataclass
class ToolMapping:
    """What :func:`map_tools` did: file tool -> bit -> pass, as the plan's ``tools`` block.

    Attributes
    ----------
    map
        One dict a file tool with holes: ``tool`` (file name), ``size``
        (finished mm or None), ``plated`` (True / False / None), ``plated_from``
        (``"file"``, ``"name"``, ``"option"`` or ``"unknown"``), ``target``
        (the size to drill), ``bit`` (the bit's tool name), ``holes``, ``pass``.
    bits
        One dict a bit used: ``bit`` (name), ``size``, ``max_hits``,
        ``serves`` (file tool names), ``holes``, ``pass``, and ``dwell`` /
        ``feed`` / ``speed`` where the map gives them.
    stock, tolerance, plating_allowance
        The stock sizes (empty: sizes as written) and the rules applied.
    """

    map: list = field(default_factory=list)
    bits: list = field(default_factory=list)
    stock: list = field(default_factory=list)
    tolerance: float | None = None
    plating_allowance: float = 0.0

    def with_passes(self, point_bit, point_pass) -> ToolMapping:
        """This record with the pass of every bit and file tool (a new record; this one is untouched).

        ``point_bit`` is the (N,) bit index of each point (the ``tool`` of the
        mapped point set), ``point_pass`` the (N,) pass of each point (None:
        one pass).
        """
        point_bit = np.asarray(point_bit, dtype=np.int64)
        bits = []
        for b, rec in enumerate(self.bits):
            idx = np.flatnonzero(point_bit == b)
            p = 0 if point_pass is None or idx.size == 0 else int(np.asarray(point_pass)[idx[0]])
            bits.append({**rec, "pass": p})
        by_name = {rec["bit"]: rec["pass"] for rec in bits}
        rows = [{**rec, "pass": by_name.get(rec["bit"], 0)} for rec in self.map]
        return replace(self, map=rows, bits=bits, stock=list(self.stock))

    def to_dict(self) -> dict:
        d = {"stock": [float(s) for s in self.stock], "plating_allowance": float(self.plating_allowance)}
        if self.tolerance is not None:
            d["tolerance"] = float(self.tolerance)
        d["bits"] = [dict(r) for r in self.bits]
        d["map"] = [dict(r) for r in self.map]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ToolMapping:
        if not isinstance(d, dict):
            raise InputError("malformed plan: tools must be an object")
        return cls(
            map=[dict(r) for r in d.get("map") or []],
            bits=[dict(r) for r in d.get("bits") or []],
            stock=[float(s) for s in d.get("stock") or []],
            tolerance=None if d.get("tolerance") is None else float(d["tolerance"]),
            plating_allowance=float(d.get("plating_allowance") or 0.0),
        )


def parse_drills(text: str) -> tuple[Bit, ...]:
    """The bits of ``--drills 0.3,0.35,...`` (mm)."""
    parts = [p.strip() for p in str(text).split(",")]
    if not any(parts):
        raise InputError("--drills needs bit sizes in mm, e.g. --drills 0.3,0.4,0.8")
    bits = []
    for p in parts:
        if not p:
            raise InputError(f"--drills {text}: an empty size between commas")
        try:
            bits.append(Bit(p))
        except InputError as e:
            raise InputError(f"--drills {text}: {e}") from None
    return tuple(bits)


def read_tool_map(path) -> dict:
    """Read a tool map file (``.csv`` or ``.toml``); returns the :class:`ToolMap` keywords it gives.

    ``{"bits": (Bit, ...)}`` plus, from a TOML file, ``tolerance``,
    ``plating_allowance`` and ``max_hits`` where it sets them.
    """
    # lazy: the command line starts without numba and the planner
    from coverplan.io.read.text import read_option_text

    path = Path(path)
    text = read_option_text(path, "tool map")  # a regular file, bounded: a FIFO or /dev/zero is one line
    if path.suffix.lower() == ".toml":
        return _toml_map(path, text)
    return {"bits": _csv_bits(path, text)}


def _bit(path, where: str, row: dict) -> Bit:
    unknown = [k for k in row if k not in _BIT_KEYS]
    if unknown:
        raise InputError(f"{path}: {where}: unknown column {unknown[0]!r} (expected {', '.join(_BIT_KEYS)})")
    vals = {k: (None if v is None or (isinstance(v, str) and not v.strip()) else v) for k, v in row.items()}
    if vals.get("size") is None:
        raise InputError(f"{path}: {where}: no size")
    try:
        return Bit(**vals)
    except InputError as e:
        raise InputError(f"{path}: {where}: {e}") from None


def _csv_bits(path, text: str) -> tuple[Bit, ...]:
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: an empty tool map")
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    header = [h.strip().lower() for h in rows[0]]
    if "size" not in header:
        raise InputError(f"{path}: the first line must name the columns, with 'size' (e.g. size,max_hits)")
    bits = []
    for no, r in enumerate(rows[1:], start=2):
        if len(r) > len(header):
            raise InputError(f"{path}: row {no}: {len(r)} cells, the header names {len(header)}")
        bits.append(_bit(path, f"row {no}", dict(zip(header, [c.strip() for c in r], strict=False))))
    if not bits:
        raise InputError(f"{path}: the tool map lists no bits")
    return _distinct(path, bits)


def _distinct(path, bits) -> tuple[Bit, ...]:
    try:
        ToolMap(tuple(bits))
    except InputError as e:
        raise InputError(f"{path}: {e}") from None
    return tuple(bits)


def _toml_map(path, text: str) -> dict:
    # lazy: loaded when a TOML file is read
    import tomllib

    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{path}: invalid TOML: {e}") from None
    unknown = [k for k in d if k not in ("bit", "tolerance", "plating_allowance", "max_hits")]
    if unknown:
        raise InputError(
            f"{path}: unknown key {unknown[0]!r} (expected [[bit]], tolerance, plating_allowance, max_hits)"
        )
    rows = d.get("bit")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise InputError(f"{path}: the tool map needs [[bit]] tables with a size")
    out: dict = {"bits": _distinct(path, [_bit(path, f"bit {i + 1}", r) for i, r in enumerate(rows)])}
    for k in ("tolerance", "plating_allowance", "max_hits"):
        if k in d:
            out[k] = d[k]
    return out


def plated_from_name(source) -> bool | None:
    """The documented fallback: ``-PTH`` / ``ThruHolePlated`` -> True, ``-NPTH`` -> False, else None."""
    name = Path(str(source)).name
    for m in _PTH_NAME.finditer(name):
        s = m[0].lower().strip("-_.")
        return not (s.startswith("npth") or "nonplated" in s)
    return None


def tool_label(t: dict, i: int) -> str:
    """The name of file tool ``t`` (index ``i``): its pass's name and its name in the tool map record.

    A tool of one of several files (:func:`coverplan.io.read.combine.combine` gives
    it its ``file``) is ``FILE:TOOL``: tool names repeat across the files of one
    job (a PTH and an NPTH file both have a ``T01``), merged or not.  With
    ``merge_files`` a size drilled from several files is named after the first
    (its record lists them all).
    """
    n = str(t.get("name", f"T{i + 1:02d}"))
    return f"{os.path.basename(str(t['file']))}:{n}" if t.get("file") else n


def _group(t: dict) -> int:
    """The file group of a tool (0 for a tool of one file, or of equal sizes merged across files)."""
    return int(t.get("group", 0))


def _file_keys(t: dict) -> dict:
    """The file group and file of a tool, for the bits that serve it (so the passes stay grouped by file)."""
    return {k: t[k] for k in ("group", "file") if k in t}


def map_tools(ps, tool_map: ToolMap):
    """``ps`` with its tools mapped onto the stock, and the :class:`ToolMapping`.

    Returns
    -------
    (PointSet, ToolMapping)
        The points unchanged, their tools the bits used (or, without stock,
        the file's tools with their hit limits).

    Raises
    ------
    InputError
        A hole size without a bit within the tolerance, one as near to two
        bits, a tool without a size or (with an allowance) without a known
        plating.
    """

    tools = list(getattr(ps, "tools", None) or [])
    tool = np.asarray(ps.tool, dtype=np.int64)
    used = [int(i) for i in np.unique(tool)] if tool.size else []
    by_index = {int(t["index"]): t for t in tools}
    hits_of = np.bincount(tool, minlength=max(used, default=-1) + 1) if tool.size else np.zeros(0, np.int64)
    name_plated = plated_from_name(getattr(ps, "source", "") or "")
    rows = []
    for i in used:
        t = by_index.get(i, {"name": f"T{i + 1:02d}", "diameter": None, "plated": None})
        plated, where = t.get("plated"), "file"
        if plated is None and name_plated is not None:
            plated, where = name_plated, "name"
        if plated is None and tool_map.plated is not None:
            plated, where = tool_map.plated, "option"
        if plated is None:
            where = "unknown"
        rows.append((i, t, plated, where))
    mapping = ToolMapping(
        stock=[b.size for b in tool_map.bits],
        tolerance=tool_map.tolerance if tool_map.bits else None,
        plating_allowance=tool_map.plating_allowance,
    )
    if not tool_map.bits:
        return _limits_only(ps, tools, rows, hits_of, tool_map, mapping)
    bit_of: dict[int, int] = {}
    for i, t, plated, where in rows:
        name, dia = tool_label(t, i), t.get("diameter")
        if dia is None:
            raise InputError(f"tool {name} has no size in the file; a stock list needs every hole's size")
        allow = 0.0
        if tool_map.plating_allowance > 0:
            if plated is None:
                raise InputError(
                    f"tool {name} ({dia:.4g} mm): the file does not say whether it is plated; give --plated yes or no"
                )
            allow = tool_map.plating_allowance if plated else 0.0
        target = float(dia) + allow
        b, dist = tool_map.bit_for(target)
        if b is None:
            near = min(tool_map.bits, key=lambda x: abs(x.size - target)).size
            extra = f" ({dia:.4g} mm finished + {allow:g} mm plating)" if allow else ""
            raise InputError(
                f"hole size {target:.4g} mm{extra} of tool {name} has no bit within {tool_map.tolerance:g} mm"
                f" (the nearest is {near:g} mm)"
            )
        bit_of[i] = b
        mapping.map.append(
            {
                "tool": name,
                "size": float(dia),
                "plated": plated,
                "plated_from": where,
                "target": round(target, 9),
                "bit_size": tool_map.bits[b].size,
                "holes": int(hits_of[i]),
            }
        )
    group_of = {i: _group(by_index.get(i, {})) for i in bit_of}
    order = sorted({(group_of[i], b) for i, b in bit_of.items()})  # each file its own group of bits
    new_index = {key: j for j, key in enumerate(order)}
    for g, b in order:
        bit = tool_map.bits[b]
        serves = [i for i in bit_of if bit_of[i] == b and group_of[i] == g]
        hs = [by_index.get(i, {}).get("max_hits") for i in serves]
        limit = bit.max_hits or tool_map.max_hits or min((h for h in hs if h), default=None)
        name = f"T{new_index[(g, b)] + 1:02d}"
        rec = {
            "bit": name,
            "size": bit.size,
            "max_hits": limit,
            "serves": [tool_label(by_index.get(i, {}), i) for i in serves],
            "holes": int(sum(int(hits_of[i]) for i in serves)),
        }
        rec.update(_file_keys(by_index.get(serves[0], {})))
        rec.update({k: v for k, v in bit.to_dict().items() if k in ("dwell", "feed", "speed")})
        mapping.bits.append(rec)
    for rec, (i, _, _, _) in zip(mapping.map, rows, strict=True):
        rec["bit"] = f"T{new_index[(group_of[i], bit_of[i])] + 1:02d}"
    return apply_mapping(ps, mapping), mapping


def apply_mapping(ps, mapping: ToolMapping):
    """The point set whose tools are the bits of ``mapping`` (a set already mapped comes back as it is).

    Made from the record alone, so a plan's ``tools`` block maps the file's
    points again (the writers do so).  Raises :class:`InputError` when a
    point's file tool is not in the record.
    """
    meta = dict(getattr(ps, "meta", None) or {})
    if meta.get("tool_map"):
        return ps
    bit_index = {str(r["bit"]): j for j, r in enumerate(mapping.bits)}
    by_name = {str(r["tool"]): bit_index[str(r["bit"])] for r in mapping.map}
    tools = list(getattr(ps, "tools", None) or [])
    tool = np.asarray(ps.tool, dtype=np.int64)
    lut = np.full(max(len(tools), int(tool.max(initial=-1)) + 1), -1, dtype=np.int64)
    for i in range(lut.size):
        lut[i] = by_name.get(tool_label(tools[i] if i < len(tools) else {}, i), -1)
    new_tool = lut[tool] if tool.size else tool.copy()
    if (new_tool < 0).any():
        bad = int(tool[np.argmax(new_tool < 0)])
        raise InputError(f"tool {bad} of the points is not in the plan's tool map")
    new_tools = []
    for j, r in enumerate(mapping.bits):
        plated = {m["plated"] for m in mapping.map if m["bit"] == r["bit"]}
        new_tools.append(
            {
                "index": j,
                "name": str(r["bit"]),
                "diameter": r.get("size"),
                "plated": plated.pop() if len(plated) == 1 else None,
                "max_hits": r.get("max_hits"),
                **{k: r[k] for k in ("group", "file", "feed", "speed") if r.get(k) is not None},
            }
        )
    meta["tool_map"] = True
    dwell = _bit_dwell(ps, new_tool, [r.get("dwell") for r in mapping.bits])
    return replace(ps, tool=new_tool, tools=new_tools, dwell=dwell, meta=meta)  # the rest (slots, ...) as read


def _bit_dwell(ps, new_tool, dwells):
    """Per-point dwell: the bit's where the map gives one (else the input's, else None: the machine's)."""
    if all(d is None for d in dwells):
        return ps.dwell
    if any(d is None for d in dwells) and ps.dwell is None:
        raise InputError("the tool map gives a dwell for some bits but not for all the file uses")
    base = np.zeros(new_tool.shape[0]) if ps.dwell is None else np.asarray(ps.dwell, dtype=np.float64).copy()
    for j, d in enumerate(dwells):
        if d is not None:
            base[new_tool == j] = float(d)
    return base


def _limits_only(ps, tools, rows, hits_of, tool_map: ToolMap, mapping: ToolMapping):
    """No stock: the file's tools (those with holes), each with its hit limit (``--max-hits``, else its ``H`` word)."""
    for i, t, plated, where in rows:
        name = tool_label(t, i)
        lim = tool_map.max_hits or t.get("max_hits")
        mapping.map.append(
            {
                "tool": name,
                "size": t.get("diameter"),
                "plated": plated,
                "plated_from": where,
                "target": t.get("diameter"),
                "bit_size": t.get("diameter"),
                "bit": name,
                "holes": int(hits_of[i]),
            }
        )
        bit = {"bit": name, "size": t.get("diameter"), "max_hits": lim, "serves": [name], "holes": int(hits_of[i])}
        mapping.bits.append({**bit, **_file_keys(t)})
    return apply_mapping(ps, mapping), mapping


def prepare_bits(ps, tool_map: ToolMap | None):
    """What :func:`coverplan.solve` plans: ``(points, ToolMapping or None)``.

    With a tool map, :func:`map_tools`; without one, the points as they are,
    and a record only when the file gives hit limits (Excellon ``H`` words).
    """
    if tool_map is None:
        if not any(t.get("max_hits") for t in getattr(ps, "tools", None) or []):
            return ps, None
        tool_map = ToolMap()
    return map_tools(ps, tool_map)
