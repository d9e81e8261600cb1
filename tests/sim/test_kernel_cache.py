"""Where the compiled kernel is kept, whether a run will have to compile it first, and that
`import sim` does not load numba."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim import KERNEL_CACHE_DIR, compile_kernel, kernel_is_compiled
from sim.kernel_cache import (
    KERNEL_SOURCES,
    PACKAGE_DIR,
    STALE_AFTER_S,
    choose_cache_dir,
    kernel_digest,
    mark_used_and_prune,
    user_cache_dir,
)

ROOT = Path(__file__).resolve().parents[2]
DIGEST = "0123456789abcdef"


def _blocked(folder: Path) -> Path:
    """A path no one can make a folder at, root included: a file stands where a parent should."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "a-file").write_text("")
    return folder / "a-file" / "below"


def test_a_writable_package_folder_keeps_the_cache_beside_the_source(tmp_path: Path) -> None:
    env = {"XDG_CACHE_HOME": str(tmp_path / "user")}
    chosen = choose_cache_dir(tmp_path / "pkg", env, DIGEST)
    assert chosen == tmp_path / "pkg" / "__pycache__" / f"kernel-{DIGEST}"
    assert chosen.is_dir()


def test_a_read_only_package_folder_sends_the_cache_to_the_users_cache_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    package = _blocked(tmp_path / "site-packages")  # sim/__pycache__ cannot be made
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    if sys.platform.startswith("linux"):
        assert user_cache_dir() == tmp_path / "cache" / "hwm-rig" / "numba"
    assert choose_cache_dir(package, {}, DIGEST) == user_cache_dir() / f"kernel-{DIGEST}"


def test_with_no_writable_folder_the_kernel_is_not_cached(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if not sys.platform.startswith("linux"):
        pytest.skip("the user cache folder is taken from XDG_CACHE_HOME on Linux only")
    monkeypatch.setenv("XDG_CACHE_HOME", str(_blocked(tmp_path / "home")))
    assert choose_cache_dir(_blocked(tmp_path / "pkg"), {}, DIGEST) is None


def test_the_users_numba_cache_dir_is_the_base(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "XDG_CACHE_HOME": str(tmp_path / "x")}
    chosen = choose_cache_dir(tmp_path / "pkg", env, DIGEST)
    assert chosen == tmp_path / "mine" / f"kernel-{DIGEST}"


def test_a_change_to_the_kernel_or_its_constants_gets_a_new_cache_folder(tmp_path: Path) -> None:
    for name in KERNEL_SOURCES:
        (tmp_path / name).write_bytes((PACKAGE_DIR / name).read_bytes())
    assert kernel_digest(tmp_path) == kernel_digest(PACKAGE_DIR)
    layout = tmp_path / "kernel_layout.py"
    layout.write_text(layout.read_text().replace("NEAR_STICK = 3.0", "NEAR_STICK = 3.5"))
    assert kernel_digest(tmp_path) != kernel_digest(PACKAGE_DIR)
    assert KERNEL_CACHE_DIR is not None
    assert KERNEL_CACHE_DIR.name == f"kernel-{kernel_digest(PACKAGE_DIR)}"


def _fresh_process(probe: str, cache_base: Path | None = None) -> str:
    """``probe``'s output in a new interpreter; ``cache_base`` its NUMBA_CACHE_DIR (None: this
    process's own setting)."""
    env = dict(os.environ)
    if cache_base is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_base)
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT, env=env
    )
    return out.stdout.strip()


def test_a_fresh_process_knows_whether_the_cache_holds_a_compiled_kernel(tmp_path: Path) -> None:
    compile_kernel()
    assert kernel_is_compiled()
    probe = "import sys, sim; print(sim.kernel_is_compiled(), 'numba' in sys.modules)"
    # The cache this process compiled into holds the kernel; an empty one does not. Asking
    # loads no numba either way.
    assert _fresh_process(probe) == "True False"
    assert _fresh_process(probe, tmp_path / "empty") == "False False"


def test_import_sim_loads_no_numba_and_the_first_run_does() -> None:
    probe = (
        "import sys, sim\n"
        "before = 'numba' in sys.modules\n"
        "model = sim.LiveModel(sim.RigParameters())\n"
        "constructed = 'numba' in sys.modules\n"
        "sim.simulate(duration_s=0.01)\n"
        "print(before, constructed, 'numba' in sys.modules)"
    )
    assert _fresh_process(probe) == "False False True"


def test_old_kernels_folders_are_pruned_after_a_month_unused_and_only_they(
    tmp_path: Path,
) -> None:
    now = 2_000_000_000.0
    base = tmp_path / "cache"
    ours = base / f"kernel-{DIGEST}"
    stale, recent = base / "kernel-aaaaaaaaaaaaaaaa", base / "kernel-bbbbbbbbbbbbbbbb"
    unrelated = base / "kernel-notes"  # not a digest folder: never the cache's to remove
    for folder, age_days in ((ours, 90), (stale, 31), (recent, 29), (unrelated, 400)):
        folder.mkdir(parents=True)
        (folder / "kernel.advance-1.py311.nbi").write_text("")
        os.utime(folder, (now - age_days * 86400, now - age_days * 86400))
    assert mark_used_and_prune(ours, now) == [stale]
    assert sorted(p.name for p in base.iterdir()) == sorted(
        [ours.name, recent.name, unrelated.name]
    )
    assert ours.stat().st_mtime == now  # marked as used: the next version will not prune it
    assert mark_used_and_prune(ours, now + STALE_AFTER_S + 1) == [recent]


def test_choosing_the_folder_marks_it_used(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    chosen = choose_cache_dir(tmp_path / "pkg", env, DIGEST)
    assert chosen is not None
    os.utime(chosen, (0, 0))
    assert choose_cache_dir(tmp_path / "pkg", env, DIGEST) == chosen
    assert chosen.stat().st_mtime > STALE_AFTER_S


def test_the_kernels_cache_folder_is_numbas_only_while_it_decorates(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import numba

    from sim import kernel_cache

    monkeypatch.setattr(numba.config, "CACHE_DIR", "someone-elses")
    with kernel_cache.kernel_cache_folder() as cache:
        assert cache is (kernel_cache.KERNEL_CACHE_DIR is not None)
        if kernel_cache.KERNEL_CACHE_DIR is not None:
            assert str(kernel_cache.KERNEL_CACHE_DIR) == numba.config.CACHE_DIR
    assert numba.config.CACHE_DIR == "someone-elses"
    with pytest.raises(RuntimeError), kernel_cache.kernel_cache_folder():
        raise RuntimeError
    assert numba.config.CACHE_DIR == "someone-elses"
    monkeypatch.setattr(kernel_cache, "KERNEL_CACHE_DIR", None)
    with kernel_cache.kernel_cache_folder() as cache:
        assert cache is False
        assert numba.config.CACHE_DIR == "someone-elses"


def test_the_kernel_compiles_with_reference_counts_on_a_numba_without_its_option(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``_nrt`` is numba's own option, not its public interface: this numba has it and the
    kernel uses it; a numba without it compiles the same function with its reference counts
    (numba would only refuse the option on the first call, a kernel that never runs)."""
    import numpy as np

    from sim import kernel_cache

    monkeypatch.setattr(kernel_cache, "KERNEL_CACHE_DIR", None)  # nothing written to a cache

    def total(values: np.ndarray) -> float:
        return float(values.sum())

    assert kernel_cache.numba_compiles_without_reference_counts()  # numba 0.59-0.68 (ours)
    lean = kernel_cache.kernel_function(reference_counted=False)(total)
    assert lean.targetoptions["_nrt"] is False  # type: ignore[attr-defined]
    assert lean(np.arange(4.0)) == 6.0
    monkeypatch.setattr(kernel_cache, "numba_compiles_without_reference_counts", lambda: False)
    counted = kernel_cache.kernel_function(reference_counted=False)(total)
    assert "_nrt" not in counted.targetoptions  # type: ignore[attr-defined]
    assert counted(np.arange(4.0)) == 6.0
