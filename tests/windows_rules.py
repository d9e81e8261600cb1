"""Windows' rules for files, emulated on a POSIX machine for the length of a ``with`` block.

The lab PC is Windows; the suite runs on Linux. What broke there and passed here:

- ``os.fsync`` of a descriptor opened read-only fails with EBADF (Windows' ``_commit`` needs
  ``FlushFileBuffers``, which needs write access);
- there is no ``fcntl`` module (``import fcntl`` raises ImportError), so no ``flock``;
- there is no ``os.fdatasync``;
- and, a rule of the project rather than of Windows: the process-wide umask is never changed
  (``os.umask`` raises), since another thread may create a file meanwhile.
"""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import pytest


@contextmanager
def windows_rules() -> Iterator[None]:
    import fcntl  # this machine's own, to tell how a descriptor was opened

    # filelock chooses its lock when first imported: on Windows the system's (msvcrt), here
    # flock. Imported before fcntl is hidden, as Windows would have its own lock, not a file's
    # mere existence.
    import filelock  # noqa: F401

    real_fsync = os.fsync

    def fsync(fd: object) -> None:
        number = fd if isinstance(fd, int) else fd.fileno()  # type: ignore[attr-defined]
        if fcntl.fcntl(number, fcntl.F_GETFL) & os.O_ACCMODE == os.O_RDONLY:
            raise OSError(errno.EBADF, os.strerror(errno.EBADF))
        real_fsync(number)

    def umask(mask: int) -> int:
        raise AssertionError(
            f"os.umask({mask:#o}) called: the umask is process-wide, a file another thread "
            "creates meanwhile gets the wrong mode; set the mode on the file itself"
        )

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(os, "fsync", fsync)
        patch.setattr(os, "umask", umask)
        patch.delattr(os, "fdatasync", raising=False)
        patch.setitem(sys.modules, "fcntl", None)
        yield


__all__ = ["windows_rules"]
