"""Damaged and locked files: the superblock and its checksum, a reader that meets a writer's
lock before the writer switches to SWMR (or Windows' sharing and lock violations), the processes
that have a file open, clearing a killed writer's status flags."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest

from recordings import DamagedRecordingError, Recording, damaged
from recordings.damaged import (
    RecordingLockedError,
    clear_status_flags,
    is_sharing_violation,
    lookup3,
    open_hdf5,
    read_superblock,
    writers_of,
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


def _windows_error(winerror: int, text: str) -> OSError:
    """What Python raises on Windows for a file in use: errno EACCES, the system's code in
    ``winerror`` (the attribute exists only there, so it is set by hand here)."""
    error = PermissionError(13, text)
    error.winerror = winerror  # type: ignore[attr-defined]
    return error


SHARING_VIOLATIONS = [
    # Python's open() of a file another program opened without sharing it (a writer laying the
    # file out, an antivirus scan).
    _windows_error(
        32, "The process cannot access the file because it is being used by another process"
    ),
    # ERROR_LOCK_VIOLATION: a range of it locked.
    _windows_error(
        33,
        "The process cannot access the file because another process has locked "
        "a portion of the file",
    ),
    # h5py's words for HDF5's own lock on Windows (no winerror: h5py raises a plain OSError).
    OSError(
        "Unable to synchronously open file (unable to lock file, errno = 33, error message = "
        "'The process cannot access the file because another process has locked a portion of "
        "the file.')"
    ),
    OSError("Unable to open file (file read failed: sharing violation)"),
]


@pytest.mark.parametrize(
    "error", SHARING_VIOLATIONS, ids=["winerror32", "winerror33", "h5py", "text"]
)
@pytest.mark.parametrize("where", ["read_head", "h5py.File"])
def test_a_file_in_use_for_a_moment_on_windows_is_opened_once_it_is_free(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: OSError, where: str
) -> None:
    path = tmp_path / "run.h5"
    write(path, blocks([100]))
    refusals = [error, error]
    real = damaged.read_head if where == "read_head" else h5py.File

    def in_use_then_free(*args: object, **kwargs: object) -> object:
        if refusals:
            raise refusals.pop()
        return real(*args, **kwargs)  # type: ignore[operator]

    if where == "read_head":
        monkeypatch.setattr(damaged, "read_head", in_use_then_free)
    else:
        monkeypatch.setattr(damaged.h5py, "File", in_use_then_free)
    waits: list[float] = []
    file, swmr, _ = open_hdf5(path, clock=lambda: 0.0, sleep=waits.append)
    with file:
        assert not swmr and file["channels/lvdt_x"].shape == (100,)
    assert len(waits) == 2 and not refusals


def test_a_file_in_use_for_good_is_refused_after_the_bound_naming_the_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "run.h5"
    write(path, blocks([100]))

    def in_use(path: Path, n: int = 256) -> bytes:
        raise SHARING_VIOLATIONS[0]

    monkeypatch.setattr(damaged, "read_head", in_use)
    now = [0.0]

    def sleep(seconds: float) -> None:
        now[0] += 0.5

    with pytest.raises(RecordingLockedError) as refused:
        open_hdf5(path, lock_wait_s=2.0, clock=lambda: now[0], sleep=sleep)
    assert str(refused.value).startswith(
        f"{path} is in use by another program that does not share it (The process cannot "
        "access the file because it is being used by another process), still after 2 s"
    )


@pytest.mark.parametrize(
    "error",
    [
        PermissionError(13, "Permission denied"),  # a real refusal: retrying would not help
        OSError(32, "Broken pipe"),  # errno 32 on POSIX is no sharing violation
        OSError(33, "Numerical argument out of domain"),
        OSError("Unable to open file (file signature not found)"),
    ],
)
def test_other_errors_are_not_taken_for_a_file_in_use(error: OSError) -> None:
    assert not is_sharing_violation(error)
    assert all(is_sharing_violation(e) for e in SHARING_VIOLATIONS)


def test_the_processes_that_have_a_file_open_are_found_by_any_name(tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    path.write_bytes(b"x")
    other = tmp_path / "other.h5"
    other.write_bytes(b"y")
    link = tmp_path / "hard.h5"
    os.link(path, link)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; f = open(sys.argv[1], 'r+b'); print(1, flush=True); sys.stdin.read()",
            str(link),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "1"
        with path.open("rb"):  # the reader's own handle is never counted
            assert writers_of(path) == [holder.pid]
            assert writers_of(link) == [holder.pid]
        assert writers_of(other) == []
        assert writers_of(tmp_path / "missing.h5") == []
    finally:
        holder.communicate("", timeout=30)
    assert writers_of(path) == []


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


@pytest.mark.skipif(sys.platform == "win32", reason="kills its writer with SIGKILL (POSIX)")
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


def _replace(path: Path, where: str, data: object) -> None:
    with h5py.File(path, "a") as f:
        del f[where]
        f[where] = data


@pytest.mark.parametrize(
    ("data", "problem"),
    [
        (1.5, "has shape (), not a 1-D dataset of floating-point readings"),
        (
            np.zeros((10, 3), np.float32),
            "has shape (10, 3), not a 1-D dataset of floating-point readings",
        ),
        (np.array([b"a", b"b"]), "holds |S1 values, not a 1-D dataset of floating-point readings"),
        (np.arange(100), "holds int64 values, not a 1-D dataset of floating-point readings"),
    ],
)
def test_a_channel_of_the_wrong_shape_or_type_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], data: object, problem: str
) -> None:
    from rig.cli.main import main

    path = tmp_path / "run.h5"
    write(path, blocks([100]))
    _replace(path, "channels/lvdt_y", data)
    for argv in (["info", str(path)], ["info", str(path), "--salvage"], ["recover", str(path)]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"/channels/lvdt_y {problem}" in err, err


def test_a_damaged_table_is_refused_and_set_aside_with_salvage(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from rig.cli.main import main

    path = tmp_path / "run.h5"
    write(path, blocks([100]))
    _replace(path, "events/kind", np.zeros((3, 2)))
    assert main(["info", str(path)]) == 2
    err = capsys.readouterr().err
    assert "/events/kind has shape (3, 2)" in err and "--salvage" in err
    assert main(["info", str(path), "--salvage"]) == 0
    out = capsys.readouterr().out
    assert "NOTE        /events/kind has shape (3, 2)" in out and "events      0" in out
    assert "(100 samples)" in out


def _tdms_with_damaged_metadata(path: Path) -> None:
    from nptdms import ChannelObject, TdmsWriter

    props = {"wf_increment": 0.001, "unit_string": "V"}
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "lvdt_x", np.arange(50.0), properties=props)])
    data = bytearray(path.read_bytes())
    at = data.index(b"unit_string")
    data[at + 1] = 0xF1  # no longer UTF-8
    path.write_bytes(bytes(data))


def test_damaged_tdms_metadata_is_one_line_not_raw_nptdms_warnings(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    from rig.cli.main import main

    path = tmp_path / "run.tdms"
    _tdms_with_damaged_metadata(path)
    assert main(["info", str(path)]) == 2
    out, err = capfd.readouterr()
    assert err.count("\n") == 1 and "TDMS metadata is damaged (1 name or property" in err, err
    assert "nptdms" not in err and "WARNING" not in err
    assert main(["info", str(path), "--salvage"]) == 0
    out, err = capfd.readouterr()
    assert "NOTE        TDMS metadata damaged" in out and "(50 samples)" in out
    assert err == ""


def test_a_damaged_run_up_column_is_refused_and_set_aside_with_salvage(tmp_path: Path) -> None:
    from daq.clock import ManualClock
    from recordings import RecordingWriter
    from recordings import format as fmt

    from .support import RATE, block, channels, metadata

    path = tmp_path / "run.h5"
    with RecordingWriter(
        path, channels(), RATE, metadata(), clock=ManualClock(), run_up=True
    ) as writer:
        writer.submit(block(0, 100))
        writer.set_run_up({name: np.ones(2, dtype) for name, _, dtype in fmt.RUN_UP_COLUMNS})
    _replace(path, "result/run_up/speed_rpm", np.array([b"a", b"b"]))
    with pytest.raises(DamagedRecordingError, match="/result/run_up/speed_rpm holds"):
        Recording.open(path)
    with Recording.open(path, salvage=True) as rec:
        assert rec.run_up is None and rec.n_samples == 100
        assert any("/result/run_up/speed_rpm" in note for note in rec.notices)
