"""The numba decorators of every kernel, and a cache that cannot go stale.

numba's ``cache=True`` checks only the file that defines a function: a kernel whose helper in
another file changed would load its old machine code. So every kernel is defined with numba's
cache folder set to one keyed by a hash of *every* kernel source of uavland (this module and
every module that imports it, :func:`kernel_sources`): an edit to any of them gives a fresh
folder, and a stale entry can never be found. ``NUMBA_CACHE_DIR``, if set, is the base of that
folder (else ``compiled/__pycache__``). numba reads the setting when a kernel is defined, so it
is set only for that moment (:func:`keyed_cache`) and other code's caches stay where they were.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numba as nb

from uavland.compile_clock import CLOCK

__all__ = [
    "SOURCE_KEY",
    "CACHE_DIR",
    "kernel_sources",
    "source_key",
    "keyed_cache_dir",
    "keyed_cache",
    "jit",
    "inline",
    "pjit",
    "cfunc",
    "njit",
]

PACKAGE = Path(__file__).resolve().parents[1]
# How a module that defines kernels imports this one.
_MARKERS = ("from uavland.compiled.jit import", "from uavland.compiled import jit")


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """This file and every module under ``package`` that imports it (sorted paths)."""
    found = {Path(__file__).resolve()}
    for path in package.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        if any(marker in text for marker in _MARKERS):
            found.add(path.resolve())
    return sorted(found)


def source_key(paths: Iterable[Path]) -> str:
    """16 hex digits of sha256 over the names and bytes of ``paths`` (in sorted order)."""
    digest = hashlib.sha256()
    for path in sorted(Path(p) for p in paths):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def keyed_cache_dir(paths: Iterable[Path], base: str | os.PathLike | None = None) -> str:
    """The numba cache folder for functions defined in ``paths``: ``base/numba-<key>``."""
    paths = list(paths)
    if base is None:
        base = nb.config.CACHE_DIR or (Path(__file__).resolve().parent / "__pycache__")
    return str(Path(base) / f"numba-{source_key(paths)}")


SOURCE_KEY = source_key(kernel_sources())
CACHE_DIR = keyed_cache_dir(kernel_sources())


@contextmanager
def keyed_cache() -> Iterator[str]:
    """numba's cache folder set to :data:`CACHE_DIR` inside the block, restored after."""
    previous = nb.config.CACHE_DIR
    nb.config.CACHE_DIR = CACHE_DIR
    try:
        yield CACHE_DIR
    finally:
        nb.config.CACHE_DIR = previous


def _keyed(decorator: Callable) -> Callable:
    """``decorator`` applied with numba's cache folder keyed (:func:`keyed_cache`)."""

    def define(function):
        with keyed_cache():
            return decorator(function)

    return define


# error_model="numpy": 1 / 0 gives inf (as numpy) instead of raising, e.g. at a contact.
_OPTIONS = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")
jit = _keyed(nb.njit(**_OPTIONS))
# inlined at numba level: the same arithmetic wherever it is used (the serial and threaded RHS)
inline = _keyed(nb.njit(**_OPTIONS, inline="always"))
# numba threads (prange); NUMBA_NUM_THREADS or numba.set_num_threads sets how many
pjit = _keyed(nb.njit(**_OPTIONS, parallel=True))


def njit(**options) -> Callable:
    """numba's ``njit`` with ``options`` (cache on), under the keyed folder: for a kernel that
    needs options of its own (fastmath for the vectorised row sums)."""
    return _keyed(nb.njit(cache=True, **options))


def cfunc(signature, **options) -> Callable:
    """A C callback of ``signature`` (numba ``cfunc`` with ``options``), cached under the keyed
    folder. It compiles (or loads) when defined, with no numba event, so a compile is reported
    to :data:`uavland.compile_clock.CLOCK` here."""
    decorator = _keyed(nb.cfunc(signature, cache=True, **options))

    def define(function):
        CLOCK.enter()
        try:
            made = decorator(function)
            if not made.cache_hits:
                CLOCK.compiled()
        finally:
            CLOCK.leave()
        return made

    return define


CLOCK.listen()
