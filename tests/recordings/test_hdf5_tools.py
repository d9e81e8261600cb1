"""The files open outside Python: the HDF5 command-line tools (h5dump, h5clear) read them.

These tools are the reference C library, built separately from h5py (Debian's are HDF5 1.10, as
in MATLAB R2021b and later), so they prove the file is plain HDF5 readable by other tools. They
skip only on a developer machine without Debian's hdf5-tools; under CI (which installs them,
see .ci/run) a missing tool fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from daq.clock import ManualClock
from recordings import RecordingWriter

from .support import NAMES, RATE, block, channels, expected, metadata

CHILD = Path(__file__).with_name("writer_child.py")


def _tool(name: str) -> str:
    found = shutil.which(name)
    if found is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed; CI must have Debian's hdf5-tools (.ci/run)")
        pytest.skip(f"{name} is not installed (Debian package hdf5-tools); CI runs this test")
    return found


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, capture_output=True, text=True, timeout=60, check=False)


def _h5dump(*args: str) -> str:
    done = _run(_tool("h5dump"), *args)
    assert done.returncode == 0 and "error" not in done.stderr, done.stderr
    return done.stdout


def _values(dump: str) -> list[str]:
    """The DATA items of ``h5dump -y -w 0`` output for one object."""
    body = dump[dump.index("DATA {") + len("DATA {") : dump.rindex("}\n}")]
    body = body[: body.index("}")]
    return [v.strip() for v in body.replace("\n", " ").split(",") if v.strip()]


def _channel(path: Path, name: str) -> np.ndarray:
    dump = _h5dump("-y", "-w", "0", "-m", "%.9g", "-d", f"/channels/{name}", str(path))
    # Nine significant digits identify a float32 exactly.
    return np.array([float(v) for v in _values(dump)]).astype(np.float32)


def test_h5dump_reads_a_finished_recording(tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=ManualClock())
    with writer:
        writer.submit(block(0, 400))
        writer.submit(block(450, 50))  # 50 samples lost: NaN in the file
        writer.add_event(120, "interlock", "spring cell over 900 N: drive disabled")
        writer.add_event(300, "mark", "operator: start of dwell")
    header = _h5dump("-H", str(path))
    for name in ("format", "format_version", "start_time_utc", "sample_rate_hz", "simulated"):
        assert f'ATTRIBUTE "{name}"' in header, name
    for name in NAMES:
        assert f'DATASET "{name}"' in header, name
    assert "H5T_ENUM" not in header and "H5T_REFERENCE" not in header
    assert "H5T_COMPOUND" not in header

    # Attribute values print as text and numbers.
    assert '"hwm-rig recording"' in _h5dump("-a", "/format", str(path))
    assert _values(_h5dump("-y", "-a", "/simulated", str(path))) == ["1"]
    assert _values(_h5dump("-y", "-a", "/channels/lvdt_y/calibration_scale", str(path))) == ["10"]
    assert '"DCT 1000A"' in _h5dump("-a", "/channels/lvdt_x/sensor_model", str(path))
    assert "rate_hz = 1000" in _h5dump("-d", "/config", str(path))

    # Events print as their text (NUL-terminated strings, not runs of pad bytes).
    messages = _values(_h5dump("-y", "-w", "0", "-d", "/events/message", str(path)))
    assert messages == ['"spring cell over 900 N: drive disabled"', '"operator: start of dwell"']
    assert _values(_h5dump("-y", "-d", "/events/sample_index", str(path))) == ["120", "300"]
    assert _values(_h5dump("-y", "-d", "/gaps/count", str(path))) == ["50"]

    # The samples, to the last bit of the float32 volts; lost ones are NaN.
    want = expected([block(0, 400), block(450, 50)], 500)
    for row, name in enumerate(NAMES):
        np.testing.assert_array_equal(_channel(path, name), want[row].astype(np.float32))


def test_h5dump_reads_a_killed_recording_after_h5clear(tmp_path: Path) -> None:
    h5clear = _tool("h5clear")
    _tool("h5dump")
    path = tmp_path / "killed.h5"
    child = subprocess.Popen(
        [sys.executable, str(CHILD), "kill", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert child.stdout is not None
    try:
        lines = [child.stdout.readline() for _ in range(3)]
        child.kill()  # SIGKILL; TerminateProcess on Windows
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        child.stdout.close()
    flushed = int(lines[-1].split()[1])
    # Left open for writing: HDF5 1.10 tools refuse it until the flag is cleared (on a copy, as
    # the format document advises, so the evidence stays untouched).
    assert _run(_tool("h5dump"), "-H", str(path)).returncode != 0
    copy = tmp_path / "copy.h5"
    shutil.copyfile(path, copy)
    cleared = _run(h5clear, "-s", str(copy))
    assert cleared.returncode == 0, cleared.stderr
    assert 'DATASET "lvdt_x"' in _h5dump("-H", str(copy))
    values = _channel(copy, "lvdt_x")
    assert values.size >= flushed
    want = expected([block(0, flushed)], flushed)[0].astype(np.float32)
    np.testing.assert_array_equal(values[:flushed], want)
    assert re.search(r'"hwm-rig recording"', _h5dump("-a", "/format", str(copy)))
