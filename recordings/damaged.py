"""Files that are not as HDF5 expects: cut short, left open by a killed writer, locked for a
moment, or with their status flags set. Everything hwm-rig knows about such files is here:

- the superblock (HDF5 file format spec, "Superblock", versions 0 to 3): its end-of-file
  address (a file shorter than it was cut) and its status flags (a file a writer had open for
  writing and never closed), with the Jenkins lookup3 checksum that guards superblocks 2 and 3;
- the opener: plain read, else the cut-file repair (the file seen at the length its header
  promises), else SWMR read (a writer running, or killed); a file locked by a writer that has
  not yet switched to SWMR, or in use by another program for a moment (Windows' sharing and
  lock violations), is retried for a bounded time;
- which leading samples of a dataset lie wholly inside a cut file;
- clearing the status flags in place (what ``h5clear -s`` does), for ``hwm recover --in-place``.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import h5py
import psutil

from recordings.errors import NotHdf5Error, RecordingFormatError, TruncatedRecordingError
from recordings.file_view import FixedLengthView

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
TDMS_SIGNATURE = b"TDSm"

# How long a reader waits for a file locked by its writer: an hwm-rig writer holds the lock only
# while it lays the file out (about 50 ms here), until it switches to SWMR. 40x that, so a slow
# or busy PC still opens it, yet a file another program keeps locked is refused in moments.
LOCK_WAIT_S = 2.0
_LOCK_RETRY_S = 0.02

# A reader's chunk cache, per dataset. HDF5 2.0 raised its default from 1 MB to 8 MB; a reader
# takes each chunk once or twice (a window read in pieces), so one that wanders over a long
# file (a replay window scrubbed across an hour's 18 channel and model datasets) kept up to
# 144 MB of chunks it would not read again. 256 kB holds 16 of a channel's 16 kB chunks at 10 kS/s.
READ_CHUNK_CACHE_BYTES = 256 * 1024

# Superblock 2/3 status flags (HDF5 H5Fpkg.h): opened for writing, opened for SWMR writing.
_WRITE_ACCESS = 0x01
_SWMR_WRITE_ACCESS = 0x04


class RecordingLockedError(RecordingFormatError):
    """The file is locked by a program that has it open for writing without SWMR."""


@dataclass(frozen=True, slots=True)
class Superblock:
    version: int
    size_of_offsets: int
    status_flags: int  # 0 when the file was closed (or never opened for writing)
    eof: int  # the end-of-file address: the file's size as HDF5 last wrote it
    length: int  # bytes of the superblock, checksum included
    checksum_ok: bool  # versions 2 and 3; always True for 0 and 1, which have none

    @property
    def open_for_writing(self) -> bool:
        return self.status_flags != 0


def read_superblock(head: bytes) -> Superblock | None:
    """The superblock at the start of ``head`` (a user block is not looked for: a recording has
    none), or None when ``head`` is not HDF5 or too short to hold it."""
    needed, eof = superblock_eof(head)
    if eof is None or len(head) < needed:
        return None
    version = head[8]
    if version >= 2:
        size = head[9]
        flags = head[11]
        body = 12 + 4 * size
        stored = int.from_bytes(head[body : body + 4], "little")
        ok = lookup3(head[:body]) == stored
        return Superblock(version, size, flags, eof, body + 4, ok)
    flags = int.from_bytes(head[20:24], "little")
    return Superblock(version, head[13], flags, eof, needed, True)


def superblock_eof(head: bytes) -> tuple[int, int | None]:
    """(bytes the HDF5 superblock at the start of ``head`` needs, its end-of-file address).

    The address is None when ``head`` is too short to hold it. The stored address is relative to
    the base address, which is 0 without a user block.
    """
    if len(head) < 14 or not head.startswith(HDF5_SIGNATURE):
        return 14, None
    version = head[8]
    if version >= 2:
        size_of_offsets = head[9]
        addresses_at = 12
        needed = 12 + 4 * size_of_offsets + 4
        eof_at = addresses_at + 2 * size_of_offsets
    else:
        size_of_offsets = head[13]
        addresses_at = 24 if version == 0 else 28
        # Four addresses, then the root group's symbol table entry (2 addresses + 24 bytes).
        needed = addresses_at + 6 * size_of_offsets + 24
        eof_at = addresses_at + 2 * size_of_offsets
    if size_of_offsets not in (2, 4, 8, 16) or len(head) < eof_at + size_of_offsets:
        return needed, None
    eof = int.from_bytes(head[eof_at : eof_at + size_of_offsets], "little")
    return needed, eof


def _rot(x: int, k: int) -> int:
    return ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF


def lookup3(data: bytes, initval: int = 0) -> int:
    """Bob Jenkins' lookup3 ``hashlittle``, as HDF5 checksums its metadata with it."""
    m = 0xFFFFFFFF
    a = b = c = (0xDEADBEEF + len(data) + initval) & m
    at, left = 0, len(data)
    while left > 12:
        a = (a + int.from_bytes(data[at : at + 4], "little")) & m
        b = (b + int.from_bytes(data[at + 4 : at + 8], "little")) & m
        c = (c + int.from_bytes(data[at + 8 : at + 12], "little")) & m
        a = ((a - c) & m) ^ _rot(c, 4)
        c = (c + b) & m
        b = ((b - a) & m) ^ _rot(a, 6)
        a = (a + c) & m
        c = ((c - b) & m) ^ _rot(b, 8)
        b = (b + a) & m
        a = ((a - c) & m) ^ _rot(c, 16)
        c = (c + b) & m
        b = ((b - a) & m) ^ _rot(a, 19)
        a = (a + c) & m
        c = ((c - b) & m) ^ _rot(b, 4)
        b = (b + a) & m
        at += 12
        left -= 12
    if left == 0:
        return c
    tail = data[at:] + bytes(12 - left)
    a = (a + int.from_bytes(tail[0:4], "little")) & m
    b = (b + int.from_bytes(tail[4:8], "little")) & m
    c = (c + int.from_bytes(tail[8:12], "little")) & m
    c = ((c ^ b) - _rot(b, 14)) & m
    a = ((a ^ c) - _rot(c, 11)) & m
    b = ((b ^ a) - _rot(a, 25)) & m
    c = ((c ^ b) - _rot(b, 16)) & m
    a = ((a ^ c) - _rot(c, 4)) & m
    b = ((b ^ a) - _rot(a, 14)) & m
    c = ((c ^ b) - _rot(b, 24)) & m
    return c


def read_head(path: Path, n: int = 256) -> bytes:
    with path.open("rb") as stream:
        return stream.read(n)


def open_hdf5(
    path: Path,
    *,
    lock_wait_s: float = LOCK_WAIT_S,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> tuple[h5py.File, bool, int | None]:
    """The h5py file, whether it is in SWMR read mode, and, for a closed file cut short, the size
    its header says it has (None when it is whole).

    Typed errors for what is not HDF5. A file locked by its writer (an hwm-rig writer laying
    the file out, before it switches to SWMR) is retried until ``lock_wait_s`` has passed.
    """
    if not path.exists():
        raise RecordingFormatError(f"{path}: no such file")
    if not path.is_file():
        raise RecordingFormatError(f"{path} is not a file")
    deadline = clock() + lock_wait_s
    while True:
        try:
            return _open_once(path)
        except (_Locked, OSError) as error:
            if not isinstance(error, _Locked) and not is_sharing_violation(error):
                raise
            if clock() >= deadline:
                raise RecordingLockedError(_locked_message(path, error, lock_wait_s)) from None
            sleep(_LOCK_RETRY_S)


class _Locked(Exception):
    pass


# Windows' "the file is in use": ERROR_SHARING_VIOLATION (32: another program opened it without
# sharing it, as a writer laying a file out or a virus scanner does) and ERROR_LOCK_VIOLATION
# (33: a range of it is locked, as HDF5's own file lock does there).
_SHARING_WINERRORS = (32, 33)
# The same as HDF5 and h5py word it, on any platform: the Windows system messages of 32 and 33,
# and HDF5's own lock ("unable to lock file, errno = 11, ..." on POSIX).
_SHARING_TEXTS = (
    "unable to lock file",
    "sharing violation",
    "being used by another process",
    "another process has locked a portion of the file",
)


def is_sharing_violation(error: BaseException) -> bool:
    """True when ``error`` says the file is in use by another program for a moment (a lock or a
    share mode), not that it is damaged or missing: worth opening again shortly."""
    if not isinstance(error, OSError):
        return False
    if getattr(error, "winerror", None) in _SHARING_WINERRORS:
        return True
    # HDF5's messages carry the system's text, not its code; errno 32 and 33 alone are no sign
    # (POSIX's EPIPE and EDOM; Windows' C library reports a sharing violation as EACCES).
    text = str(error).lower()
    return any(words in text for words in _SHARING_TEXTS)


def _locked_message(path: Path, error: Exception, waited_s: float) -> str:
    if isinstance(error, _Locked):
        return (
            f"{path} is locked by a program that has it open for writing without SWMR "
            f"({error}); an hwm-rig writer allows readers within moments of creating a "
            f"file, so another program holds it: open it once that program has closed it"
        )
    text = (error.strerror if isinstance(error, OSError) else None) or str(error).strip()
    why = text.splitlines()[0] if text else type(error).__name__
    return (
        f"{path} is in use by another program that does not share it ({why}), still after "
        f"{waited_s:g} s: open it once that program has closed it (on Windows an antivirus or "
        "backup program may hold a new file for a moment; a folder on a network share cannot "
        "be read while it is being written)"
    )


def _open_once(path: Path) -> tuple[h5py.File, bool, int | None]:
    size = path.stat().st_size
    if size == 0:
        raise NotHdf5Error(f"{path} is empty (0 bytes), not a recording")
    head = read_head(path)
    if not h5py.is_hdf5(path):
        if head.startswith(TDMS_SIGNATURE):
            raise NotHdf5Error(
                f"{path} is a TDMS file, not an HDF5 recording; open it as TDMS with a channel map"
            )
        raise NotHdf5Error(f"{path} is not an HDF5 file (it starts with {head[:8]!r})")
    try:
        return h5py.File(path, "r", rdcc_nbytes=READ_CHUNK_CACHE_BYTES), False, None
    except OSError as error:
        if is_sharing_violation(error):
            raise _Locked(str(error).split("(", 1)[-1].rstrip(")")) from None
        text = str(error)
        # h5py says how long the file should be only in its message text.
        stored = re.search(r"stored_eof = (\d+)", text)
        block = read_superblock(head)
        if "truncated file" in text and stored and not (block and block.open_for_writing):
            return open_cut(path, int(stored.group(1))), False, int(stored.group(1))
        # Marked open for writing and shorter than its header says: a live writer caught
        # between extending the file's end and writing what lies there (each flush), or one
        # killed as its disk filled; SWMR read mode below takes both.
        if "already open for write" not in text and not (block and block.open_for_writing):
            needed, eof = superblock_eof(head)
            if size < needed or (eof is not None and size < eof):
                promised = (
                    f"its HDF5 header says {eof}"
                    if eof is not None
                    else "cut off inside its HDF5 superblock"
                )
                raise TruncatedRecordingError(
                    f"{path} is truncated beyond repair: it has {size} bytes, {promised}"
                ) from None
            raise NotHdf5Error(f"{path} cannot be opened as HDF5: {text}") from None
    # A writer has it open, was killed before closing it, or it is shorter than its header says
    # (cut off, or the disk filled): SWMR read mode still opens it, without the size check.
    try:
        file = h5py.File(path, "r", swmr=True, rdcc_nbytes=READ_CHUNK_CACHE_BYTES)
    except OSError as error:
        if is_sharing_violation(error):
            raise _Locked(str(error)) from None
        raise TruncatedRecordingError(f"{path} is damaged or truncated: {error}") from None
    return file, True, None


def open_cut(path: Path, stored_eof: int) -> h5py.File:
    """A closed file cut short, opened at the length its header promises: zeros past the real
    end, which the chunks' checksums refuse (SWMR mode would retry every unreadable header for
    minutes); whatever lies past the cut is bounded with ``intact_samples``."""
    stream = path.open("rb")
    padded = FixedLengthView(stream, max(stored_eof, path.stat().st_size), owns_stream=True)
    try:
        return h5py.File(padded, "r", rdcc_nbytes=READ_CHUNK_CACHE_BYTES)
    except OSError as error:
        padded.close()
        raise TruncatedRecordingError(f"{path} is truncated beyond repair: {error}") from None


def intact_samples(ds: h5py.Dataset, file_size: int) -> int:
    """How many leading rows of ``ds`` lie wholly inside a file cut at ``file_size`` bytes.

    Beyond its end HDF5 reads zeros without complaint, so a cut file must be bounded by hand.
    When the chunk index itself is cut, only the chunks listed before the cut count.
    """
    n = int(ds.shape[0])
    if n == 0 or ds.chunks is None:
        return n
    good: set[int] = set()
    first_bad = n

    def visit(chunk: h5py.h5d.StoreInfo) -> None:
        nonlocal first_bad
        if chunk.byte_offset + chunk.size <= file_size:
            good.add(int(chunk.chunk_offset[0]))
        else:
            first_bad = min(first_bad, int(chunk.chunk_offset[0]))

    try:
        ds.id.chunk_iter(visit)
    except (RuntimeError, OSError):
        # The index is cut too: trust only the unbroken run of chunks it listed. A chunk never
        # written (a lost stretch reading as NaN) also ends the run: salvage errs on the safe side.
        step = int(ds.chunks[0])
        at = 0
        while at < first_bad and at in good:
            at += step
        first_bad = at
    return min(n, first_bad)


@dataclass(frozen=True, slots=True)
class Expected:
    """What one dataset of a recording must be: its rank, the numpy kinds it may hold, and for
    a 2-D one its row width."""

    what: str  # "a 1-D dataset of numbers"
    ndim: int
    kinds: str  # numpy dtype kinds: "f" float, "i"/"u" integer, "S" bytes
    width: int | None = None


CHANNEL = Expected("a 1-D dataset of numbers", 1, "fiu")
COUNTS = Expected("a 1-D dataset of integers", 1, "iu")
TEXT = Expected("a 1-D dataset of fixed-length strings", 1, "S")
BINS = Expected("a 2-D dataset of (min, max) number pairs", 2, "fiu", 2)
FLAG = Expected("a scalar number", 0, "iub")


def dataset_problem(obj: object, expected: Expected) -> str | None:
    """Why ``obj`` is not the dataset ``expected`` describes, or None when it is."""
    if not isinstance(obj, h5py.Dataset):
        kind = "group" if isinstance(obj, h5py.Group) else type(obj).__name__
        return f"is a {kind}, not {expected.what}"
    try:
        shape, kind = obj.shape, obj.dtype.kind
    except (OSError, RuntimeError, TypeError, ValueError) as error:
        return f"cannot be read ({error})"
    rank = len(shape) if shape is not None else -1
    if expected.ndim == 0:
        if rank not in (0, 1) or (rank == 1 and shape[0] != 1):
            return f"has shape {shape}, not {expected.what}"
    elif rank != expected.ndim or (expected.width is not None and shape[1] != expected.width):
        return f"has shape {shape}, not {expected.what}"
    if kind not in expected.kinds:
        return f"holds {obj.dtype} values, not {expected.what}"
    return None


def writers_of(path: Path) -> list[int]:
    """Ids of the other processes that have ``path`` open, on every platform (``psutil``: Linux
    reads /proc, Windows the system's handle table, macOS libproc). A process whose open files
    cannot be listed (another user's, without the rights) is not counted: [] when none can be.
    The reader's own process is left out."""
    try:
        target = path.resolve()
        st = target.stat()
    except OSError:
        return []
    wanted = os.path.normcase(os.fspath(target))
    own = os.getpid()
    found = []
    for process in psutil.process_iter():
        if process.pid == own:
            continue
        try:
            files = process.open_files()
        except (psutil.Error, OSError):  # gone meanwhile, another user's, a zombie
            continue
        if any(_same_file(opened.path, wanted, st) for opened in files):
            found.append(process.pid)
    return found


def _same_file(opened: str, wanted: str, st: os.stat_result) -> bool:
    """The same file by name, else (a hard link, another spelling) by device and inode."""
    if os.path.normcase(opened) == wanted:
        return True
    try:
        return os.path.samestat(os.stat(opened), st)
    except OSError:
        return False


def clear_status_flags(path: Path) -> Superblock:
    """Clear a superblock 2/3's status flags in place and rewrite its checksum, as ``h5clear -s``
    does: other HDF5 tools then open a file whose writer was killed. Returns the superblock as it
    was. Raises RecordingFormatError when the file is not such an HDF5 file, or when it is
    shorter than its header says (clearing the flags would not make it open)."""
    head = read_head(path)
    block = read_superblock(head)
    if block is None:
        raise RecordingFormatError(f"{path} is not an HDF5 file with a readable superblock")
    if not block.open_for_writing:
        return block
    if block.version < 2:
        raise RecordingFormatError(
            f"{path} has an HDF5 superblock version {block.version}, which hwm-rig does not write"
        )
    if not block.checksum_ok:
        raise RecordingFormatError(f"{path}: its HDF5 superblock fails its checksum (damaged)")
    size = path.stat().st_size
    if size < block.eof:
        raise TruncatedRecordingError(
            f"{path} has {size} bytes, fewer than the {block.eof} its HDF5 header says: clearing "
            "its flags in place would not make it open"
        )
    body = bytearray(head[: block.length - 4])
    body[11] = 0
    with path.open("r+b") as stream:
        stream.write(bytes(body) + lookup3(bytes(body)).to_bytes(4, "little"))
        stream.flush()
        os.fsync(stream.fileno())
    return block
