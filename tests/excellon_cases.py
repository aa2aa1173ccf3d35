"""Small drill files of the kinds real projects carry, generated from one made-up board.

The board is 50 x 30 mm: two DIP-style rows of 0.8 mm holes at 2.54 mm
pitch, a 1 mm pin header, 0.3 mm vias on a 1.27 mm grid and four 3.2 mm
mounting holes.  :func:`board` gives its holes in mm; the writers put them
in the number formats and dialects of real drill files.
"""

from __future__ import annotations

import numpy as np

INCH = 25.4


def board(n_vias: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Holes of the board: (N, 2) mm and (N,) diameters mm, grouped by tool (smallest first)."""
    xy, dia = [], []
    for k in range(n_vias):  # vias on a 1.27 mm grid, spread over the board
        i, j = (k * 7) % 30, (k * 11) % 18
        xy.append((6.35 + 1.27 * i, 3.81 + 1.27 * j))
        dia.append(0.3)
    for row in range(2):
        for p in range(10):
            xy.append((10.16 + 2.54 * p, 10.16 + 7.62 * row))
            dia.append(0.8)
    for p in range(8):
        xy.append((12.7 + 2.54 * p, 25.4))
        dia.append(1.0)
    for x, y in ((3.0, 3.0), (47.0, 3.0), (3.0, 27.0), (47.0, 27.0)):
        xy.append((x, y))
        dia.append(3.2)
    xy = np.array(xy, dtype=np.float64)
    dia = np.array(dia, dtype=np.float64)
    keep = np.unique(np.round(xy, 6), axis=0, return_index=True)[1]
    keep.sort()
    return xy[keep], dia[keep]


def number(v: float, a: int, b: int, zeros: str) -> str:
    """``v`` (in the file's unit) as an Excellon number of format a.b.

    ``zeros`` is the suppression: ``"leading"`` (TZ), ``"trailing"`` (LZ) or
    ``"none"`` (fixed width, all digits).
    """
    sign = "-" if v < 0 else ""
    digits = f"{round(abs(v) * 10**b):0{a + b}d}"
    if zeros == "leading":
        digits = digits.lstrip("0") or "0"
    elif zeros == "trailing":
        digits = digits.rstrip("0") or "0"
    return sign + digits


def body(xy_unit: np.ndarray, dia: np.ndarray, names: list[str], fmt, *, sep: str = "") -> list[str]:
    """Tool selections and hits; ``fmt(v)`` writes one coordinate."""
    out, last = [], None
    for (x, y), d in zip(xy_unit, dia, strict=True):
        name = names[int(np.searchsorted(np.unique(dia), d))]
        if name != last:
            out.append(name)
            last = name
        out.append(f"X{fmt(x)}{sep}Y{fmt(y)}")
    return out


def tool_table(dia_unit: np.ndarray, names: list[str], decimals: int = 4) -> list[str]:
    return [f"{n}C{d:.{decimals}f}" for n, d in zip(names, np.unique(dia_unit), strict=True)]


#: Oval holes of the made-up board (start, end in mm, drill diameter mm), as KiCad routs them.
OVALS = (
    ((34.669, -61.344), (34.669, -62.444), 1.0),  # the oval of a KiCad 5 file: 1.1 mm long
    ((20.0, -40.0), (22.5, -40.0), 0.8),
    ((60.0, -50.0), (60.0, -50.0), 0.8),  # zero length: one hole
)


def kicad_with_ovals(ovals=OVALS, holes=((10.0, -10.0), (40.0, -20.0), (130.0, -15.0))) -> str:
    """A KiCad 5 PTH drill file in mm: round holes of tool T1 (0.6 mm), then oval holes in rout mode.

    Each oval gets its own tool as KiCad writes them (``T2``, ``T3``, ...):
    ``G00`` to its start, ``M15``, ``G01`` to its end, ``M16``, ``G05``.
    """
    dias = sorted({d for _, _, d in ovals})
    lines = [
        "M48",
        "; DRILL file {KiCad 5.1.5} date 11.02.2020",
        "; FORMAT={-:-/ absolute / metric / decimal}",
        "; #@! TF.FileFunction,Plated,1,4,PTH",
        "FMAT,2",
        "METRIC",
        "T1C0.600",
    ]
    lines += [f"T{i + 2}C{d:.3f}" for i, d in enumerate(dias)]
    lines += ["%", "G90", "G05", "T1"]
    lines += [f"X{x:.3f}Y{y:.3f}" for x, y in holes]
    for i, d in enumerate(dias):
        lines.append(f"T{i + 2}")
        for (x0, y0), (x1, y1), dd in ovals:
            if dd == d:
                lines += [f"G00X{x0:.3f}Y{y0:.3f}", "M15", f"G01X{x1:.3f}Y{y1:.3f}", "M16", "G05"]
    lines += ["T0", "M30"]
    return "\n".join(lines) + "\n"
