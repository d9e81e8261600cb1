"""Where the compiled kernel is cached: a folder the user can write, chosen before compiling.

numba caches next to the source (``sim/__pycache__``) by default. An installed package's folder
may be read-only (a system or shared site-packages); then the kernel goes to the user's cache
folder instead, and if no folder can be written it is compiled on every run rather than failing.
``NUMBA_CACHE_DIR``, when the user sets it, is honoured as numba documents.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def user_cache_dir(environ: Mapping[str, str] = os.environ) -> Path:
    """This platform's per-user cache folder for the project's compiled kernel."""
    if sys.platform == "win32":
        base = Path(environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
        return base / "hwm-rig" / "Cache" / "numba"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "hwm-rig" / "numba"
    base = Path(environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "hwm-rig" / "numba"


def writable_folder(folder: Path) -> bool:
    """True if ``folder`` exists or can be made, and a file can be created in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def choose_cache_dir(
    package_dir: Path = PACKAGE_DIR, environ: Mapping[str, str] = os.environ
) -> Path | None:
    """The folder the kernel is cached in: the user's ``NUMBA_CACHE_DIR`` if set, else the
    package's ``__pycache__`` if writable, else the user cache folder if writable, else None
    (nowhere: compile on every run)."""
    chosen = environ.get("NUMBA_CACHE_DIR")
    if chosen:
        return Path(chosen)
    for folder in (package_dir / "__pycache__", user_cache_dir(environ)):
        if writable_folder(folder):
            return folder
    return None


__all__ = ["PACKAGE_DIR", "choose_cache_dir", "user_cache_dir", "writable_folder"]
