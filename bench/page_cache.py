"""How much of a file the operating system holds in its page cache, and a way to drop it, for the
benchmarks that time reading a recording: a file the bench has just written (or that was read a
moment ago) is read from memory, not from the disk, and its figures say nothing of a cold read.

``resident_fraction`` asks the kernel (``mincore`` on a read-only mapping; Linux and other
POSIX systems with a C library); ``drop`` asks it to forget the file's clean pages
(``posix_fadvise(DONTNEED)`` after an ``fsync``; Linux). Where either is not available it says
so (``None``, ``False``) rather than guessing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import mmap
import os
from pathlib import Path


def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    if os.name != "posix" or name is None:
        return None
    try:
        libc = ctypes.CDLL(name, use_errno=True)
    except OSError:
        return None
    libc.mmap.restype = ctypes.c_void_p
    libc.mmap.argtypes = [
        ctypes.c_void_p,
        ctypes.c_size_t,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_long,
    ]
    libc.munmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t]
    libc.mincore.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    return libc


def resident_fraction(path: Path) -> float | None:
    """The fraction of ``path``'s pages in the page cache now (0 to 1); None where the system
    cannot tell."""
    libc = _libc()
    size = path.stat().st_size
    if libc is None or size == 0:
        return None
    page = mmap.PAGESIZE
    pages = (size + page - 1) // page
    with path.open("rb") as file:
        address = libc.mmap(None, size, mmap.PROT_READ, mmap.MAP_SHARED, file.fileno(), 0)
        if address in (None, ctypes.c_void_p(-1).value):
            return None
        try:
            vector = (ctypes.c_ubyte * pages)()
            if libc.mincore(address, size, vector) != 0:
                return None
            return sum(b & 1 for b in vector) / pages
        finally:
            libc.munmap(address, size)


def drop(path: Path) -> bool:
    """Ask the kernel to drop ``path``'s pages from its cache; whether it could be asked (the
    next read then comes from the disk, as far as the kernel obliges)."""
    advise = getattr(os, "posix_fadvise", None)
    if advise is None:
        return False
    fd = os.open(path, os.O_RDWR)  # fsync needs a handle opened for writing on some systems
    try:
        os.fsync(fd)  # dirty pages are not dropped
        advise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)
    return True


def cache_note(path: Path, written_here: bool, fractions: list[float | None]) -> str:
    """One line for a bench's report: how much of the file was in memory before each timed
    measurement (``resident_fraction`` taken just before it)."""
    origin = "written by this bench a moment before" if written_here else "given with --file"
    known = [f for f in fractions if f is not None]
    if not known:
        return f"the file ({origin}): how much of it was in the page cache is not known here"
    low, high = min(known), max(known)
    span = f"{low:.0%}" if high - low < 0.005 else f"{low:.0%}-{high:.0%}"
    where = "from the page cache, not the disk" if low > 0.5 else "partly from the disk"
    return (
        f"the file ({origin}, {path.stat().st_size / 1e6:.0f} MB) was {span} in the page cache "
        f"when timed: its reads came {where} (--cold drops it before each measurement)"
    )
