"""The points as planned, as CSV: ``x,y`` in the plan's index order (what ``verify_plan.py`` reads)."""

from __future__ import annotations

import numpy as np

from coverplan.io.write.files import atomic_write

__all__ = ["points_csv_text", "render_points_csv", "write_points_csv"]


def write_points_csv(path, xy) -> None:
    """Write points as CSV: a ``x,y`` header and one ``x,y`` line per point.

    Floats are written with :func:`repr`, so reading the file back gives the
    exact same values.  The file is written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    xy : array_like
        ``(N, 2)`` coordinates.
    """
    atomic_write(path, points_csv_text(xy))


def points_csv_text(xy) -> str:
    """Points as CSV text: a ``x,y`` header and one ``x,y`` line per point (floats by :func:`repr`)."""
    a = np.asarray(xy, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 2:
        raise ValueError(f"xy must have shape (N, 2), got {a.shape}")
    rows = a.tolist()
    body = "\n".join(f"{x!r},{y!r}" for x, y in rows)
    return "x,y\n" + body + ("\n" if rows else "")


def render_points_csv(job, target) -> list[tuple]:
    """The points CSV output: the planned points as ``x,y`` (the input the plan refers to)."""
    return [(target, points_csv_text(job.xy).encode())]
