"""Reading text input safely: bounded raw reads (gzip too), decoding, number fields, the reading limits.

Shared by the readers (:mod:`coverplan.io.read.points`, :mod:`coverplan.io.read.tsplib`,
:mod:`coverplan.io.read.excellon`); imports no machine model, only the limits of
:mod:`coverplan.resources`.
"""

from __future__ import annotations

import gzip
import math
import os
import re
import stat
import zlib
from dataclasses import dataclass
from pathlib import Path

from coverplan.exceptions import InputError
from coverplan.resources import MEMORY_BASE_MB, MEMORY_PER_POINT_BYTES, available_memory_mb

__all__ = ["MAX_LINE", "OPTION_FILE_MAX_BYTES", "ReadLimits", "read_limits", "read_option_text"]


#: Longest line a points file may have (characters); a longer one is refused.
MAX_LINE = 65536
#: Text bytes allowed per point on top of :data:`BYTES_SLACK` (comments, headers, wide CSV rows).
BYTES_PER_POINT = 128
BYTES_SLACK = 16 * 2**20
CHUNK = 1 << 20
#: Most bytes of an option file (a machine TOML, a tool map, fiducials): a few kB in practice.
OPTION_FILE_MAX_BYTES = 4 * 2**20

# lines that may hold a point: CSV / TSPLIB rows start with a number, Excellon hits with X or Y
_DATA_LINE = re.compile(rb"(?m)^[ \t]*[-+.0-9\"XY]")


@dataclass(frozen=True)
class ReadLimits:
    """How much a reader may take in before it refuses the input.

    Attributes
    ----------
    max_points
        Most points (None: no limit); counted while reading, before parsing.
    max_bytes
        Most bytes of text (after gzip); a regular file larger than this is
        refused from its size, before it is read.
    max_line
        Longest line, in characters.
    why
        What sets the limits, for the error line (e.g. ``"--max-memory 500
        MB allows about 330000 points with K = 2"``).
    """

    max_points: int | None = None
    max_bytes: int | None = None
    max_line: int = MAX_LINE
    why: str = ""

    @classmethod
    def for_points(cls, max_points: int, why: str = "", memory_bytes: float | None = None) -> ReadLimits:
        """Limits for at most ``max_points`` points: text bytes in proportion, at most a quarter of
        ``memory_bytes`` (the text, its lines and the parsed arrays live at once)."""
        max_points = max(0, int(max_points))
        nbytes = BYTES_SLACK + BYTES_PER_POINT * max_points
        if memory_bytes is not None:
            nbytes = min(nbytes, max(CHUNK, int(memory_bytes / 4)))
        return cls(max_points, nbytes, MAX_LINE, why or f"the limit is {max_points} points")


def read_limits(max_memory_mb: float | None = None, heads: int = 1) -> ReadLimits:
    """Reading limits from the planner's memory model for K = ``heads`` heads.

    ``max_memory_mb`` None: the memory available now (K = 1 by default, the
    loosest estimate, so that only inputs no plan could be made of are
    refused at reading).  The model is
    :func:`coverplan.resources.estimate_memory_mb`.
    """
    heads = max(1, int(heads))
    if max_memory_mb is None:
        limit = available_memory_mb()
        if limit is None:
            return ReadLimits(why="no memory limit could be read")
        what = f"the memory available now ({limit:.0f} MB)"
    else:
        limit = float(max_memory_mb)
        if limit == math.inf:
            return ReadLimits(why="--max-memory inf: no limit")
        what = f"--max-memory {limit:g} MB"
    per = MEMORY_PER_POINT_BYTES * (1.0 + heads / 4.0) / 2**20
    n = int(max(0.0, limit - MEMORY_BASE_MB) / per)
    if n == 0:
        why = f"{what} allows no points (the planner alone needs about {MEMORY_BASE_MB:.0f} MB)"
    else:
        why = f"{what} allows about {n} points with K = {heads}"
    return ReadLimits.for_points(n, why, memory_bytes=limit * 2**20)


def _excerpt(s, n: int = 60) -> str:
    """At most ``n`` characters of ``s`` (text or bytes), with "…" when cut; an error never echoes more."""
    if isinstance(s, (bytes, bytearray)):
        s = bytes(s[: 4 * n]).decode("utf-8", "replace")
    s = str(s)
    return s if len(s) <= n else s[:n] + "…"


def _size(n: int) -> str:
    if n >= 2**30:
        return f"{n / 2**30:.2f} GB"
    if n >= 2**20:
        return f"{n / 2**20:.2f} MB"
    return f"{n} bytes"


def _read_bytes(path: Path, limits: ReadLimits | None = None, *, what: str | None = None) -> bytes:
    """Read a file (gzip too), counting as it reads; every OS error becomes an :class:`InputError`.

    Refused before the memory is spent: a regular file larger than
    ``limits.max_bytes`` (from its size, unread), more text than that (a
    gzip bomb, an endless stream such as ``/dev/zero`` or a FIFO), more lines
    that may hold a point than ``limits.max_points``, a line longer than
    ``limits.max_line``, and binary data (a NUL byte, seen in the first chunk
    that has one).

    ``what`` names an option file (``"tool map"``): it must be a regular file
    (a FIFO, a device or a socket is refused unread, never waited on), and
    the messages name it so.
    """
    limits = limits or ReadLimits()
    why = f"; {limits.why}" if limits.why else ""
    noun = what or "file"
    try:
        if path.is_dir():
            raise InputError(f"{path}: is a directory, not a {noun}")
        if what is None:
            fh = open(path, "rb")
        else:  # refused unopened when not a regular file; opened without waiting for a FIFO's writer, checked again
            if not stat.S_ISREG(os.stat(path).st_mode):
                raise InputError(f"{path}: is not a regular file (a FIFO, device or socket); the {what} must be a file")
            fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
            try:
                mode = os.fstat(fd).st_mode
            except OSError:
                os.close(fd)
                raise
            if not stat.S_ISREG(mode):
                os.close(fd)
                raise InputError(f"{path}: is not a regular file (a FIFO, device or socket); the {what} must be a file")
            if hasattr(os, "set_blocking"):
                os.set_blocking(fd, True)
            fh = os.fdopen(fd, "rb")
        with fh:
            head = fh.read(2)
            zipped = head == b"\x1f\x8b"
            try:
                st = os.fstat(fh.fileno())
                size = st.st_size if stat.S_ISREG(st.st_mode) else None
            except OSError:
                size = None
            if size is not None and not zipped and limits.max_bytes is not None and size > limits.max_bytes:
                raise InputError(
                    f"{path}: {_size(size)} is more than the {_size(limits.max_bytes)} of text this run may read{why}"
                )
            if zipped:
                if size is not None:
                    fh.seek(0)
                src = gzip.GzipFile(fileobj=fh if size is not None else _Prefixed(head, fh), mode="rb")
                return _stream(path, src, b"", limits, why, noun)
            return _stream(path, fh, head, limits, why, noun)
    except InputError:
        raise
    except FileNotFoundError:
        raise InputError(f"{path}: no such {noun}") from None
    except PermissionError:
        raise InputError(f"{path}: permission denied (cannot read the {noun})") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a {noun}") from None
    except (EOFError, zlib.error, gzip.BadGzipFile) as e:
        raise InputError(f"{path}: broken gzip file: {_excerpt(e, 120)}") from None
    except OSError as e:
        raise InputError(f"{path}: cannot read the {noun}: {e.strerror or _excerpt(e, 120)}") from None


def read_option_text(path, what: str, *, max_bytes: int = OPTION_FILE_MAX_BYTES) -> str:
    """The UTF-8 text of an option file (``what``: "machine file", "tool map", "fiducials file"), read bounded.

    One reader for every file an option names: a regular file only (a FIFO or a device is refused
    unread), at most ``max_bytes``, lines of at most :data:`MAX_LINE` characters, no NUL byte, UTF-8
    (a byte-order mark is dropped).  Every problem is one :class:`InputError` line naming the file.
    """
    p = Path(os.fspath(path))
    limits = ReadLimits(None, max_bytes, MAX_LINE, f"a {what} is at most {_size(max_bytes)}")
    return _decode(p, _read_bytes(p, limits, what=what))


class _Prefixed:
    """A non-seekable stream with its first bytes (already read) put back in front."""

    def __init__(self, head: bytes, fh):
        self.head, self.fh = head, fh

    def read(self, n=-1):
        if self.head:
            out, self.head = self.head, b""
            if n is None or n < 0:
                return out + self.fh.read()
            return out + self.fh.read(max(0, n - len(out)))
        return self.fh.read(n)


def _stream(path: Path, src, first: bytes, limits: ReadLimits, why: str, noun: str = "file") -> bytes:
    chunks: list[bytes] = []
    total = 0
    carry = b""  # the unfinished last line
    lineno = 1  # the line number carry starts on
    count = 0  # lines that may hold a point
    max_line = limits.max_line
    cap_points = None if limits.max_points is None else limits.max_points + 1  # + a header "X,Y"
    chunk = first
    cr_only = None  # old Mac line ends (CR only): decided by the first chunk that ends a line
    while True:
        if not chunk:
            chunk = src.read(CHUNK)
            if not chunk:
                break
        total += len(chunk)
        if cr_only is None and (b"\n" in chunk or b"\r" in chunk):
            cr_only = b"\n" not in chunk
        if cr_only:
            chunk = chunk.replace(b"\r", b"\n")
        if limits.max_bytes is not None and total > limits.max_bytes:
            raise InputError(
                f"{path}: more than the {_size(limits.max_bytes)} of text this run may read "
                f"(stopped at line {lineno}){why}"
            )
        nul = chunk.find(b"\x00")
        if nul >= 0:
            line = lineno + carry.count(b"\n") + chunk.count(b"\n", 0, nul)
            raise InputError(f"{path}:{line}: binary data (NUL byte), not a text file")
        buf = carry + chunk
        last = buf.rfind(b"\n")
        if last >= 0:
            done, carry = buf[: last + 1], buf[last + 1 :]
            if len(done) > max_line:
                _check_lines(path, done, lineno, max_line, noun)
            count += len(_DATA_LINE.findall(done))
            lineno += done.count(b"\n")
        else:
            carry = buf
        if len(carry) > max_line:
            raise InputError(
                f"{path}:{lineno}: a line longer than {max_line} characters ({_excerpt(carry)!r}), not a {_kind(noun)}"
            )
        if cap_points is not None and count > cap_points:
            raise InputError(f"{path}: more than {limits.max_points} points (stopped at line {lineno}){why}")
        chunks.append(chunk)
        chunk = b""
    if carry and _DATA_LINE.match(carry):
        count += 1
    if cap_points is not None and count > cap_points:
        raise InputError(f"{path}: more than {limits.max_points} points{why}")
    return b"".join(chunks)


def _kind(noun: str) -> str:
    return "points file" if noun == "file" else noun


def _check_lines(path, done: bytes, lineno: int, max_line: int, noun: str = "file") -> None:
    for i, ln in enumerate(done.split(b"\n")):
        if len(ln) > max_line:
            raise InputError(
                f"{path}:{lineno + i}: a line longer than {max_line} characters ({_excerpt(ln)!r}), not a {_kind(noun)}"
            )


def _decode(path: Path, data: bytes, *, strict: bool = True) -> str:
    """Decode file contents as text; refuse binary data with a clear message."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise InputError(f"{path}:{line}: binary data (NUL byte), not a text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        if not strict:
            return data.decode("latin-1")
        line = data.count(b"\n", 0, e.start) + 1
        raise InputError(f"{path}:{line}: undecodable byte 0x{data[e.start]:02x}, not a UTF-8 text file") from None


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _check_value(path, lineno, s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        if s == "":
            raise InputError(f"{path}:{lineno}: empty field, expected a number") from None
        raise InputError(f"{path}:{lineno}: {_excerpt(s)!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{path}:{lineno}: {_excerpt(s)!r} is not a finite number")
    return v
