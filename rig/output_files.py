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
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import TextIO

from rig.textfiles import special_file

# The first bytes of an HDF5 file (at offset 0, or after a user block of 512·2^k bytes) and of a
# TDMS segment: what makes a file a recording, whatever its name.
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
_TDMS_SIGNATURES = (b"TDSm", b"TDSh")
_USER_BLOCK_OFFSETS = (0, 512, 1024, 2048, 4096, 8192)

PathLike = str | os.PathLike[str]


class OutputFileError(Exception):
    """An output the command must not (or cannot) write; the message is one line for the user."""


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
        fd, temporary = tempfile.mkstemp(prefix=f".{real.name}.", suffix=".part", dir=real.parent)
    except OSError as error:
        raise OutputFileError(
            f"{option + ' ' if option else ''}{os.fspath(target)}: cannot write "
            f"({error.strerror or error})"
        ) from None
    os.close(fd)
    part = Path(temporary)
    # mkstemp makes the file private (0600); an output is as readable as any file the user makes.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(part, 0o666 & ~umask)
    try:
        yield part
        _sync(part)
        # Checked again just before the rename: the target may have appeared (or been linked to
        # the input) while the output was being written.
        rules()
        os.replace(part, real)
    except BaseException:
        part.unlink(missing_ok=True)
        raise


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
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
