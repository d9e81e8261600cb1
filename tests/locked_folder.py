"""A folder the user may not enter, as a test running as root can have one.

Root enters every folder whatever its mode, so a 0700 folder of another owner cannot be made
here. What the system would do to a user is done by hand instead: looking at anything inside
the folder (``os.stat``, which ``Path.exists`` and ``Path.is_dir`` use) raises PermissionError,
opening or creating a file inside it too, and ``os.access`` says the folder can be neither
entered nor written in.
"""

from __future__ import annotations

import builtins
import errno
import io
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest


def _inside(path: Any, folder: Path) -> bool:
    try:
        given = Path(os.fsdecode(path)) if not isinstance(path, int) else None
    except TypeError:
        return False
    if given is None:
        return False
    absolute = Path(os.path.abspath(given))
    return absolute != folder and folder in absolute.parents


def _denied(path: Any) -> PermissionError:
    return PermissionError(errno.EACCES, os.strerror(errno.EACCES), os.fsdecode(path))


@contextmanager
def unenterable(monkeypatch: pytest.MonkeyPatch, folder: Path) -> Iterator[Path]:
    """While the block runs, ``folder`` behaves as a 0700 folder of another owner does for an
    ordinary user: nothing inside it can be looked at, opened or created."""
    folder = Path(os.path.abspath(folder))
    real_stat, real_access, real_open, real_os_open = os.stat, os.access, builtins.open, os.open

    def stat(path: Any, *args: Any, **kwargs: Any) -> os.stat_result:
        if _inside(path, folder):
            raise _denied(path)
        return real_stat(path, *args, **kwargs)

    def access(path: Any, mode: int, *args: Any, **kwargs: Any) -> bool:
        if Path(os.path.abspath(os.fsdecode(path))) == folder and mode & (os.X_OK | os.W_OK):
            return False
        if _inside(path, folder):
            return False
        return real_access(path, mode, *args, **kwargs)

    def open_(file: Any, *args: Any, **kwargs: Any) -> Any:
        if _inside(file, folder):
            raise _denied(file)
        return real_open(file, *args, **kwargs)

    def os_open(path: Any, *args: Any, **kwargs: Any) -> int:
        if _inside(path, folder):
            raise _denied(path)
        return real_os_open(path, *args, **kwargs)

    with monkeypatch.context() as patch:
        patch.setattr(os, "stat", stat)
        patch.setattr(os, "access", access)
        patch.setattr(builtins, "open", open_)
        patch.setattr(io, "open", open_)  # pathlib's Path.open
        patch.setattr(os, "open", os_open)
        yield folder


__all__ = ["unenterable"]
