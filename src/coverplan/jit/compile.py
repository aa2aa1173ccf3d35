"""How coverplan's kernels are compiled and cached: ``njit`` from here, never from numba directly.

Numba caches a compiled kernel beside its source file, so each install (a
fresh virtual environment, a reinstall, a new checkout) starts with an empty
cache and compiles every kernel again on its first run (about a minute).  The
kernels here are cached by what they are instead: in the user's cache folder
(``$XDG_CACHE_HOME/coverplan/numba`` or ``~/.cache/coverplan/numba``), in a
folder named by the Python version and a digest of the source of every
kernel module and of every package module they import (:func:`source_digest`).

- Every install of the same source shares one cache: the first run after a
  reinstall of a version already run here is warm.
- A cache is never used stale: a change in any of those modules is a new
  digest, hence a new folder (numba's own rule looks at each kernel's file
  alone, and would keep a kernel whose callee in another module changed).
  Numba itself still checks its version and the processor in every entry.
- The 6 most recently used folders are kept, older ones removed.

``NUMBA_CACHE_DIR``, when set, still wins (numba's own rule); where the
user's cache folder cannot be written, numba's own locations are used
(see :mod:`coverplan.jit.cache`).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
from functools import lru_cache
from pathlib import Path

from numba import njit
from numba.core import caching

__all__ = ["KEEP", "cache_root", "cached", "njit", "source_digest"]

KEEP = 6
"""Cache folders (source versions) kept in the user's cache."""

PACKAGE = Path(__file__).resolve().parents[1]
_IMPORT = re.compile(r"^\s*from\s+(\.+|coverplan\b\.?)([\w.]*)\s+import\s+([\w, ()]+)", re.MULTILINE)


def _module_file(base: Path, dots: str, name: str, package: Path) -> Path | None:
    """The file of the module ``dots + name`` imported from a module in ``base``: relative (``.x``, ``..x``) or
    absolute (``coverplan.x``, resolved in ``package``)."""
    if dots.startswith("coverplan"):
        folder = package
    else:
        folder = base
        for _ in range(len(dots) - 1):
            folder = folder.parent
    target = folder.joinpath(*name.split(".")) if name else folder
    for candidate in (target.with_suffix(".py"), target / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(path: Path, text: str, package: Path) -> set[Path]:
    """The package's modules ``text`` (the source of ``path``) imports (``from ... import``)."""
    found = set()
    for dots, name, names in _IMPORT.findall(text):
        mod = _module_file(path.parent, dots, name, package)
        if mod is not None:
            found.add(mod)
        for sub in re.findall(r"\w+", names):  # ``from . import x``: x may be a module
            m = _module_file(path.parent, dots, f"{name}.{sub}" if name else sub, package)
            if m is not None:
                found.add(m)
    return found


@lru_cache(maxsize=1)
def source_digest(package: Path = PACKAGE) -> str:
    """A digest of the kernel modules (those that compile with ``njit``) and all package modules they import."""
    texts = {p: p.read_text(encoding="utf-8") for p in sorted(package.rglob("*.py"))}
    todo = [p for p, t in texts.items() if "njit" in t and p != Path(__file__).resolve()]
    seen: set[Path] = set()
    while todo:
        p = todo.pop()
        if p in seen or p not in texts:
            continue
        seen.add(p)
        todo.extend(_imports(p, texts[p], package) - seen)
    h = hashlib.sha256()
    for p in sorted(seen):
        h.update(str(p.relative_to(package)).encode())
        h.update(b"\0")
        h.update(texts[p].encode("utf-8"))
        h.update(b"\0")
    return h.hexdigest()[:16]


def cache_root() -> Path | None:
    """The user's cache folder of coverplan's kernels (not created here), or None without a home."""
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except (RuntimeError, KeyError, OSError):
            return None
    return Path(base) / "coverplan" / "numba"


def _prune(root: Path, keep: Path) -> None:
    """Remove all but the :data:`KEEP` most recently used source folders under ``root`` (never ``keep``)."""
    try:
        folders = sorted((p for p in root.iterdir() if p.is_dir() and p != keep), key=lambda p: -p.stat().st_mtime)
    except OSError:
        return
    for old in folders[KEEP - 1 :]:
        shutil.rmtree(old, ignore_errors=True)


def cached(*kernels) -> bool:
    """Whether every one of ``kernels`` has an entry in numba's cache (an earlier run compiled it).

    A dispatcher that does not cache (numba's cache turned off) counts as cached: nothing to wait for.
    """
    for k in kernels:
        try:
            index = Path(k._cache._cache_file._index_path)
        except AttributeError:
            continue
        try:
            if not index.exists():
                return False
        except OSError:  # a cache folder that cannot be looked into holds nothing for this run
            return False
    return True


class PackageCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """Numba's cache locator for coverplan's kernels: one folder per source digest in the user's cache."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        rel = Path(py_file).resolve().relative_to(PACKAGE)
        tag = f"py{sys.version_info[0]}{sys.version_info[1]}-{source_digest()}"
        self._root = cache_root() / tag
        self._cache_path = str(self._root.joinpath(*rel.parent.parts))

    def get_cache_path(self):
        return self._cache_path

    def ensure_cache_path(self):
        new = not self._root.exists()
        super().ensure_cache_path()
        os.utime(self._root)  # most recently used
        if new:
            _prune(self._root.parent, self._root)

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            Path(py_file).resolve().relative_to(PACKAGE)
        except (ValueError, OSError):
            return None  # not one of coverplan's kernels
        if caching.config.CACHE_DIR or cache_root() is None:
            return None  # NUMBA_CACHE_DIR wins; without a home numba's own locations
        return super().from_function(py_func, py_file)


_LOCATORS = getattr(
    getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None), "_locator_classes", None
)
if isinstance(_LOCATORS, list) and PackageCacheLocator not in _LOCATORS:  # else numba's own locations
    _LOCATORS.insert(0, PackageCacheLocator)
