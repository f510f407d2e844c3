"""numba's cache of the batch solver's kernel, kept in step with all its sources.

numba keys each cached function to its own file's time stamp. The kernel's functions
call across its files (the driver in ``kernel_block`` calls the lanes of
``kernel_lanes``, which inline the terms of ``kernel_terms``), and a caller's cached
machine code holds its callees': when only a callee's file changes, the caller is
loaded from the cache as it was, and runs the old callee. An installed package
changes all its files at once; a working copy changes one, and a test run would then
test code that is no longer there.

:func:`refresh` keeps a digest of every kernel source beside numba's cache files and
removes those files when it no longer matches, so that the kernel compiles afresh
(about a minute on one core) whenever any of its sources changed.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

__all__ = ["KERNEL_MODULES", "sources_digest", "refresh"]

KERNEL_MODULES = (
    "kernel",
    "kernel_block",
    "kernel_filling",
    "kernel_lanes",
    "kernel_run",
    "kernel_terms",
    "fillingtime",  # its tolerances are compiled in as constants
)
"""The modules of :mod:`parashock.forward` whose code the compiled kernel holds."""

STAMP = "parashock-kernel.sha256"
"""The file beside numba's cache files that holds :func:`sources_digest`."""

_HERE = Path(__file__).resolve().parent
_refreshed: set[str] = set()


def sources_digest() -> str:
    """SHA-256 of the kernel's sources and numba's version (hex)."""
    digest = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_MODULES:
        digest.update(name.encode())
        digest.update((_HERE / f"{name}.py").read_bytes())
    return digest.hexdigest()


def refresh(dispatcher) -> bool:
    """Remove the kernel's cache files if its sources changed since they were made.

    ``dispatcher`` is one of the kernel's compiled functions (its cache directory is
    that of all of them). Done once a process and directory; a directory that cannot
    be read or written is left as it is (numba then compiles without caching).
    Returns whether files were removed.
    """
    cache = getattr(dispatcher, "_cache", None)
    path = getattr(cache, "cache_path", None)
    if path is None or path in _refreshed:
        return False
    _refreshed.add(path)
    folder = Path(path)
    stamp = folder / STAMP
    digest = sources_digest()
    try:
        if stamp.read_text().strip() == digest:
            return False
    except OSError:
        pass  # no stamp yet: files of an older kernel may be there
    removed = False
    try:
        for name in KERNEL_MODULES:
            for old in folder.glob(f"{name}.*.nb[ic]"):
                old.unlink(missing_ok=True)
                removed = True
        folder.mkdir(parents=True, exist_ok=True)
        partial = folder / f"{STAMP}.{os.getpid()}.tmp"
        partial.write_text(digest + "\n")
        partial.replace(stamp)
    except OSError:
        pass  # numba then compiles without caching
    return removed
