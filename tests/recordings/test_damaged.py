"""Damaged and locked files: the superblock and its checksum, a reader that meets a writer's
lock before the writer switches to SWMR, clearing a killed writer's status flags."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import h5py
import pytest

from recordings import Recording
from recordings.damaged import (
    RecordingLockedError,
    clear_status_flags,
    lookup3,
    open_hdf5,
    read_superblock,
)

from .support import blocks, write


def test_lookup3_gives_jenkins_published_values() -> None:
    # The test values printed by Bob Jenkins' lookup3.c driver (hashlittle).
    assert lookup3(b"") == 0xDEADBEEF
    assert lookup3(b"", 0xDEADBEEF) == 0xBD5B7DDE
    assert lookup3(b"Four score and seven years ago") == 0x17770551
    assert lookup3(b"Four score and seven years ago", 1) == 0xCD628161


def test_the_superblock_of_a_closed_recording_checks_out(tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    write(path, blocks([100]))
    block = read_superblock(path.read_bytes()[:256])
    assert block is not None
    assert (block.version, block.size_of_offsets, block.status_flags) == (3, 8, 0)
    assert block.checksum_ok and block.eof == path.stat().st_size
    damaged = bytearray(path.read_bytes()[:256])
    damaged[30] ^= 1  # a bit of the end-of-file address
    assert not read_superblock(bytes(damaged)).checksum_ok  # type: ignore[union-attr]
    assert read_superblock(b"not hdf5") is None


@pytest.fixture
def locking_writer(tmp_path: Path) -> Iterator[tuple[Path, subprocess.Popen[str]]]:
    """A child that creates an HDF5 file as the recorder does (exclusive, not yet SWMR), holds
    it locked until told, then switches to SWMR and waits."""
    path = tmp_path / "run.h5"
    script = textwrap.dedent(
        f"""
        import sys, h5py, numpy as np
        f = h5py.File({str(path)!r}, "x", libver=("v110", "v110"))
        f.create_dataset("x", shape=(0,), maxshape=(None,), chunks=(8,), dtype=np.float32)
        f.flush()
        print("locked", flush=True)
        if sys.stdin.readline().strip() == "swmr":
            f.swmr_mode = True
            print("swmr", flush=True)
            sys.stdin.readline()
        f.close()
        """
    )
    with subprocess.Popen(
        [sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    ) as child:
        assert child.stdout is not None and child.stdin is not None
        assert child.stdout.readline().strip() == "locked"
        try:
            yield path, child
        finally:
            child.stdin.write("end\n")
            child.stdin.flush()
            child.wait(timeout=30)


def test_a_reader_that_meets_the_writers_lock_waits_for_swmr(
    locking_writer: tuple[Path, subprocess.Popen[str]],
) -> None:
    path, child = locking_writer
    assert child.stdin is not None and child.stdout is not None
    waits: list[float] = []

    def sleep(seconds: float) -> None:  # the writer switches while the reader waits
        waits.append(seconds)
        if len(waits) == 1:
            child.stdin.write("swmr\n")  # type: ignore[union-attr]
            child.stdin.flush()  # type: ignore[union-attr]
            assert child.stdout.readline().strip() == "swmr"  # type: ignore[union-attr]

    now = [0.0]

    def clock() -> float:
        now[0] += 0.02
        return now[0]

    file, swmr, _ = open_hdf5(path, clock=clock, sleep=sleep)
    with file:
        assert swmr and "x" in file
    assert len(waits) == 1


def test_a_file_locked_for_good_is_refused_after_the_bound(
    locking_writer: tuple[Path, subprocess.Popen[str]],
) -> None:
    path, _ = locking_writer
    now = [0.0]
    waits: list[float] = []

    def clock() -> float:
        return now[0]

    def sleep(seconds: float) -> None:
        waits.append(seconds)
        now[0] += 0.5

    with pytest.raises(RecordingLockedError, match="locked by a program that has it open"):
        open_hdf5(path, lock_wait_s=2.0, clock=clock, sleep=sleep)
    assert len(waits) == 4  # 0, 0.5, 1.0, 1.5 s tried; at 2.0 s it gives up


def _killed(tmp_path: Path) -> Path:
    path = tmp_path / "killed.h5"
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        sys.path.insert(0, {str(Path(__file__).resolve().parents[2])!r})
        from recordings import RecordingWriter
        from tests.recordings.support import RATE, block, channels, metadata
        w = RecordingWriter({str(path)!r}, channels(), RATE, metadata())
        w.start()
        for k in range(6):
            w.submit(block(k * 500, 500), timeout_s=10.0)
        w.flush()
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], timeout=60, check=False)
    assert done.returncode == -9
    return path


def test_clearing_a_killed_writers_flags_lets_plain_h5py_open_it(tmp_path: Path) -> None:
    path = _killed(tmp_path)
    with pytest.raises(OSError, match="already open for write"):
        h5py.File(path, "r")
    before = clear_status_flags(path)
    assert before.open_for_writing
    after = read_superblock(path.read_bytes()[:256])
    assert after is not None and after.status_flags == 0 and after.checksum_ok
    with h5py.File(path, "r") as f:
        assert f["channels/lvdt_x"].shape[0] == 3000
    with Recording.open(path) as rec:
        assert rec.n_samples == 3000 and not rec.complete
    assert clear_status_flags(path).status_flags == 0  # nothing left to clear
