"""Registration: design coordinates to machine coordinates, applied before planning.

A fab scales the drill data for laminate shrink, mirrors it for the second side, rotates and offsets
it onto the machine's table, or measures fiducials and fits the whole transform.  Scaling changes
which holes two heads can work together, so the transform comes before planning and the plan is
made, checked and written in machine coordinates.

A :class:`Transform` maps a design point ``p`` to ``p' = A·p + t``.  Built from its parts
(:meth:`Transform.compose`) it is ``p' = R·M·S·p + t``:

* ``S`` scales each axis by ``1 + ppm·1e-6`` (``scale_ppm``: one number for both axes or ``(sx, sy)``);
* ``M`` mirrors: ``"x"`` negates x (the board flipped left to right), ``"y"`` negates y;
* ``R`` rotates by ``rotate`` degrees counter-clockwise about the origin;
* ``t`` is the offset ``(dx, dy)`` in mm.

:meth:`Transform.from_fiducials` fits ``A`` and ``t`` to measured fiducials (a CSV with the columns
``design_x,design_y,measured_x,measured_y``): two fiducials give the similarity (rotation, one scale,
offset) through both, three or more the least-squares affine map (or, with ``fit="similarity"``, the
least-squares similarity).  The residual (largest distance of a measured fiducial from its mapped
design point) is reported; a fit whose residual exceeds ``max_residual`` (default
:data:`MAX_RESIDUAL_MM`), whose scale is more than :data:`MAX_SCALE_PPM` from 1, or whose fiducials
are degenerate (coincident or collinear where that leaves the fit undetermined) is refused with one
line.

:func:`apply_transform` maps a :class:`~coverplan.io.read.pointset.PointSet` and records the transform in
its ``meta["transform"]`` (the plan's ``input.transform``: ``matrix``, ``offset`` and ``source``),
from which :func:`transform_of` reads it back for ``coverplan verify``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from coverplan.checks import number
from coverplan.exceptions import InputError
from coverplan.io.read.pointset import PointSet
from coverplan.io.read.text import read_option_text
from coverplan.resources import MAX_COORD

__all__ = [
    "MAX_RESIDUAL_MM",
    "MAX_SCALE_PPM",
    "FITS",
    "ROUNDING",
    "Transform",
    "apply_transform",
    "transform_of",
    "read_fiducials",
    "parse_scale_ppm",
    "parse_offset",
]

#: Default limit on a fiducial fit's residual (largest miss of a fiducial), mm.
MAX_RESIDUAL_MM = 0.05
#: Largest scale change a fit or ``scale_ppm`` may make, parts per million (5 %).
MAX_SCALE_PPM = 50_000.0
#: Models a fiducial fit can use (three or more fiducials).
FITS = ("affine", "similarity")
#: A fit's residual is compared with the limit plus this times the largest fiducial coordinate (mm): the
#: rounding of an exact fit (three fiducials fit an affine map exactly, up to about 1e-13 of the
#: coordinates), so that a limit of 0 takes an exact fit.
ROUNDING = 1e-9


def _finite(name: str, v, *, text: bool = False) -> float:
    """A finite number (a bool is not one; text only where a command line's text is parsed)."""
    return number(name, v, text=text)


def _numbers(name: str, v, shape=None) -> np.ndarray:
    """``v`` as a float64 array of finite numbers (of ``shape`` when given): no bools, no text, no NaN."""
    try:
        a = np.asarray(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers") from None
    if a.dtype.kind not in "iuf":
        raise InputError(f"{name} must be numbers, got an array of {a.dtype}")
    a = a.astype(np.float64)
    if shape is not None and a.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(f"{name} must be finite numbers (no NaN or infinity)")
    return a


@dataclass(frozen=True)
class Transform:
    """The map ``p' = matrix · p + offset`` from design to machine coordinates (mm).

    Attributes
    ----------
    matrix
        ``((a, b), (c, d))``, row-major.
    offset
        ``(tx, ty)`` in mm.
    source
        How it was made, for the plan's record: ``{"from": "options", "scale_ppm": [sx, sy],
        "mirror": ..., "rotate": deg, "offset": [dx, dy]}`` or ``{"from": "fiducials", "file": ...,
        "fit": ..., "fiducials": n, "residual_max": mm, "residual_rms": mm, "max_residual": mm}``,
        or ``{"from": "matrix"}``.
    """

    matrix: tuple = ((1.0, 0.0), (0.0, 1.0))
    offset: tuple = (0.0, 0.0)
    source: dict = field(default_factory=lambda: {"from": "matrix"}, compare=False)

    def __post_init__(self) -> None:
        a = _numbers("a transform's matrix", self.matrix, (2, 2))
        t = _numbers("a transform's offset", self.offset, (2,))
        if not isinstance(self.source, dict):
            raise InputError(f"a transform's source must be a dict, got {type(self.source).__name__}")
        if abs(np.linalg.det(a)) < 1e-12:
            raise InputError("a transform's matrix is singular (it collapses the board)")
        object.__setattr__(self, "matrix", tuple(tuple(float(v) for v in row) for row in a))
        object.__setattr__(self, "offset", (float(t[0]), float(t[1])))

    @property
    def a(self) -> np.ndarray:
        """The matrix as a (2, 2) array."""
        return np.array(self.matrix, dtype=np.float64)

    @property
    def t(self) -> np.ndarray:
        """The offset as a (2,) array."""
        return np.array(self.offset, dtype=np.float64)

    def is_identity(self) -> bool:
        return self.matrix == ((1.0, 0.0), (0.0, 1.0)) and self.offset == (0.0, 0.0)

    @classmethod
    def compose(cls, *, scale_ppm=None, mirror: str | None = None, rotate=None, offset=None) -> Transform:
        """``R·M·S·p + t`` from its parts (each optional; see the module text)."""
        sx, sy = parse_scale_ppm(scale_ppm) if scale_ppm is not None else (0.0, 0.0)
        for name, v in (("x", sx), ("y", sy)):
            if abs(v) > MAX_SCALE_PPM:
                raise InputError(
                    f"scale {name} of {v:g} ppm is more than {MAX_SCALE_PPM:g} ppm: a registration scale, not a resize"
                )
        s = np.diag([1.0 + sx * 1e-6, 1.0 + sy * 1e-6])
        m = _mirror(mirror)
        deg = 0.0 if rotate is None else _finite("rotate", rotate)
        r = _rotation(deg)
        t = parse_offset(offset) if offset is not None else (0.0, 0.0)
        a = r @ m @ s
        source = {
            "from": "options",
            "scale_ppm": [sx, sy],
            "mirror": mirror,
            "rotate": deg,
            "offset": [t[0], t[1]],
        }
        return cls(a, t, source)

    @classmethod
    def from_fiducials(
        cls,
        fiducials,
        *,
        fit: str = "affine",
        max_residual: float = MAX_RESIDUAL_MM,
        name: str | None = None,
        mirror: str | None = None,
    ) -> Transform:
        """The transform that maps the design fiducials onto the measured ones.

        Parameters
        ----------
        fiducials
            A CSV path (``design_x,design_y,measured_x,measured_y``) or an (n, 4) array.
        fit
            ``"affine"`` or ``"similarity"`` for three or more fiducials; two always give the
            similarity through both.
        max_residual
            Refuse the fit when a fiducial misses its mapped design point by more than this (mm) plus
            the rounding allowance :data:`ROUNDING` times the largest coordinate.
        mirror
            ``"x"`` or ``"y"``: a second side -- the design points are mirrored first (``"x"`` negates
            x), then the similarity or affine map fitted to them.  Two fiducials cannot tell a
            mirrored board from a rotated one, so a second side registered with two needs it.  With
            three or more that are not collinear, a fit whose handedness the fiducials contradict
            (the fitted matrix's determinant below 0: mirrored against what was asked) is refused.
        """
        if not isinstance(fit, str) or fit not in FITS:
            raise InputError(f"fiducial fit must be one of {', '.join(FITS)}, got {fit!r}")
        max_residual = number("fiducial residual limit (mm)", max_residual, lo=0.0)
        flip = _mirror(mirror)
        if name is not None and not isinstance(name, (str, os.PathLike)):
            raise InputError(f"the fiducials' name must be text, got {type(name).__name__}")
        if isinstance(fiducials, (str, os.PathLike)):
            name = name or str(fiducials)
            f = read_fiducials(fiducials)
        else:
            f = _numbers("fiducials", fiducials)
            if f.ndim != 2 or f.shape[1] != 4:
                raise InputError(f"fiducials must be rows of design_x, design_y, measured_x, measured_y, got {f.shape}")
            if f.size and np.abs(f).max() > MAX_COORD:
                raise InputError(f"fiducials must be coordinates within +-{MAX_COORD:g} mm")
        where = name or "fiducials"
        n = f.shape[0]
        if n < 2:
            raise InputError(f"{where}: {n} fiducial(s); a fit needs at least 2")
        d, m = f[:, :2] @ flip.T, f[:, 2:]  # a second side: the design mirrored first
        model = "similarity" if n == 2 else fit
        spread = d - d.mean(axis=0)
        if float(np.abs(spread).max()) < 1e-6:
            raise InputError(f"{where}: the design fiducials coincide; the fit is undetermined")
        if model == "affine" and np.linalg.matrix_rank(spread, tol=1e-6 * float(np.abs(spread).max())) < 2:
            raise InputError(
                f"{where}: the design fiducials are collinear; an affine fit is undetermined (use --fiducial-fit"
                " similarity or a fiducial off the line)"
            )
        if n >= 3 and np.linalg.matrix_rank(spread, tol=1e-6 * float(np.abs(spread).max())) == 2:
            det = float(np.linalg.det(_fit_affine(d, m)[0]))
            if det < 0:
                raise InputError(
                    f"{where}: --mirror {mirror} was asked but the measured fiducials are not mirrored against the"
                    f" design (the fit of the mirrored design has determinant {det:.4g} < 0): give them without --mirror"
                    if mirror
                    else f"{where}: the measured fiducials are a mirror image of the design (the affine fit's"
                    f" determinant is {det:.4g} < 0): a second side needs --mirror x or y"
                )
        a, t = _fit_similarity(d, m) if model == "similarity" else _fit_affine(d, m)
        miss = np.hypot(*((d @ a.T + t) - m).T)
        rmax, rms = float(miss.max()), float(np.sqrt(np.mean(miss**2)))
        allowance = ROUNDING * float(np.abs(f).max())
        if rmax > max_residual + allowance:
            worst = int(np.argmax(miss))
            raise InputError(
                f"{where}: the {model} fit misses fiducial {worst + 1} by {rmax:.4f} mm (rms {rms:.4f} mm),"
                f" more than the limit {max_residual:g} mm: the fiducials do not fit (check the measurements,"
                " or raise --fiducial-tolerance)"
            )
        a = a @ flip  # machine = fit(mirrored design)
        sv = np.linalg.svd(a, compute_uv=False)
        ppm = float(np.abs(sv - 1.0).max() * 1e6)
        if ppm > MAX_SCALE_PPM:
            raise InputError(
                f"{where}: the fit scales the board by {(sv[0] - 1) * 1e6:.0f} / {(sv[1] - 1) * 1e6:.0f} ppm, more"
                f" than {MAX_SCALE_PPM:g} ppm: the fiducials do not fit (design and measured in the same units?)"
            )
        source = {
            "from": "fiducials",
            "file": name,
            "fit": model,
            "fiducials": int(n),
            "residual_max": rmax,
            "residual_rms": rms,
            "max_residual": max_residual,
        }
        if mirror is not None:
            source["mirror"] = mirror
        return cls(a, t, source)

    def apply(self, xy) -> np.ndarray:
        """The (N, 2) points mapped to machine coordinates."""
        p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.ascontiguousarray(p @ self.a.T + self.t)

    def to_dict(self) -> dict:
        """The plan's record: ``matrix``, ``offset`` and ``source``."""
        return {"matrix": [list(r) for r in self.matrix], "offset": list(self.offset), "source": dict(self.source)}

    @classmethod
    def from_dict(cls, d) -> Transform:
        """A transform from its record (:meth:`to_dict`)."""
        if not isinstance(d, dict) or "matrix" not in d or "offset" not in d:
            raise InputError("a recorded transform needs its matrix and offset")
        try:
            return cls(d["matrix"], d["offset"], dict(d.get("source") or {"from": "matrix"}))
        except (TypeError, ValueError):
            raise InputError("the recorded transform's matrix or offset is not numbers") from None

    def describe(self) -> str:
        """One line for the summary."""
        s = self.source or {}
        if s.get("from") == "fiducials":
            flip = f" (design mirrored {s['mirror']})" if s.get("mirror") else ""
            return (
                f"{s.get('fit')} fit to {s.get('fiducials')} fiducials of {s.get('file')}{flip}: residual"
                f" {s.get('residual_max', 0.0):.4f} mm max, {s.get('residual_rms', 0.0):.4f} mm rms"
            )
        if s.get("from") == "options":
            parts = []
            sx, sy = s.get("scale_ppm") or (0.0, 0.0)
            if sx or sy:
                parts.append(f"scale {sx:g},{sy:g} ppm")
            if s.get("mirror"):
                parts.append(f"mirror {s['mirror']}")
            if s.get("rotate"):
                parts.append(f"rotate {s['rotate']:g}°")
            dx, dy = s.get("offset") or (0.0, 0.0)
            if dx or dy:
                parts.append(f"offset {dx:g},{dy:g} mm")
            return ", ".join(parts) or "identity"
        (a, b), (c, d) = self.matrix
        return f"matrix [[{a:.9g}, {b:.9g}], [{c:.9g}, {d:.9g}]], offset {self.offset[0]:g},{self.offset[1]:g} mm"


def _mirror(mirror) -> np.ndarray:
    """The matrix M of ``mirror``: None (identity), ``"x"`` (x negated) or ``"y"`` (y negated)."""
    if mirror is not None and (not isinstance(mirror, str) or mirror not in ("x", "y")):
        raise InputError(f"mirror must be x, y or None, got {mirror!r}")
    return np.diag([-1.0, 1.0] if mirror == "x" else [1.0, -1.0] if mirror == "y" else [1.0, 1.0])


def _rotation(deg: float) -> np.ndarray:
    q = deg % 360.0
    exact = {0.0: (1.0, 0.0), 90.0: (0.0, 1.0), 180.0: (-1.0, 0.0), 270.0: (0.0, -1.0)}
    c, s = exact.get(q, (math.cos(math.radians(deg)), math.sin(math.radians(deg))))
    return np.array([[c, -s], [s, c]])


def _fit_affine(d: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    dm, mm = d.mean(axis=0), m.mean(axis=0)
    x = np.column_stack([d - dm, np.ones(len(d))])
    sol, *_ = np.linalg.lstsq(x, m - mm, rcond=None)  # (3, 2): rows a^T and the centred offset
    a = sol[:2].T
    t = mm + sol[2] - a @ dm
    return a, t


def _fit_similarity(d: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``m ≈ [[p, -q], [q, p]]·d + t`` (rotation and one scale; no mirror)."""
    dm, mm = d.mean(axis=0), m.mean(axis=0)
    dc, mc = d - dm, m - mm
    den = float((dc**2).sum())
    p = float((dc[:, 0] * mc[:, 0] + dc[:, 1] * mc[:, 1]).sum()) / den
    q = float((dc[:, 0] * mc[:, 1] - dc[:, 1] * mc[:, 0]).sum()) / den
    a = np.array([[p, -q], [q, p]])
    return a, mm - a @ dm


def read_fiducials(path) -> np.ndarray:
    """The (n, 4) fiducials of a CSV ``design_x,design_y,measured_x,measured_y`` (header by those names)."""
    p = Path(os.fspath(path))
    text = read_option_text(p, "fiducials file")  # a regular file, bounded: a FIFO or /dev/zero is one line
    want = ["design_x", "design_y", "measured_x", "measured_y"]
    rows, cols = [], None
    for i, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = [f.strip().strip("\"'") for f in s.replace(";", ",").split(",")]
        if cols is None:
            names = [f.lower() for f in fields]
            if all(w in names for w in want):
                cols = [names.index(w) for w in want]
                continue
            cols = [0, 1, 2, 3]
        if len(fields) <= max(cols):
            raise InputError(f"{p}:{i}: {len(fields)} column(s), expected {', '.join(want)}")
        vals = []
        for c in cols:
            try:
                v = float(fields[c])
            except ValueError:
                raise InputError(f"{p}:{i}: {fields[c][:40]!r} is not a number") from None
            if not math.isfinite(v) or abs(v) > MAX_COORD:
                raise InputError(f"{p}:{i}: {fields[c][:40]!r} is not a finite coordinate within +-{MAX_COORD:g} mm")
            vals.append(v)
        rows.append(vals)
    if not rows:
        raise InputError(f"{p}: no fiducials (expected rows of {', '.join(want)})")
    return np.array(rows, dtype=np.float64)


def _parts(value) -> tuple[list, bool]:
    """The comma-separated fields of ``value`` (text), or its items (a pair), and whether it was text."""
    if isinstance(value, str):
        return [s.strip() for s in value.split(",")], True
    if isinstance(value, (list, tuple, np.ndarray)):
        return list(np.ravel(np.asarray(value, dtype=object))), False
    return [value], False


def parse_scale_ppm(value) -> tuple[float, float]:
    """``"SX"`` / ``"SX,SY"`` / a number / a pair as ``(sx, sy)`` parts per million."""
    parts, text = _parts(value)
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2:
        raise InputError(f"scale must be SX or SX,SY (ppm), got {value!r}")
    sx, sy = (_finite("scale ppm", v, text=text) for v in parts)
    return sx, sy


def parse_offset(value) -> tuple[float, float]:
    """``"DX,DY"`` / a pair as ``(dx, dy)`` mm."""
    parts, text = _parts(value)
    if len(parts) != 2:
        raise InputError(f"offset must be DX,DY (mm), got {value!r}")
    dx, dy = (_finite("offset", v, text=text) for v in parts)
    return dx, dy


def apply_transform(ps, transform: Transform | None):
    """``ps`` (a :class:`~coverplan.io.read.pointset.PointSet`) in machine coordinates, the transform in its meta.

    None returns ``ps`` unchanged.  A point set that already carries a transform is refused (it would be
    applied twice); so is one whose mapped coordinates leave +-MAX_COORD.
    """
    if transform is None:
        return ps
    if not isinstance(transform, Transform):
        raise InputError(f"transform must be a coverplan.io.read.transform.Transform, got {type(transform).__name__}")
    if not isinstance(ps, PointSet):
        raise InputError(f"a transform maps a coverplan.PointSet, got {type(ps).__name__}")
    if (ps.meta or {}).get("transform") is not None:
        raise InputError("the points are in machine coordinates already (a transform was applied when read)")
    xy = transform.apply(ps.xy)
    if not np.isfinite(xy).all() or (np.abs(xy) > MAX_COORD).any():
        raise InputError(f"the transformed points reach beyond +-{MAX_COORD:g} mm")
    meta = dict(ps.meta or {})
    meta["transform"] = transform.to_dict()
    return replace(  # any other field of the point set (e.g. its slots) is kept as it is
        ps,
        xy=xy,
        tool=np.asarray(ps.tool, dtype=np.int64).copy(),
        tools=[dict(t) for t in ps.tools],
        dwell=None if ps.dwell is None else np.asarray(ps.dwell, dtype=np.float64).copy(),
        meta=meta,
    )


def transform_of(record) -> Transform | None:
    """The transform recorded in a plan's ``input`` block (or a point set's meta), or None."""
    if not isinstance(record, dict) or record.get("transform") is None:
        return None
    return Transform.from_dict(record["transform"])
