"""A campaign killed (SIGKILL) or stopped (Ctrl-C) in the middle of a run, then resumed: the
finished runs are not redone, the cut one is kept aside (recovered, never counted) and run again.
The campaign runs in a real child process, as `hwm campaign run` does on the lab's PC."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from recordings import Recording
from rig.campaign.catalog import Catalog
from tests.cli_support import run_cli
from tests.rig.campaign.support import RATE, campaign_args, write_plan

ROOT = Path(__file__).resolve().parents[3]
# The second run is long enough (as fast as the simulated card goes, a few seconds) that the
# child is caught inside it.
PLAN = """
[campaign]
name = "cut short"

[[run]]
name = "first"
dampers = "1R2L"
rpm = 600
seconds = 8

[[run]]
name = "second"
dampers = "2R2L"
rpm = 600
seconds = 40

[[run]]
name = "third"
dampers = "1R1L"
rpm = 600
seconds = 8
"""
START_TIMEOUT_S = 120.0  # the child's imports and its first run, on a busy machine
POLL_S = 0.02


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _start(plan: Path, out: Path, calibration: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "rig.cli", *campaign_args(plan, out, calibration)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def _flushed_samples(path: Path) -> int:
    """The samples a reader sees in a recording being written (SWMR), 0 before its first flush."""
    try:
        with Recording.open(path, salvage=True) as recording:
            return recording.n_samples
    except (OSError, ValueError, KeyError):  # not yet a whole header
        return 0


def _when_second_run_records(child: subprocess.Popen[bytes], out: Path) -> None:
    """Wait (bounded) until the first run is complete and the second one's file has samples
    flushed."""
    deadline = time.monotonic() + START_TIMEOUT_S
    second = out / "second.h5"
    while time.monotonic() < deadline:
        if child.poll() is not None:
            _, err = child.communicate()
            pytest.fail(f"the campaign ended before its second run: {err.decode()}")
        if second.exists() and _flushed_samples(second) > 0:
            return
        time.sleep(POLL_S)
    child.kill()
    child.wait(10)
    pytest.fail("the second run did not start in time")


def _resume_and_check(
    capsys: pytest.CaptureFixture[str],
    plan: Path,
    out: Path,
    calibration: Path,
    first_digest: str,
) -> None:
    code, stdout, err = run_cli(capsys, *campaign_args(plan, out, calibration, "--resume"))
    assert code == 0, err
    assert "second.h5 set aside as second.cut-1.h5" in err
    assert "campaign complete: every run is done" in stdout
    # The finished run is not redone: its file is the same bytes.
    assert _digest(out / "first.h5") == first_digest
    assert "run 1 of 3" not in stdout
    for name in ("first", "second", "third"):
        with Recording.open(out / f"{name}.h5") as recording:
            assert recording.complete
    runs = {r["file"]: r for r in Catalog(out).runs()}
    assert set(runs) == {"first.h5", "second.h5", "second.cut-1.h5", "third.h5"}
    cut = runs["second.cut-1.h5"]
    assert (cut["counted"], cut["complete"], cut["set_aside"], cut["holds"]) == (0, 0, "cut", [])
    assert all(runs[f]["counted"] == 1 for f in ("first.h5", "second.h5", "third.h5"))
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "3 counted runs" in report and "1 recordings kept but not counted" in report


@pytest.mark.faults
@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX; Windows' kill is the same")
def test_a_campaign_killed_mid_run_resumes_without_redoing_a_finished_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    plan, out, calibration = write_plan(tmp_path, PLAN), tmp_path / "out", tmp_path / "cal"
    child = _start(plan, out, calibration)
    _when_second_run_records(child, out)
    child.send_signal(signal.SIGKILL)
    child.wait(30)
    child.stderr.close()  # type: ignore[union-attr]
    with Recording.open(out / "second.h5", salvage=True) as cut:
        assert not cut.complete  # its writer died with it
    first_digest = _digest(out / "first.h5")
    _resume_and_check(capsys, plan, out, calibration, first_digest)
    with Recording.open(out / "second.cut-1.h5") as kept:
        assert kept.complete and kept.n_samples > 0  # recovered: a closed copy
        assert kept.n_samples < 40 * int(RATE)


@pytest.mark.faults
@pytest.mark.skipif(sys.platform == "win32", reason="sends SIGINT; Windows has Ctrl-C events")
def test_ctrl_c_stops_the_run_cleanly_and_the_campaign_after_it(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    plan, out, calibration = write_plan(tmp_path, PLAN), tmp_path / "out", tmp_path / "cal"
    child = _start(plan, out, calibration)
    _when_second_run_records(child, out)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130, err.decode()
    assert "stopped during 'second': its recording is cut (kept, not counted)" in err.decode()
    assert not (out / "third.h5").exists()
    with Recording.open(out / "second.h5") as stopped:
        assert stopped.complete  # closed cleanly, but short of its samples
        assert stopped.n_samples < 40 * int(RATE)
    _resume_and_check(capsys, plan, out, calibration, _digest(out / "first.h5"))
