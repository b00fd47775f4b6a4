"""The numba decorators of every kernel, and a cache that cannot go stale.

numba's ``cache=True`` checks only the file that defines a function: a kernel whose helper in
another file changed would load its old machine code. So before any kernel is defined the
cache folder is keyed by a hash of *all* kernel sources (:func:`keyed_cache_dir`): any edit
to any file of this package gives a fresh folder, and a stale entry can never be found.
``NUMBA_CACHE_DIR``, if set, is the base of that folder (else this package's ``__pycache__``);
numba's own setting is restored once the kernels are defined (``model/kernels/__init__``).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from pathlib import Path

import numba as nb

__all__ = [
    "SOURCE_KEY",
    "CACHE_DIR",
    "keyed_cache_dir",
    "source_key",
    "restore_cache_dir",
    "use_keyed_cache",
]

HERE = Path(__file__).resolve().parent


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
        base = nb.config.CACHE_DIR or (Path(paths[0]).parent / "__pycache__")
    return str(Path(base) / f"numba-{source_key(paths)}")


SOURCE_KEY = source_key(HERE.glob("*.py"))
CACHE_DIR = keyed_cache_dir(HERE.glob("*.py"))
_previous_cache_dir = nb.config.CACHE_DIR
nb.config.CACHE_DIR = CACHE_DIR  # read by numba when each cache=True function is defined


def restore_cache_dir() -> None:
    """Give numba back the cache setting it had (other code's caches stay where they were)."""
    nb.config.CACHE_DIR = _previous_cache_dir


def use_keyed_cache() -> None:
    """Point numba at the keyed folder again: for a kernel module imported only when first
    needed (after ``model/kernels/__init__`` restored numba's setting), before its kernels
    are defined; it calls :func:`restore_cache_dir` after them."""
    nb.config.CACHE_DIR = CACHE_DIR


# error_model="numpy": 1 / 0 gives inf (as numpy) instead of raising, e.g. at a contact.
_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")
# inlined at numba level: the same arithmetic wherever it is used (the serial and threaded RHS)
_inline = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always")
# numba threads (prange); NUMBA_NUM_THREADS or numba.set_num_threads sets how many
_pjit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy", parallel=True)
