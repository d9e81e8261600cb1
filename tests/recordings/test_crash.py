"""A killed writer, a concurrent reader and a real write error, each in a child process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from recordings import Recording
from recordings.overview import reduce_bins
from rig.cli.main import main
from tests.platforms import KILLED

from .support import RATE, block, expected

CHILD = Path(__file__).with_name("writer_child.py")


def _start(mode: str, path: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, str(CHILD), mode, str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _flushed(line: str) -> int:
    assert line.startswith("flushed "), line
    return int(line.split()[1])


def _check_samples(rec: Recording, n: int) -> None:
    assert rec.n_samples >= n
    bl = [block(0, rec.n_samples)]
    np.testing.assert_array_equal(rec.read_indices(0, n), expected(bl, rec.n_samples)[:, :n])


def test_sigkill_leaves_every_flushed_sample_readable_and_a_reader_follows_live(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "killed.h5"
    child = _start("kill", path)
    assert child.stdout is not None
    try:
        first = _flushed(child.stdout.readline())
        # Another process (this one) reads while the child keeps writing.
        with Recording.open(path) as live:
            assert live.live and not live.complete
            _check_samples(live, first)
            second = _flushed(child.stdout.readline())
            live.refresh()
            _check_samples(live, second)
        last = _flushed(child.stdout.readline())
        child.kill()  # SIGKILL; TerminateProcess on Windows
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        child.stdout.close()
        assert child.stderr is not None
        child.stderr.close()
    assert child.returncode == KILLED
    with Recording.open(path) as rec:
        assert rec.live and not rec.complete
        _check_samples(rec, last)
        # The overview the writer had not binned yet is completed from the raw samples.
        ov = rec.overview(level=1)
        raw = rec.read_indices(0, rec.n_samples)
        lo, hi = reduce_bins(raw, raw, ov.samples_per_bin)
        np.testing.assert_array_equal(ov.min, lo)
        np.testing.assert_array_equal(ov.max, hi)
        # A zoom onto the end reaches into the samples the writer had not binned yet.
        zoom = rec.overview(level=1, start_s=rec.duration_s - 1.3)
        first = int(zoom.first_index[0]) // zoom.samples_per_bin
        np.testing.assert_array_equal(zoom.min, lo[:, first:])
        assert rec.duration_s == rec.n_samples / RATE
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "not closed: its writer was killed or lost power" in out
    assert f"hwm recover {path}" in out


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc/self/fd")
def test_a_real_write_error_stops_the_recording_cleanly(tmp_path: Path) -> None:
    # HDF5's own writes fail (EBADF, as from a dying disk); the child must report it, close and
    # exit normally: HDF5 left with a file it cannot close would crash the process at exit.
    path = tmp_path / "failing.h5"
    child = _start("ebadf", path)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 0, err
    lines = out.splitlines()
    flushed = [_flushed(line) for line in lines if line.startswith("flushed ")]
    errors = [line for line in lines if line.startswith("error: ")]
    assert flushed and len(errors) == 1, out
    assert "Bad file descriptor" in errors[0], errors[0]
    assert f"the first {flushed[-1]} samples" in errors[0] and "stay in the file" in errors[0]
    assert "Traceback" not in err
    with Recording.open(path) as rec:
        _check_samples(rec, flushed[-1])
