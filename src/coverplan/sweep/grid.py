"""The grid of a sweep: parameter values, the tasks (input x K x s_min x delta) and their ids."""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Sequence
from pathlib import Path

from coverplan.choices import OBJECTIVES as _ALL
from coverplan.exceptions import InputError
from coverplan.io.write.files import resolved

#: the objectives a sweep offers (the registry's entries marked ``in_sweep``)
OBJECTIVES = tuple(name for name, o in _ALL.items() if o.in_sweep)

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RANGE = re.compile(rf"^\s*({_NUMBER})\s*:\s*({_NUMBER})\s*(?::\s*({_NUMBER})\s*)?$")


def parse_values(text: str | Sequence, *, kind: type = float, name: str = "value") -> list:
    """Parse a parameter grid: ``"1,2,3,4"`` or ``"start:stop[:step]"`` (both ends included).

    Parameters
    ----------
    text
        ``"60:120:12"`` gives ``[60, 72, 84, 96, 108, 120]``; ``"4,8"`` gives
        ``[4, 8]``; ``"8"`` gives ``[8]``.  The step of a range defaults to 1
        and must be > 0; ``stop`` is included when it lies on the grid (to
        within 1e-9 of a step).  A list or tuple of numbers is accepted as is.
    kind
        ``float`` (default) or ``int``; with ``int`` every value must be whole.
    name
        Name of the option, for the error message.

    Returns
    -------
    list
        The values in the order given, duplicates removed.

    Raises
    ------
    InputError
        Empty text, a field that is not a number, a range with a step <= 0 or
        ``stop < start``, a non-whole value for ``kind=int``, more than 10 000
        values.
    """
    if kind not in (int, float):
        raise TypeError("kind must be int or float")
    if isinstance(text, (list, tuple)):
        raw = [float(v) for v in text]
    else:
        s = str(text).strip()
        if not s:
            raise InputError(f"{name}: empty; give a list like 1,2,4 or a range like 60:120:12")
        m = _RANGE.match(s)
        if m:
            start, stop = float(m.group(1)), float(m.group(2))
            step = float(m.group(3)) if m.group(3) is not None else 1.0
            if not all(math.isfinite(v) for v in (start, stop, step)):
                raise InputError(f"{name}: {s!r}: the range must be finite")
            if step <= 0:
                raise InputError(f"{name}: {s!r}: the step of a range must be > 0")
            if stop < start:
                raise InputError(f"{name}: {s!r}: the range ends before it starts")
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            if count > 10_000:
                raise InputError(f"{name}: {s!r}: {count} values, more than 10000")
            raw = [start + i * step for i in range(count)]
            raw = [round(v, 9) for v in raw]
        else:
            raw = []
            for part in s.split(","):
                p = part.strip()
                if not p:
                    raise InputError(f"{name}: {s!r}: an empty field; give a list like 1,2,4 or a range like 60:120:12")
                if not re.fullmatch(_NUMBER, p):
                    raise InputError(f"{name}: {s!r}: {p!r} is not a number")
                raw.append(float(p))
    out: list = []
    for v in raw:
        if not math.isfinite(v):
            raise InputError(f"{name}: {v!r} is not a finite number")
        if kind is int:
            if v != int(v):
                raise InputError(f"{name}: {v:g} is not a whole number")
            v = int(v)
        if v not in out:
            out.append(v)
    if not out:
        raise InputError(f"{name}: no values")
    return out


def _labels(inputs: Sequence[Path]) -> list[str]:
    """Short unique names of the inputs (file stems, with the parent folder or an index on a clash)."""
    stems = [Path(p).stem for p in inputs]
    out = []
    for i, p in enumerate(inputs):
        s = stems[i]
        if stems.count(s) > 1:
            s = f"{Path(p).parent.name}_{s}" if Path(p).parent.name else s
            if [f"{Path(q).parent.name}_{stems[j]}" for j, q in enumerate(inputs)].count(s) > 1:
                s = f"{s}_{i}"
        out.append(re.sub(r"[^A-Za-z0-9._-]+", "_", s))
    return out


def _task_id(task: dict) -> str:
    keys = (
        "path",
        "content",
        "fit",
        "tools",
        "robots",
        "s_min",
        "delta",
        "split",
        "seed",
        "time_limit",
        "objective",
        "weight",
        "spec_dict",
        "spacing",
    )
    blob = json.dumps({k: task.get(k) for k in keys}, sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


def content_digest(path) -> str | None:
    """SHA-256 of the file's bytes (None when it cannot be read: its tasks fail as bad input)."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except (OSError, RuntimeError):
        return None
    return h.hexdigest()


def _same_files(inputs) -> None:
    """Refuse two inputs that are one file (a symlink or a second name of the same file)."""
    seen: dict = {}
    for p in inputs:
        try:
            st = Path(p).stat()
            key = (st.st_dev, st.st_ino)
        except OSError:
            key = resolved(p)
        if key in seen:
            raise InputError(f"{p}: is the same file as {seen[key]}; give each board once")
        seen[key] = p


def _make_tasks(
    inputs, heads, s_min, delta, *, split, seed, time_limit, fit, objective, spec, weight, tools, spacing="gantry"
):

    _same_files(inputs)
    names = _labels(inputs)
    spec_dict = spec.to_dict() if spec is not None else None
    tasks = []
    for path, name in zip(inputs, names, strict=True):
        digest = content_digest(path)  # a changed file is planned again
        for k in heads:
            for s in s_min:
                for d in delta:
                    t = {
                        "path": str(resolved(Path(path).expanduser())),
                        "content": digest,
                        "input": str(path),
                        "name": name,
                        "fit": fit,
                        "tools": tools,
                        "robots": int(k),
                        "s_min": float(s),
                        "delta": float(d),
                        "split": split,
                        "seed": int(seed),
                        "time_limit": time_limit,
                        "objective": objective,
                        "weight": float(weight),
                        "spec": spec,
                        "spec_dict": spec_dict,
                        "spacing": spacing,
                    }
                    t["task"] = _task_id(t)
                    tasks.append(t)
    return tasks, names
