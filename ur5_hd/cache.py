"""On-disk cache of expensive results (IK, identification), keyed by a hash of every input
that changes the result, so a stale entry cannot be read back.

The folder is ``$UR5_HD_CACHE`` or ``~/.cache/ur5_hd``. Entries are ``.npz`` files written
atomically; a corrupt entry is recomputed. A cache folder that cannot be created (e.g.
``UR5_HD_CACHE`` names a file) is a :class:`CacheError` before anything is computed; an
entry that cannot be written afterwards (disk full) is a warning, the result is kept.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Callable

import numpy as np

from ur5_hd.errors import Ur5HdError
from ur5_hd.io import atomic_savez
from ur5_hd.progress import say

#: Bump when an algorithm changes so that old entries are not reused.
CACHE_VERSION = "1"


class CacheError(Ur5HdError, RuntimeError):
    """The cache folder cannot be used."""


def cache_dir() -> Path:
    """The cache folder (created on demand by :func:`usable_cache_dir`)."""
    return Path(os.environ.get("UR5_HD_CACHE") or Path.home() / ".cache" / "ur5_hd")


def usable_cache_dir() -> Path:
    """:func:`cache_dir`, created if needed; CacheError when it is not a writable folder."""
    path = cache_dir()
    where = "UR5_HD_CACHE" if os.environ.get("UR5_HD_CACHE") else "the default"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = "it is a file" if path.is_file() else exc.strerror
        raise CacheError(f"cache folder '{path}' ({where}) cannot be used: {reason}; set "
                         "UR5_HD_CACHE to a writable folder or pass --no-cache") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise CacheError(f"cache folder '{path}' ({where}) is not writable; set UR5_HD_CACHE "
                         "to a writable folder or pass --no-cache")
    return path


def is_cached(kind: str, key: str) -> bool:
    """Whether the cache holds an entry for ``kind``/``key`` (a cheap look, no read)."""
    return (cache_dir() / f"{kind}-{CACHE_VERSION}-{key}.npz").is_file()


def cached(kind: str, key: str, compute: Callable[[], dict[str, np.ndarray]],
           enabled: bool = True) -> tuple[dict[str, np.ndarray], bool]:
    """Return ``(arrays, hit)``: the cached arrays for ``kind``/``key`` or ``compute()``'s.

    Args:
        kind: Name of the result, e.g. ``"trajectory"``.
        key: Digest of every input (see :func:`ur5_hd.config.digest`).
        compute: Produces the arrays on a miss.
        enabled: False bypasses the cache (read and write).
    """
    if not enabled:
        return compute(), False
    path = usable_cache_dir() / f"{kind}-{CACHE_VERSION}-{key}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}, True
        except (OSError, ValueError, zipfile.BadZipFile):
            path.unlink(missing_ok=True)
    arrays = compute()
    try:
        atomic_savez(path, **arrays)
    except OSError as exc:
        say(f"warning: could not write the cache entry {path}: {exc.strerror or exc}")
    return arrays, False
