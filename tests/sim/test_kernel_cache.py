"""Where the compiled kernel is kept, and whether a run will have to compile it first."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim import KERNEL_CACHE_DIR, compile_kernel, kernel_is_compiled
from sim.kernel_cache import choose_cache_dir, user_cache_dir

ROOT = Path(__file__).resolve().parents[2]


def _blocked(folder: Path) -> Path:
    """A path no one can make a folder at, root included: a file stands where a parent should."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "a-file").write_text("")
    return folder / "a-file" / "below"


def test_a_writable_package_folder_keeps_the_cache_beside_the_source(tmp_path: Path) -> None:
    env = {"XDG_CACHE_HOME": str(tmp_path / "user")}
    assert choose_cache_dir(tmp_path / "pkg", env) == tmp_path / "pkg" / "__pycache__"


def test_a_read_only_package_folder_sends_the_cache_to_the_users_cache_folder(
    tmp_path: Path,
) -> None:
    package = _blocked(tmp_path / "site-packages")  # sim/__pycache__ cannot be made
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    if sys.platform.startswith("linux"):
        assert user_cache_dir(env) == tmp_path / "cache" / "hwm-rig" / "numba"
    assert choose_cache_dir(package, env) == user_cache_dir(env)
    assert user_cache_dir(env).is_dir()


def test_with_no_writable_folder_the_kernel_is_not_cached(tmp_path: Path) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("the user cache folder is taken from XDG_CACHE_HOME on Linux only")
    package = _blocked(tmp_path / "pkg")
    env = {"XDG_CACHE_HOME": str(_blocked(tmp_path / "home"))}
    assert choose_cache_dir(package, env) is None


def test_the_users_numba_cache_dir_wins(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "XDG_CACHE_HOME": str(tmp_path / "x")}
    assert choose_cache_dir(tmp_path / "pkg", env) == tmp_path / "mine"


def _compiled_in_fresh_process(cache_dir: Path | None) -> str:
    """In a new interpreter: is the kernel compiled, and where is it cached? ``cache_dir`` is its
    NUMBA_CACHE_DIR, None for this process's own setting."""
    probe = "import sim; print(sim.kernel_is_compiled(), sim.KERNEL_CACHE_DIR)"
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT, env=env
    )
    return out.stdout.strip()


def test_a_fresh_process_knows_whether_the_cache_holds_a_compiled_kernel(tmp_path: Path) -> None:
    compile_kernel()
    assert kernel_is_compiled()
    assert KERNEL_CACHE_DIR is not None
    # The cache this process compiled into holds the kernel; an empty one does not.
    assert _compiled_in_fresh_process(None) == f"True {KERNEL_CACHE_DIR}"
    assert _compiled_in_fresh_process(tmp_path / "empty") == f"False {tmp_path / 'empty'}"
