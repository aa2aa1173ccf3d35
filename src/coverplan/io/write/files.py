"""Files that are never half-written: target checks and the all-or-nothing commit of several outputs.

:func:`commit_files` writes every file of a run to a temporary beside its
target (``.NAME.coverplan-PID.tmp``, flushed and synced), and only when all
are complete renames them into place with :func:`os.replace`.  On any
failure before the renames the temporaries are removed and existing files
are intact.  A run killed outright (SIGKILL) may leave temporaries; their
name carries the process id, and a later commit into the same folder removes
those whose process is gone (:func:`remove_stale_temporaries`).
"""

from __future__ import annotations

import os
import re
import signal
import stat
import threading
from pathlib import Path

from coverplan.exceptions import InputError

__all__ = [
    "atomic_write",
    "check_target",
    "commit_files",
    "distinct_targets",
    "earlier_set",
    "remove_stale_temporaries",
    "resolved",
    "temporary_name",
]

_TMP = re.compile(r"^\..+\.coverplan-(\d+)\.tmp$")


#: Longest file name (bytes) when the file system does not say.
NAME_MAX = 255


def temporary_name(path: Path) -> str:
    """The name of the temporary :func:`commit_files` writes beside ``path``."""
    return f".{path.name}.coverplan-{os.getpid()}.tmp"


def resolved(path) -> Path:
    """``path`` with its symlinks resolved; a symlink loop is bad input (one line), not an internal error."""
    p = Path(os.fspath(path))
    try:
        return p.resolve()
    except (RuntimeError, OSError) as e:
        why = "a symlink loop" if isinstance(e, RuntimeError) or getattr(e, "errno", None) == 40 else str(e)
        raise InputError(f"{p}: cannot be followed ({why})") from None


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return NAME_MAX


def check_target(path: Path, what: str, *, force: bool = False, folder_may_be_missing: bool = False) -> None:
    """Refuse, before any work, a target that cannot be written or would replace a file without ``force``.

    Also refused whatever ``force`` says: a target that is not a regular file
    (a FIFO, a device, a socket: never replaced by a file), a name whose
    temporary (:func:`temporary_name`) would not fit the file system's name
    limit, and a symlink loop.
    """
    p = Path(os.fspath(path))
    if str(p) in ("", "."):
        raise InputError(f"the {what} needs a file name")
    parent0 = p.parent if str(p.parent) else Path(".")
    limit = _name_max(next((a for a in (parent0, *parent0.parents) if os.path.exists(a)), Path(".")))
    need = len(os.fsencode(temporary_name(p)))
    if need > limit:
        raise InputError(
            f"{p}: the name is too long for the {what} ({len(os.fsencode(p.name))} bytes; its temporary"
            f" needs {need} of at most {limit})"
        )
    for missing in (a for a in (parent0, *parent0.parents) if not os.path.exists(a)):  # folders the commit makes
        if len(os.fsencode(missing.name)) > limit:
            raise InputError(
                f"{missing}: the folder name is too long for the {what} ({len(os.fsencode(missing.name))} bytes"
                f" of at most {limit})"
            )
    resolved(p)
    if p.is_dir():
        raise InputError(f"{p}: is a directory, expected a file name for the {what}")
    try:
        st = os.stat(p)
    except OSError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise InputError(f"{p}: is not a regular file (a FIFO, device or socket); the {what} needs a file name")
    if (p.exists() or p.is_symlink()) and not force:
        raise InputError(f"{p}: the {what} exists already; use --force to overwrite it")
    parent = p.parent if str(p.parent) else Path(".")
    if folder_may_be_missing and not parent.exists():
        parent = next((a for a in parent.parents if a.exists()), Path("."))
    if not parent.is_dir():
        raise InputError(f"{p}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{p}: the folder {parent} is not writable")
    if parent.exists():
        _probe(parent, p)


def _probe(folder: Path, p: Path) -> None:
    """Create and remove a file in ``folder``: the rights alone say nothing for root or on /proc, /sys.

    The probe is the temporary's own name (none exists before the commit): it needs no longer a name than
    the temporary, so a target whose temporary fits the name limit is never refused for its probe.
    """
    probe = folder / temporary_name(p)
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except FileExistsError:
        return  # a name taken: the folder takes files
    except OSError as e:
        raise InputError(f"{p}: no file can be written in the folder {folder} ({e.strerror})") from None
    os.close(fd)
    try:
        os.unlink(probe)
    except OSError:
        pass


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(folder: Path) -> int:
    """Remove ``.NAME.coverplan-PID.tmp`` files in ``folder`` whose process is gone; returns how many."""
    n = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for e in entries:
        m = _TMP.match(e.name)
        if m and not _alive(int(m.group(1))):
            try:
                os.unlink(e.path)
                n += 1
            except OSError:
                pass
    return n


class _signals_held:
    """Hold SIGINT and SIGTERM back (on the main thread) for the duration; they are delivered after it."""

    def __enter__(self):

        self.held = threading.current_thread() is threading.main_thread() and hasattr(signal, "pthread_sigmask")
        if self.held:
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        return self

    def __exit__(self, *exc):
        if self.held:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


def commit_files(files, *, force: bool = False, on_committed=None, remove=()) -> list[Path]:
    """Write all ``(path, data)`` or ``(path, data, mode)`` entries, or none of them (see the module notes).

    ``mode`` (e.g. 0o755 for a script) is applied to the file; None keeps the default.
    SIGINT and SIGTERM are held back while the files are renamed into place;
    ``on_committed()`` runs once all are in place, before a held signal is
    delivered (the caller can then treat it as arriving after the run).

    ``remove`` names files of an earlier set that the new one does not replace
    (:func:`earlier_set`): they go in the same commit.  Each is first renamed
    aside (to a temporary name beside it), then the new files are renamed into
    place, then the set-aside files are deleted; a failure before the new files
    are in place puts every set-aside file back, so the old set stays whole.

    Folders of the targets are created when missing (and removed again on
    failure when this call created them).

    Returns
    -------
    list of Path
        The files of ``remove`` that were removed (those still there).

    Raises
    ------
    InputError
        A target exists (without ``force``) or cannot be written, or a file of
        ``remove`` cannot be removed; nothing of this call is left behind.
    """
    made_dirs: list[Path] = []
    temps: list[tuple[Path, Path]] = []
    aside: list[tuple[Path, Path]] = []
    done = False
    try:
        for entry in files:
            path, data = Path(os.fspath(entry[0])), entry[1]
            mode = entry[2] if len(entry) > 2 else None
            parent = path.parent if str(path.parent) else Path(".")
            if not parent.exists():
                missing = [parent, *[a for a in parent.parents if not a.exists()]]
                try:
                    parent.mkdir(parents=True, exist_ok=True)
                except OSError as e:
                    raise InputError(f"cannot create the folder {parent}: {e.strerror or e}") from None
                made_dirs.extend(reversed(missing))
            remove_stale_temporaries(parent)
            if not force and (path.exists() or path.is_symlink()):
                raise InputError(f"{path} already exists; refusing to overwrite it")
            tmp = parent / temporary_name(path)
            temps.append((tmp, path))
            try:
                with open(tmp, "wb") as f:
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
                if mode is not None:
                    os.chmod(tmp, mode)
            except OSError as e:
                raise InputError(f"cannot write {path}: {e.strerror or e}") from None
        with _signals_held():  # the renames are not cut in two by SIGINT / SIGTERM
            for old in remove:
                old = Path(os.fspath(old))
                if not (old.exists() or old.is_symlink()):
                    continue
                parked = old.parent / temporary_name(old)
                try:
                    os.replace(old, parked)
                except OSError as e:
                    raise InputError(f"cannot remove {old} (a file of an earlier set): {e.strerror or e}") from None
                aside.append((parked, old))
            for tmp, path in temps:
                try:
                    os.replace(tmp, path)
                except OSError as e:
                    raise InputError(f"cannot write {path}: {e.strerror or e}") from None
            done = True
            if on_committed is not None:
                on_committed()
    finally:
        for tmp, _ in temps:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        for parked, old in aside:
            try:
                if done:
                    os.unlink(parked)
                else:
                    os.replace(parked, old)
            except OSError:
                pass  # a set-aside file left over carries this process's id: a later commit removes it
        if not done:
            for d in reversed(made_dirs):
                try:
                    d.rmdir()
                except OSError:
                    pass
    return [old for _, old in aside]


def earlier_set(folder, pattern, keep=()) -> list[Path]:
    """Files in ``folder`` whose names match ``pattern`` (a regular expression, the whole name) but not ``keep``.

    What an earlier run of an output that writes a set of files into a folder of its own (one program a
    head, the LinuxCNC configuration, a sweep's plots) left there that the new set does not replace:
    only regular files and symlinks of coverplan's own naming pattern, never a folder or anything else.
    """
    folder = Path(os.fspath(folder))
    rx = re.compile(pattern)
    kept = {Path(os.fspath(k)).name for k in keep if Path(os.fspath(k)).parent == folder}
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return []
    out = []
    for e in entries:
        if e.name in kept or not rx.fullmatch(e.name) or _TMP.match(e.name):
            continue
        try:
            st = os.lstat(e.path)
        except OSError:
            continue
        if stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode):
            out.append(folder / e.name)
    return out


def _identity(path) -> tuple[Path, tuple[int, int] | None]:
    """``path`` resolved, and the (device, inode) of the file it names when it exists (a hard link: the same)."""
    r = resolved(path)
    try:
        st = os.stat(r)
    except OSError:
        return r, None
    return r, (st.st_dev, st.st_ino)


def distinct_targets(out: dict, inputs=(), *, removed=()) -> None:
    """Refuse two outputs that are one file, or an output that is an input.

    One file: the same path after symlinks, or the same inode (a hard link).
    ``out`` maps an output's name to its path or a list of paths; ``inputs``
    are every file the call reads; ``removed`` maps an output's name to the
    files of an earlier set it would remove (:func:`earlier_set`), which
    may not be inputs either.
    """
    seen: dict[object, str] = {}
    for key, val in out.items():
        for f in val if isinstance(val, list) else [val]:
            r, ino = _identity(f)
            for k in (r, ino):
                if k is not None and k in seen:
                    raise InputError(f"{f}: named for two outputs ({seen[k]} and {key}); give each its own file")
            seen[r] = key
            if ino is not None:
                seen[ino] = key
    gone: dict[object, str] = {}
    for key, val in dict(removed).items():
        for f in val:
            r, ino = _identity(f)
            gone[r] = key
            if ino is not None:
                gone[ino] = key
    for src in inputs:
        r, ino = _identity(src)
        for k in (r, ino):
            if k is not None and k in seen:
                raise InputError(f"{src}: is the input; the {seen[k]} output would replace it")
            if k is not None and k in gone:
                raise InputError(
                    f"{src}: is the input; writing the {gone[k]} output would remove it (a file of an earlier set)"
                )


def atomic_write(path, data, *, force: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: :func:`commit_files` of one file.

    The data goes to a temporary beside ``path``, which is flushed, synced and
    renamed over it; on any failure the temporary is removed and an existing
    ``path`` is left intact.  An existing file keeps its permissions.

    Parameters
    ----------
    path : str or os.PathLike
        Target file; its folder must exist.
    data : str or bytes
        Content (str is written as UTF-8).
    force : bool
        Overwrite an existing file (default).  If False and ``path`` exists,
        raise :class:`InputError`.

    Raises
    ------
    InputError
        If the file exists and ``force`` is False, or the folder is missing
        or not writable, or ``path`` is a folder.
    """
    p = Path(os.fspath(path))
    if isinstance(data, str):
        data = data.encode("utf-8")
    elif not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError("data must be str or bytes")
    if p.is_dir():
        raise InputError(f"cannot write {p}: it is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise InputError(f"cannot write {p}: directory {parent} does not exist")
    if not parent.is_dir():
        raise InputError(f"cannot write {p}: {parent} is not a directory")
    try:
        mode = os.stat(p).st_mode & 0o7777 if p.exists() else None
    except OSError:
        mode = None
    try:
        commit_files([(p, bytes(data), mode)], force=force)
    except PermissionError:
        raise InputError(f"cannot write {p}: permission denied") from None
    except InputError:
        raise
    except OSError as e:
        raise InputError(f"cannot write {p}: {e.strerror or e}") from None
