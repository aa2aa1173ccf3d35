"""Options of ``coverplan plan`` for the whole job: several files and the registration transform.

:func:`job_options` adds ``--merge-files`` and the registration options to a click command;
:func:`transform_from_options` turns the registration options into a
:class:`~coverplan.io.read.transform.Transform` (or None), refusing contradictory ones with one line.
"""

from __future__ import annotations

from pathlib import Path

import click

from coverplan.exceptions import InputError

__all__ = ["job_options", "transform_from_options", "JOB_OPTION_NAMES"]

#: The keyword names :func:`job_options` adds.
JOB_OPTION_NAMES = (
    "merge_files",
    "scale_ppm",
    "mirror",
    "rotate",
    "offset",
    "fiducials",
    "fiducial_fit",
    "fiducial_tolerance",
)


#: :data:`coverplan.io.read.transform.FITS` and :data:`~coverplan.io.read.transform.MAX_RESIDUAL_MM`, here without
#: importing numpy when the command line is built (a test keeps them equal).
FITS = ("affine", "similarity")
MAX_RESIDUAL_MM = 0.05


def job_options(f):
    """``--merge-files``, ``--scale-ppm``, ``--mirror``, ``--rotate``, ``--offset``, ``--fiducials`` (and its fit)."""
    opts = [
        click.option(
            "--merge-files",
            is_flag=True,
            help="Several inputs: one pass per drill size across the files (default: each file its own passes, "
            "in the order given).",
        ),
        click.option("--scale-ppm", default=None, metavar="SX[,SY]", help="Registration: scale x (and y), ppm."),
        click.option(
            "--mirror",
            type=click.Choice(["x", "y"]),
            default=None,
            help="Registration: negate x (or y); with --fiducials the design is mirrored before the fit.",
        ),
        click.option(
            "--rotate", type=float, default=None, metavar="DEG", help="Registration: rotate CCW about the origin."
        ),
        click.option("--offset", default=None, metavar="DX,DY", help="Registration: then move by (DX, DY) mm."),
        click.option(
            "--fiducials",
            type=click.Path(dir_okay=False, path_type=Path),
            default=None,
            metavar="FILE.csv",
            help="Registration fitted to fiducials: CSV design_x,design_y,measured_x,measured_y (2 or more rows).",
        ),
        click.option(
            "--fiducial-fit",
            type=click.Choice(list(FITS)),
            default="affine",
            show_default=True,
            help="Model fitted to 3 or more fiducials (2 always give a similarity).",
        ),
        click.option(
            "--fiducial-tolerance",
            type=float,
            default=MAX_RESIDUAL_MM,
            show_default=True,
            metavar="MM",
            help="Refuse a fiducial fit that misses a fiducial by more than this (plus 1e-9 of the largest "
            "coordinate for rounding).",
        ),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


def transform_from_options(
    *,
    scale_ppm=None,
    mirror=None,
    rotate=None,
    offset=None,
    fiducials=None,
    fiducial_fit="affine",
    fiducial_tolerance=None,
    **_,
):
    """The registration :class:`~coverplan.io.read.transform.Transform` of the options, or None for none."""
    # lazy: the command line starts without numba and the planner
    from coverplan.io.read.transform import MAX_RESIDUAL_MM, Transform

    parts = {"--scale-ppm": scale_ppm, "--rotate": rotate, "--offset": offset}
    given = [k for k, v in parts.items() if v is not None]
    if fiducials is not None:  # with --mirror: a second side, the design mirrored before the fit
        if given:
            raise InputError(
                f"--fiducials fits the whole transform (with --mirror for a second side); give it without"
                f" {', '.join(given)}"
            )
        tol = MAX_RESIDUAL_MM if fiducial_tolerance is None else fiducial_tolerance
        return Transform.from_fiducials(fiducials, fit=fiducial_fit, max_residual=tol, mirror=mirror)
    if not given and mirror is None:
        return None
    return Transform.compose(scale_ppm=scale_ppm, mirror=mirror, rotate=rotate, offset=offset)
