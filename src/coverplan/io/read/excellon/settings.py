"""The settings of a reading (units, number format, zero suppression) and where each comes from.

* **Overrides**: :func:`parse_number_format`, :func:`_norm_units` and
  :func:`_norm_zeros` check them; :func:`_forced` puts them in gerbonara's
  terms.
* **Side files**: :func:`_side_settings` reads the Allegro ``nc_param.txt`` or
  ``ncdrill.log`` beside the drill file (:func:`_side_files`: the exact names,
  else renamed ones sharing the drill file's prefix) for the number format,
  units and zeros, and the log for its tool table (:class:`_Side`).
* **Sources**: :func:`_tracked_settings` is gerbonara's settings object noting
  what the parser sets while it reads, so that :func:`_setting_sources` tells
  an override, the file, a side file, gerbonara's implicit 2.4 or a default;
  :func:`_allegro_default_applies` says when Allegro's default 2.5 reads a file
  instead; :func:`_stated_units` reads the units the text states.
* **Missing settings**: :class:`_NoFormat` and :class:`_NoUnits`, the errors
  the reading answers with the overrides that read the file.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from coverplan.exceptions import InputError
from coverplan.io.read.excellon.prepare import _Pre

__all__ = ["parse_number_format"]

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
            raise InputError(f"{source} must be (integer_digits, decimal_digits), got {value!r}") from None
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


def _tracked_settings(base, forced: dict):
    """A gerbonara FileSettings that keeps the ``forced`` fields and logs what the file sets.

    ``_log`` maps ``unit``, ``zeros`` and ``number_format`` to the values the
    parser assigned while reading (after :attr:`_armed` is set);
    ``_implicit`` is set by the parser's warning about gerbonara's implicit
    2.4 format, so an assignment made right after it is known as a guess.
    """
    # lazy: gerbonara loads only for Excellon files
    from gerbonara.cam import FileSettings

    class _Tracked(FileSettings):
        def __setattr__(self, name, value):
            if name in forced:
                value = forced[name]
            if name in ("unit", "zeros", "number_format") and self.__dict__.get("_armed"):
                implicit = name == "number_format" and self.__dict__.get("_implicit", False)
                self.__dict__["_log"].setdefault(name, []).append((value, implicit))
                self.__dict__["_implicit"] = False
            super().__setattr__(name, value)

    s = _Tracked()
    s.__dict__["_log"] = {}
    s.__dict__["_armed"] = False
    if base is not None:
        for k in ("notation", "unit", "zeros", "number_format"):
            setattr(s, k, getattr(base, k))
    else:
        s.number_format = (None, None)
        s.zeros = "leading"
    for k, v in forced.items():
        setattr(s, k, v)
    s.__dict__["_armed"] = True
    return s


class _NoFormat(InputError):
    """Coordinates without a decimal point and no number format anywhere."""


class _NoUnits(InputError):
    """The file states no units."""


@dataclass
class _Side:
    base: object = None
    external_tools: dict | None = None
    used: str | None = None


def _side_settings(path: Path) -> _Side:
    # lazy: gerbonara loads only for Excellon files
    from gerbonara.excellon import parse_allegro_logfile, parse_allegro_ncparam

    side = _Side()
    for sf in _side_files(path):
        try:
            side_text = sf.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        try:
            s = parse_allegro_ncparam(side_text)
        except Exception as e:
            raise InputError(f"{sf}: cannot read Allegro parameter file: {e}") from None
        if side.base is None and s.number_format != (None, None) and None not in s.number_format:
            side.base = s
            side.used = str(sf)
        if sf.name.lower().endswith("ncdrill.log") and side.external_tools is None:
            try:
                side.external_tools = parse_allegro_logfile(side_text) or None
            except Exception:
                side.external_tools = None
    return side


def _setting_sources(forced: dict, log: dict, side: _Side) -> dict:
    """Where each of ``units``, ``number_format`` and ``zeros`` came from.

    An override, the file (a value the parser set, not gerbonara's implicit
    2.4), the side file, gerbonara's implicit 2.4, or a default.
    """
    base = side.base
    sources = {}
    for key, name in (("unit", "units"), ("number_format", "number_format"), ("zeros", "zeros")):
        if key in forced:
            sources[name] = "override"
        elif log.get(key) and not log[key][-1][1]:
            sources[name] = "file"
        elif base is not None and getattr(base, key, None) is not None:
            sources[name] = f"side file {Path(side.used).name}" if side.used else "side file"
        elif log.get(key):
            sources[name] = "implicit 2.4 (bare INCH, no format in the file)"
        else:
            sources[name] = "default"
    return sources


def _allegro_default_applies(sources: dict, parser) -> bool:
    """An Allegro file in inch with fixed-width coordinates read with gerbonara's implicit 2.4 format."""
    # lazy: gerbonara loads only for Excellon files
    from gerbonara.utils import Inch

    st = parser.settings
    return (
        sources["number_format"].startswith("implicit")
        and "allegro" in parser.generator_hints
        and st.unit == Inch
        and st._file_has_fixed_width_coordinates
    )


def _unit_obj(name):
    # lazy: gerbonara loads only for Excellon files
    from gerbonara.utils import MM, Inch

    return MM if name == "mm" else Inch


def _stated_units(pre: _Pre, side: _Side) -> str | None:
    """The units the file (or its side file) states, read from the text."""
    # lazy: gerbonara loads only for Excellon files
    from gerbonara.utils import MM, Inch

    if side.base is not None and side.base.unit in (MM, Inch):
        return "mm" if side.base.unit == MM else "inch"
    m = re.search(r"^(METRIC|M71|INCH|M72)\b", pre.text, re.MULTILINE)
    if m:
        return "mm" if m[1] in ("METRIC", "M71") else "inch"
    m = re.search(r"^;FORMAT=\{[^}]*/ (inch|metric|mm) /", pre.text, re.MULTILINE)
    if m:
        return "inch" if m[1] == "inch" else "mm"
    return None


def _forced(over: dict) -> dict:
    """Overrides (``unit`` "mm"/"inch", ``number_format``, ``zeros``) in gerbonara's terms."""
    f = {}
    if over.get("unit") is not None:
        f["unit"] = _unit_obj(over["unit"])
    if over.get("number_format") is not None:
        f["number_format"] = tuple(over["number_format"])
    if over.get("zeros") is not None:
        f["zeros"] = over["zeros"]
    return f
