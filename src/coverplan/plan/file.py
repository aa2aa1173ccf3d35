"""Reading a plan file: bounded (size, NUL bytes, nesting), as a dict exactly as written or as a :class:`Plan`."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from coverplan.exceptions import InputError
from coverplan.plan.records import Plan
from coverplan.resources import available_memory_mb

__all__ = ["MAX_PLAN_BYTES", "read_plan", "read_plan_json"]


def read_plan(path) -> Plan:
    """A plan file read into a :class:`Plan` (raises :class:`InputError` when it is not one)."""
    return Plan.from_dict(read_plan_json(path))


#: The largest plan file read (bytes); a plan of 10^7 points with K = 8 is about 600 MB.
MAX_PLAN_BYTES = 2 * 2**30


def read_plan_json(path, *, max_bytes: int | None = None) -> dict:
    """The plan file as a dict, exactly as written.

    Raises :class:`InputError` (the file is not a plan at all) when it cannot
    be read, is larger than ``max_bytes`` (default :data:`MAX_PLAN_BYTES`, or
    a tenth of the memory available, whichever is smaller), holds binary
    data, is not JSON (nesting too deep for the parser included) or is not a
    JSON object.  The size is checked before reading, and the read stops at
    the cap, so an endless stream (``/dev/zero``, a FIFO) ends too.
    """
    path = Path(path)
    cap = _plan_cap() if max_bytes is None else int(max_bytes)
    try:
        if path.is_dir():
            raise InputError(f"{path}: is a directory, not a plan file")
        with open(path, "rb") as fh:
            try:
                size = os.fstat(fh.fileno()).st_size if stat.S_ISREG(os.fstat(fh.fileno()).st_mode) else None
            except OSError:
                size = None
            if size is not None and size > cap:
                raise InputError(f"{path}: {_mb(size)} is larger than the {_mb(cap)} a plan file may have")
            chunks, total = [], 0
            while True:
                chunk = fh.read(1 << 20)
                if not chunk:
                    break
                if b"\x00" in chunk:
                    raise InputError(f"{path}: binary data (NUL byte), not a JSON plan")
                total += len(chunk)
                if total > cap:
                    raise InputError(f"{path}: more than the {_mb(cap)} a plan file may have, not a plan")
                chunks.append(chunk)
    except InputError:
        raise
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        d = json.loads(b"".join(chunks))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not a JSON plan: {str(e)[:200]}") from None
    except RecursionError:
        raise InputError(f"{path}: not a JSON plan: nested too deeply") from None
    except (MemoryError, ValueError) as e:  # ValueError: e.g. an integer of too many digits
        raise InputError(f"{path}: not a JSON plan: {type(e).__name__}: {str(e)[:200]}") from None
    if not isinstance(d, dict):
        raise InputError(f"{path}: not a JSON plan object (the document is a {type(d).__name__})")
    return d


def _plan_cap() -> int:
    """A tenth of the memory available now, at most MAX_PLAN_BYTES."""
    mb = available_memory_mb()
    return MAX_PLAN_BYTES if mb is None else min(MAX_PLAN_BYTES, int(round(mb * 1024)) * 1024 // 10)


def _mb(n: int) -> str:
    return f"{n / 2**20:.1f} MB" if n >= 2**20 else f"{n} bytes"
