"""The one way a command writes a file: never onto what it reads, never onto a recording.

Every command that writes a file (``hwm export``'s CSV, ``hwm simulate --csv``, ``hwm recover``'s
copy) goes through :func:`output_path` or :func:`open_output`, so the rules hold for all of them:

- the output is never a file the command reads, by any name: the same file is found by device and
  inode (``os.path.samefile``), so a symlink, a hard link, a relative path or ``./`` spellings are
  all caught; ``--force`` never overrides this;
- an existing recording (an HDF5 or TDMS file, known by its signature, not its name) is never
  overwritten, ``--force`` or not: a recording is evidence;
- anything else that exists is replaced only with ``force``;
- the messages speak of ``--force`` only to a command that has the option (``force_option``);
- the new content is written beside the target under a temporary name, synced, and renamed over
  it only once it is whole: a failed or interrupted write leaves the old file as it was (and a
  target that is a symlink keeps it: the file it points to is replaced).

:func:`replaced_atomically` is that last rule on its own, the project's one atomic file write
(the calibration history uses it too). It holds on Windows as on Linux: the file is synced
through a handle opened for writing (Windows refuses to sync a read-only one), a new file gets
the user's default permissions from the system itself when it is created (no process-wide umask
is changed), a replaced one keeps its own.
"""

from __future__ import annotations

import os
import secrets
import stat
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import TextIO

# The first bytes of an HDF5 file (at offset 0, or after a user block of 512·2^k bytes) and of a
# TDMS segment: what makes a file a recording, whatever its name.
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_TDMS_SIGNATURES = (b"TDSm", b"TDSh")
_USER_BLOCK_OFFSETS = (0, 512, 1024, 2048, 4096, 8192)

PathLike = str | os.PathLike[str]


class OutputFileError(Exception):
    """An output the command must not (or cannot) write; the message is one line for the user."""


_SPECIAL_KINDS = (
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def special_file(path: PathLike) -> str | None:
    """What ``path`` is when it is no regular file to read or write (a named pipe, a device
    node, a socket), else None (a regular file, a folder, or a name that does not exist: each
    said by whoever opens it). Looked at without opening it, so it never blocks; links are
    followed. (Here, below every reader and writer of files, so that each can ask.)"""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None
    return next((kind for test, kind in _SPECIAL_KINDS if test(mode)), None)


def is_recording_file(path: PathLike) -> bool:
    """True when ``path`` holds an HDF5 file or a TDMS file (by content, not by name)."""
    if special_file(path) is not None:
        return False  # opening a named pipe to look would block
    try:
        with open(path, "rb") as handle:
            head = handle.read(4)
            if head in _TDMS_SIGNATURES:
                return True
            for offset in _USER_BLOCK_OFFSETS:
                handle.seek(offset)
                if handle.read(len(_HDF5_SIGNATURE)) == _HDF5_SIGNATURE:
                    return True
    except OSError:
        return False
    return False


def missing_folder(folder: PathLike, *, may_be_made: bool = False) -> str | None:
    """Why a file cannot be created in ``folder``, or None when it is a folder the user may
    write in (``may_be_made``: or a folder that does not exist yet and can be made, inside the
    nearest one that does): the nearest part of the path that is in the way ("r/run.h5" where
    "r" is a file says so, rather than "no such folder", which sends the user looking for a
    folder that should be made), or the folder the user may not enter or write in (0700 and
    another owner's).

    Never raises: a path through a folder that cannot be entered makes ``Path.exists`` raise
    PermissionError, which was a traceback. The permission is asked of ``os.access``, which
    root passes too (tests refuse it by replacing ``os.access``)."""
    path = Path(folder)
    blocked = False  # a part below the nearest existing one could not be looked at
    for part in (path, *path.parents):
        try:
            mode = os.stat(part).st_mode
        except PermissionError:
            blocked = True
            continue
        except (OSError, ValueError):
            if os.path.islink(part):  # a link to nothing is in the way as a file would be
                return f"{os.fspath(part)} is a link to nothing, not a folder"
            continue
        if not stat.S_ISDIR(mode):
            return f"{os.fspath(part)} is a file, not a folder"
        if blocked or not os.access(part, os.X_OK):
            return f"cannot enter the folder {os.fspath(part)} (permission denied)"
        if part != path and not may_be_made:
            return f"no such folder {os.fspath(path)}"
        if not os.access(part, os.W_OK):
            return f"no permission to write in the folder {os.fspath(part)}"
        return None
    return f"no such folder {os.fspath(path)}"


def _same_file(a: PathLike, b: PathLike) -> bool:
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def check_output(
    target: PathLike,
    *,
    reads: Iterable[PathLike] = (),
    force: bool = False,
    option: str = "",
    force_option: str | None = "--force",
) -> Path:
    """Raise OutputFileError unless ``target`` may be written; returns the file to replace
    (the target with its symlinks resolved). ``force_option`` is the command's option that sets
    ``force``, None for a command that has none (its messages then do not offer one)."""
    never = f" (not even with {force_option})" if force_option else ""
    shown = f"{option} {os.fspath(target)}" if option else os.fspath(target)
    for source in reads:
        if _same_file(target, source):
            raise OutputFileError(
                f"{shown} is {os.fspath(source)}, the file this command reads: it is never "
                f"written onto{never}; give another output file"
            )
    real = Path(os.path.realpath(target))
    problem = missing_folder(real.parent)
    if problem is not None:
        raise OutputFileError(f"{shown}: {problem}")
    if real.is_dir():
        raise OutputFileError(f"{shown} is a folder; give a file name")
    kind = special_file(real)
    if kind is not None:  # never replaced by a file, and never opened to look at it (it blocks)
        raise OutputFileError(f"{shown} is {kind}; an output is a regular file{never}")
    if os.path.lexists(target) or real.exists():
        if is_recording_file(real):
            raise OutputFileError(
                f"{shown} is a recording; a recording is never overwritten{never}; "
                "give another output file"
            )
        if not force:
            if force_option:
                raise OutputFileError(f"{shown} exists; give {force_option} to overwrite it")
            raise OutputFileError(f"{shown} exists; give another output file")
    return real


@contextmanager
def output_path(
    target: PathLike,
    *,
    reads: Iterable[PathLike] = (),
    force: bool = False,
    option: str = "",
    force_option: str | None = "--force",
) -> Iterator[Path]:
    """A temporary path beside ``target`` to write; renamed onto ``target`` when the block ends
    without an exception (removed otherwise). Raises OutputFileError (see the module's rules)."""
    sources = list(reads)
    rules = partial(
        check_output, target, reads=sources, force=force, option=option, force_option=force_option
    )
    real = rules()
    try:
        # Checked again just before the rename: the target may have appeared (or been linked to
        # the input) while the output was being written.
        with replaced_atomically(real, before_rename=rules) as part:
            yield part
    except _CannotCreate as error:
        raise OutputFileError(
            f"{option + ' ' if option else ''}{os.fspath(target)}: cannot write ({error.reason})"
        ) from None
    except ReplaceRefusedError as error:
        raise OutputFileError(
            f"{option + ' ' if option else ''}{os.fspath(target)}: cannot be replaced "
            f"({error.strerror or error}); a file another program has open (a spreadsheet, a "
            "viewer) cannot be replaced on Windows: close it there and run again"
        ) from None


# Windows opens files in text mode unless told otherwise (elsewhere the flag does not exist).
_BINARY = getattr(os, "O_BINARY", 0)


class ReplaceRefusedError(OSError):
    """The finished file could not be renamed over its target (on Windows: the target is open in
    another program that does not share it for deletion); the target is left as it was."""


class _CannotCreate(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _new_part(target: Path) -> Path:
    """A new empty file beside ``target``, under a name no one else uses. Created with mode 0666
    so the system applies the user's umask itself (what any new file of theirs gets; mkstemp's
    0600 would make an output private)."""
    for _ in range(100):
        part = target.parent / f".{target.name}.{secrets.token_hex(4)}.part"
        try:
            fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _BINARY, 0o666)
        except FileExistsError:
            continue
        except OSError as error:
            raise _CannotCreate(error.strerror or str(error)) from None
        os.close(fd)
        return part
    raise _CannotCreate(f"no free temporary name in {os.fspath(target.parent)}")


@contextmanager
def replaced_atomically(
    target: Path, *, before_rename: Callable[[], object] | None = None
) -> Iterator[Path]:
    """A new file beside ``target`` to fill (by name: any library may write it). When the block
    ends without an exception it is synced, given ``target``'s permissions if ``target`` exists,
    renamed over ``target`` (``before_rename`` is called just before: it may raise to refuse),
    and the folder is synced: after a crash ``target`` is either the old file or the new one.
    On an exception the new file is removed and ``target`` is left as it was."""
    part = _new_part(target)
    try:
        yield part
        sync_file(part)
        if before_rename is not None:
            before_rename()
        try:
            mode = stat.S_IMODE(os.stat(target).st_mode)
        except FileNotFoundError:
            pass
        else:
            os.chmod(part, mode)
        try:
            os.replace(part, target)
        except OSError as error:
            raise ReplaceRefusedError(error.errno, error.strerror, os.fspath(target)) from None
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    sync_folder(target.parent)


def write_atomically(target: Path, data: bytes) -> None:
    """Replace ``target`` by a file holding ``data``, by :func:`replaced_atomically`."""
    with (
        replaced_atomically(target) as part,
        os.fdopen(os.open(part, os.O_WRONLY | os.O_TRUNC | _BINARY), "wb") as handle,
    ):
        handle.write(data)


def sync_file(path: Path) -> None:
    """Force ``path``'s content to the disk, through a handle opened for writing: Windows'
    ``FlushFileBuffers`` fails on a read-only one (EBADF), and so ``os.fsync`` does there."""
    fd = os.open(path, os.O_WRONLY | _BINARY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX: sync the folder). Never raises: Windows cannot
    open a folder as a file (NTFS journals the rename itself), and a filesystem that cannot sync
    one leaves it to the system."""
    if os.name == "nt":
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def open_output(
    target: PathLike,
    *,
    reads: Iterable[PathLike] = (),
    force: bool = False,
    option: str = "",
    force_option: str | None = "--force",
) -> Iterator[TextIO]:
    """A UTF-8 text file to write (newlines as written), by :func:`output_path`'s rules."""
    with (
        output_path(
            target, reads=reads, force=force, option=option, force_option=force_option
        ) as part,
        open(part, "w", encoding="utf-8", newline="") as handle,
    ):
        yield handle
