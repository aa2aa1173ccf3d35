"""The tool table of a reading: each tool's name, diameter in mm, plated flag and hit limit, and each hit's tool.

:func:`_tool_table` orders the tools by number (a renumbered ``T0`` first and
named ``T00`` again, :func:`_tool_name`; tools without a number last); the
plated flag comes from the file, an Allegro ``Holesize`` comment or a KiCad
file function (:func:`_kicad_plated`), ``max_hits`` from the ``H`` word of a
tool definition.
"""

from __future__ import annotations

import math
import re

import numpy as np

from coverplan.exceptions import InputError
from coverplan.io.read.excellon.prepare import _Pre
from coverplan.io.read.excellon.settings import _Side

_KICAD_FUNCTION = re.compile(r"TF\.FileFunction,(NonPlated|Plated)", re.IGNORECASE)


def _tool_table(pre: _Pre, side: _Side, parser, flashes) -> tuple[list, np.ndarray]:
    """The tools the holes use and each hole's tool index.

    Tools are ordered by their number (a renumbered ``T0`` first, tools
    without a number last, ties by first use); each has its name, its
    diameter in mm and whether it is plated (from the file, an Allegro
    tool comment or a KiCad file function), or None.
    """
    # lazy: gerbonara loads only for Excellon files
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


def _check_diameters(path, tools: list) -> None:
    """Refuse a tool the holes use whose diameter is 0 mm or less (or not a number): it drills nothing.

    A tool without a diameter is allowed (the file says none); one that says 0 is a broken tool table,
    whatever the units, and is refused with one line naming the tool and the file.
    """
    for t in tools:
        d = t.get("diameter")
        if d is not None and not (math.isfinite(d) and d > 0):
            raise InputError(
                f"{path}: tool {t['name']} is {d:g} mm across: a drill of 0 mm drills nothing; give the tool its"
                " diameter"
            )


def _kicad_plated(pre: _Pre) -> bool | None:
    """Whether a KiCad file says its holes are plated (``TF.FileFunction``), or None."""
    m = _KICAD_FUNCTION.search(pre.text[:5000])
    return m[1].lower() == "plated" if m else None


def _tool_name(num: int | None, i: int, t0_index: int | None) -> str:
    """``Tnn`` of tool number ``num`` (``T00`` for the renumbered ``T0``), or of its place ``i`` without one."""
    if num is not None and num == t0_index:
        return "T00"
    return f"T{num:02d}" if num is not None else f"T{i + 1:02d}"
