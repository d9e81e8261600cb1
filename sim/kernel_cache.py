"""Where the compiled kernel is cached, and whether a compiled copy is there, without numba.

The compiled copy is kept beside the source (``sim/__pycache__``) when that folder can be
written. An installed package's folder may be read-only (a system or shared site-packages); then
it goes to the user's cache folder, and if no folder can be written the kernel is compiled on
every run rather than failing. ``NUMBA_CACHE_DIR``, when the user sets it, is the base instead.

In that base the kernel has a folder of its own named by a digest of its sources
(``KERNEL_SOURCES``: the kernels, ``kernel_layout.py`` and this module): numba checks only the
decorated function's own file for changes, and the kernel compiles in constants from the layout
module and options from this one, so a change to any gets a fresh folder and a fresh compile.

numba picks a function's cache folder when the function is decorated: ``kernel_function``
decorates the kernel's functions with its setting pointed at the kernel's folder, and gives the
setting back after each for any other user of numba in the process.

Each run marks its folder as used (its modification time); the folders of other digests, left by
earlier versions of the kernel, are removed once none has used them for ``STALE_AFTER_S`` (30
days). Not at once: two installs of different versions may share the user cache folder, and each
would otherwise delete the other's compiled kernel on every run.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import platformdirs

PACKAGE_DIR = Path(__file__).resolve().parent
# The compiled kernels' sources, the constants they compile in, and this module (its
# ``kernel_function`` turns their options into numba's).
KERNEL_SOURCES = (
    "kernel_cache.py",
    "kernel.py",
    "kernel_stick.py",
    "kernel_stick_forces.py",
    "kernel_stick_events.py",
    "kernel_layout.py",
)
STALE_AFTER_S = 30 * 24 * 3600.0
_KERNEL_FOLDER = re.compile(r"kernel-[0-9a-f]{16}")
_Function = TypeVar("_Function", bound=Callable[..., object])


def user_cache_dir() -> Path:
    """This platform's per-user cache folder for the project's compiled kernel (``platformdirs``:
    Linux ``$XDG_CACHE_HOME`` or ``~/.cache``, Windows ``%LOCALAPPDATA%\\hwm-rig\\Cache``,
    macOS ``~/Library/Caches``)."""
    return platformdirs.user_cache_path("hwm-rig", appauthor=False) / "numba"


def writable_folder(folder: Path) -> bool:
    """True if ``folder`` exists or can be made, and a file can be created in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def kernel_digest(package_dir: Path = PACKAGE_DIR) -> str:
    """A digest of the kernel's sources and of the Python running it."""
    digest = hashlib.sha256(f"{sys.version_info[0]}.{sys.version_info[1]}".encode())
    for name in KERNEL_SOURCES:
        digest.update((package_dir / name).read_bytes())
    return digest.hexdigest()[:16]


def choose_cache_dir(
    package_dir: Path = PACKAGE_DIR,
    environ: Mapping[str, str] = os.environ,
    digest: str | None = None,
) -> Path | None:
    """The kernel's cache folder: its digest's folder in the user's ``NUMBA_CACHE_DIR`` if set,
    else in the package's ``__pycache__`` if writable, else in the user cache folder if
    writable; None if none can be written (compile on every run)."""
    chosen = environ.get("NUMBA_CACHE_DIR")
    bases = [Path(chosen)] if chosen else [package_dir / "__pycache__", user_cache_dir()]
    folder_name = f"kernel-{digest or kernel_digest()}"
    for base in bases:
        if writable_folder(base / folder_name):
            mark_used_and_prune(base / folder_name)
            return base / folder_name
    return None


def mark_used_and_prune(folder: Path, now: float | None = None) -> list[Path]:
    """Mark ``folder`` as used now, and remove its sibling kernel folders (other digests) that
    no run has used for ``STALE_AFTER_S``; returns those removed. Never raises: a folder that
    cannot be touched or removed is left as it is."""
    now = time.time() if now is None else now
    removed: list[Path] = []
    try:
        os.utime(folder, (now, now))
        siblings = list(folder.parent.iterdir())
    except OSError:
        return removed
    for sibling in siblings:
        if sibling.name == folder.name or not _KERNEL_FOLDER.fullmatch(sibling.name):
            continue
        try:
            stale = sibling.is_dir() and now - sibling.stat().st_mtime > STALE_AFTER_S
        except OSError:
            continue
        if stale:
            shutil.rmtree(sibling, ignore_errors=True)
            if not sibling.exists():
                removed.append(sibling)
    return removed


# Decided once per process, before the kernel is decorated (numba fixes the folder then).
KERNEL_CACHE_DIR: Path | None = choose_cache_dir()


@contextmanager
def kernel_cache_folder() -> Iterator[bool]:
    """numba's cache folder set to the kernel's while it lasts, and given back after; yields
    whether to cache at all (False when no folder can be written: compile on every run)."""
    import numba

    others = numba.config.CACHE_DIR  # type: ignore[attr-defined]
    if KERNEL_CACHE_DIR is not None:
        numba.config.CACHE_DIR = str(KERNEL_CACHE_DIR)  # type: ignore[attr-defined]
    try:
        yield KERNEL_CACHE_DIR is not None
    finally:
        numba.config.CACHE_DIR = others  # type: ignore[attr-defined]


def kernel_function(
    *, reference_counted: bool = True, **options: Any
) -> Callable[[_Function], _Function]:
    """``numba.njit(**options)`` for a function of the compiled kernel, its compiled copy cached
    in the kernel's folder (loads numba: for the kernel's own modules).

    ``reference_counted=False`` compiles it without numba's reference counts (its ``_nrt``
    option): a function that allocates no array (its scratch arrays handed in) and keeps none
    past its return needs none, and the counts are an atomic increment and decrement on every
    array each call hands to a helper, inlined or not (most of the exact-stick kernel's time
    before, docs/model.md)."""
    if not reference_counted and numba_compiles_without_reference_counts():
        options["_nrt"] = False

    def decorate(function: _Function) -> _Function:
        import numba

        with kernel_cache_folder() as cache:
            compiled: _Function = numba.njit(cache=cache, **options)(function)
        return compiled

    return decorate


def numba_compiles_without_reference_counts() -> bool:
    """Whether this numba has the ``_nrt`` option ``kernel_function`` uses. It is numba's own,
    not part of its public interface (numba 0.59-0.68 have it): a numba without it gets the
    functions compiled with their reference counts, the same results about 2.5x slower, instead
    of a kernel that fails to compile on its first call (numba checks its options only then)."""
    try:
        from numba.core.cpu import CPUTargetOptions
        from numba.core.options import TargetOptions
    except ImportError:
        return False
    return isinstance(getattr(CPUTargetOptions, "_nrt", None), TargetOptions.Mapping)


def kernel_is_compiled() -> bool:
    """True if a run will not compile the kernel first: it is compiled in this process already,
    or numba's index of a compiled copy is in the kernel's cache folder. Cheap, and loads no
    numba; False means the next run compiles (some seconds, once)."""
    compiled = [sys.modules.get(f"sim.{name}") for name in ("kernel", "kernel_stick")]
    if all(module is not None and module.advance.signatures for module in compiled):
        return True
    if KERNEL_CACHE_DIR is None:
        return False
    python = f"py{sys.version_info[0]}{sys.version_info[1]}"
    return all(
        any(KERNEL_CACHE_DIR.glob(f"*/{name}.advance-*.{python}.nbi"))
        for name in ("kernel", "kernel_stick")
    )


__all__ = [
    "KERNEL_CACHE_DIR",
    "KERNEL_SOURCES",
    "PACKAGE_DIR",
    "choose_cache_dir",
    "kernel_cache_folder",
    "kernel_digest",
    "kernel_function",
    "kernel_is_compiled",
    "mark_used_and_prune",
    "user_cache_dir",
    "writable_folder",
]
