"""The command line's drill options: the shop's bits and their life.

:func:`drill_options` adds ``--drills``, ``--tool-map``, ``--drill-tolerance``,
``--plating-allowance``, ``--plated`` and ``--max-hits`` to a click command;
:func:`tool_map_of` turns their values into the
:class:`~coverplan.drill.toolmap.ToolMap` of :class:`~coverplan.SolveParams`
(``drills``), checking everything before any work.  (The job report,
``--report``, is an output of :mod:`coverplan.cli.app`.)
"""

from __future__ import annotations

from pathlib import Path

import click

from coverplan.drill.toolmap import DEFAULT_TOLERANCE
from coverplan.exceptions import InputError

__all__ = ["drill_options", "tool_map_of", "DRILL_KEYS"]

DRILL_KEYS = ("drills", "tool_map", "drill_tolerance", "plating_allowance", "plated", "max_hits")


def drill_options(f):
    """The drill options of ``coverplan plan``."""
    f = click.option(
        "--max-hits",
        type=int,
        default=None,
        metavar="N",
        help="Hits a bit takes before it is replaced, at most 1e9 (bits without their own limit; default: the file's"
        " H words).",
    )(f)
    f = click.option(
        "--plated",
        type=click.Choice(["yes", "no"]),
        default=None,
        help="Plating of holes the file (and its name) says nothing about.",
    )(f)
    f = click.option(
        "--plating-allowance",
        type=float,
        default=None,
        metavar="MM",
        help="Added to the finished size of plated holes before the bit is chosen (default 0).",
    )(f)
    f = click.option(
        "--drill-tolerance",
        type=float,
        default=None,
        metavar="MM",
        help=f"Largest distance between a hole's size and its bit (default {DEFAULT_TOLERANCE:g} mm).",
    )(f)
    f = click.option(
        "--tool-map",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        metavar="FILE",
        help="The shop's bits as CSV (size,max_hits,dwell,feed,speed) or TOML ([[bit]] tables).",
    )(f)
    f = click.option(
        "--drills",
        default=None,
        metavar="D1,D2,...",
        help="The shop's bits, mm: each hole is drilled with the nearest within --drill-tolerance; "
        "sizes sharing a bit share a pass.",
    )(f)
    return f


def tool_map_of(
    drills=None, tool_map=None, drill_tolerance=None, plating_allowance=None, plated=None, max_hits=None
) -> object:
    """The :class:`~coverplan.drill.toolmap.ToolMap` of the drill options, or None when none is given (bad values: InputError)."""
    # lazy: the command line starts without numba and the planner
    from coverplan.drill.toolmap import ToolMap, check_hits, parse_drills, read_tool_map

    if drills is not None and tool_map is not None:
        raise InputError("give the bits with --drills or with --tool-map, not both")
    stock = drills is not None or tool_map is not None
    if not stock and (drill_tolerance is not None or plating_allowance is not None):
        raise InputError("--drill-tolerance and --plating-allowance need the bits (--drills or --tool-map)")
    if max_hits is not None:
        max_hits = check_hits(max_hits, "--max-hits")
    kw: dict = {}
    if drills is not None:
        kw["bits"] = parse_drills(drills)
    if tool_map is not None:
        kw.update(read_tool_map(tool_map))
    if drill_tolerance is not None:
        kw["tolerance"] = drill_tolerance
    if plating_allowance is not None:
        kw["plating_allowance"] = plating_allowance
    if max_hits is not None:
        kw["max_hits"] = max_hits
    if plated is not None:
        kw["plated"] = plated == "yes"
    if not kw:
        return None
    return ToolMap(**kw)
