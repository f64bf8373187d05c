"""Keep freed memory in the process for reuse (glibc malloc tuning), for the CLI and benchmarks.

Shading and G-buffer passes allocate many short-lived numpy temporaries of 0.1-1 MB. With glibc's
defaults, blocks that size come from mmap or are trimmed from the heap when freed, so every pass
takes fresh pages from the kernel: ~1,400 page faults and ~2 ms of a 6 ms TF2 shading pass of 40k
samples (measured with resource.getrusage; 0 faults after this call). `keep_freed_memory()` raises
glibc's mmap and trim thresholds (mallopt) so freed blocks are reused; the price is that the process
keeps up to `keep_bytes` of freed memory instead of returning it to the system.

It changes process-wide allocator settings, so a library import never calls it: the `readkit`
command does, at start-up, and so do the benchmarks (to measure what the command runs). On a
system without glibc it does nothing and returns False.
"""
from __future__ import annotations

import ctypes
import ctypes.util

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_done = None


def keep_freed_memory(keep_bytes: int = 1 << 30, mmap_above: int = 1 << 28) -> bool:
    """mallopt(M_MMAP_THRESHOLD, mmap_above) and mallopt(M_TRIM_THRESHOLD, keep_bytes); True when
    glibc accepted both (once per process; later calls return the first result)."""
    global _done
    if _done is not None:
        return _done
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        _done = False
        return _done
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    _done = bool(mallopt(_M_MMAP_THRESHOLD, int(mmap_above)) and mallopt(_M_TRIM_THRESHOLD, int(keep_bytes)))
    return _done


def numpy_huge_pages(enabled: bool) -> bool | None:
    """Whether numpy advises the kernel to back its large arrays (>= 4 MB) with huge pages
    (madvise(MADV_HUGEPAGE); numpy's default is on where the kernel supports it). Like
    keep_freed_memory it is process-wide, for the command and the benchmarks only. The
    NUMPY_MADVISE_HUGEPAGE environment variable, when set, is the user's choice and wins (numpy
    read it at import). Returns the previous setting, or None when nothing was changed."""
    import os

    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return None
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:                 # numpy < 2
        try:
            from numpy.core.multiarray import _set_madvise_hugepage
        except ImportError:
            return None
    return bool(_set_madvise_hugepage(bool(enabled)))


def command_allocator() -> None:
    """The `readkit` command's allocator settings, in this process: freed memory kept for reuse
    (keep_freed_memory) and no huge pages for numpy's arrays (numpy_huge_pages(False)). Called by
    readkit.cli.main, by each item worker (readkit.audit.item_cluster) and by the benchmarks, so
    that they all run as the command does."""
    keep_freed_memory()
    numpy_huge_pages(False)
