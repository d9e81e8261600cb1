"""The fault trials that run in moments: each fault injected into a real `hwm acquire` (the
simulated card, as fast as it goes) or a real writer process, then the exit code, the one line
on stderr, the recording (opens, channels of one length, model traces no longer) and its last
event checked. Also in the default suite; all trials: `pytest -m faults` (docs/reliability.md)."""

from __future__ import annotations

import errno
import json
import os
import random
import re
import shutil
import subprocess
import sys
import threading
from collections import namedtuple
from pathlib import Path
from typing import Any

import pytest

import recordings.writer as writer_module
import rig.session.device as device
from daq import FaultPlan
from recordings import Recording
from recordings.store import RecordingStore
from rig.cli.main import main
from tests.platforms import KILLED
from tests.recordings.support import SteppingClock

from .trials import check_recording, compile_the_model, report

pytestmark = pytest.mark.faults


@pytest.fixture(autouse=True, scope="module")
def _compiled_model() -> None:
    compile_the_model()


Usage = namedtuple("Usage", "total used free")
_real_disk_usage = shutil.disk_usage
WRITER_CHILD = Path(__file__).resolve().parents[1] / "recordings" / "writer_child.py"
RATE = 10_000  # the bundled rig file's
ACQUIRE = ["acquire", "--device", "sim", "--fast", "--rpm", "400", "--json"]


def _acquire(
    capsys: pytest.CaptureFixture[str], out: Path, seconds: float = 6.0
) -> tuple[int, dict[str, Any], list[str]]:
    code = main([*ACQUIRE, "--seconds", f"{seconds:g}", "--out", str(out)])
    text, err = capsys.readouterr()
    return code, json.loads(text), err.strip().splitlines()


def _inject(monkeypatch: pytest.MonkeyPatch, plan: FaultPlan) -> None:
    real = device.open_card

    def with_faults(*args: Any, **kwargs: Any) -> Any:
        return real(*args, **kwargs, faults=plan)

    monkeypatch.setattr(device, "open_card", with_faults)


def _failed_line(lines: list[str], *words: str) -> str:
    assert len(lines) == 1, lines
    line = lines[0]
    assert line.startswith("hwm acquire: RUN FAILED: ") and "safe state" in line, line
    for word in words:
        assert word in line, (word, line)
    return line


@pytest.mark.parametrize(
    ("fault", "plan", "words"),
    [
        ("device lost", FaultPlan(device_lost_after_samples=25_000), "device lost"),
        ("overflow", FaultPlan(overflow_after_samples=18_000), "overflow"),
    ],
)
def test_a_card_fault_ends_the_run_safe_with_exit_1_and_a_whole_recording(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    fault: str,
    plan: FaultPlan,
    words: str,
) -> None:
    _inject(monkeypatch, plan)
    out = tmp_path / "run.h5"
    code, result, lines = _acquire(capsys, out)
    assert code == 1 and result["ok"] is False and result["state"] == "failed"
    _failed_line(lines, words)
    at = plan.device_lost_after_samples or plan.overflow_after_samples
    figures = check_recording(out)
    assert figures.complete and figures.samples == at == result["samples_per_channel"]
    assert figures.last_event is not None and figures.last_event.kind == "fault"
    assert words in figures.last_event.message
    report(fault, exit=code, samples=figures.samples, last_event=figures.last_event.message)


def test_a_recorder_that_stops_on_a_full_disk_ends_the_run_with_its_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = {"n": 0}

    def disk_usage(path: Any) -> Any:  # the recorder's checks see the disk fill up
        if threading.current_thread().name.startswith("recorder"):
            seen["n"] += 1
            if seen["n"] >= 4:
                return Usage(10**12, 10**12, 0)
        return _real_disk_usage(path)

    monkeypatch.setattr(writer_module.shutil, "disk_usage", disk_usage)
    monkeypatch.setattr(writer_module, "_system_clock", SteppingClock)
    out = tmp_path / "full.h5"
    code, result, lines = _acquire(capsys, out, seconds=10)
    assert code == 1 and result["state"] == "failed"
    _failed_line(lines, "recorder error", "disk is nearly full")
    figures = check_recording(out)
    assert figures.complete and 0 < figures.samples <= result["samples_per_channel"]
    assert figures.last_event is not None and figures.last_event.kind == "fault"
    assert "disk is nearly full" in figures.last_event.message
    report("full disk (reserve reached)", exit=code, samples=figures.samples)


def test_a_write_error_keeps_every_flushed_sample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = RecordingStore.append_samples
    calls = {"n": 0}

    def failing(self: RecordingStore, position: int, samples: Any) -> None:
        calls["n"] += 1
        if calls["n"] > 12:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(self, position, samples)

    monkeypatch.setattr(RecordingStore, "append_samples", failing)
    monkeypatch.setattr(writer_module, "_system_clock", SteppingClock)
    out = tmp_path / "eio.h5"
    code, result, lines = _acquire(capsys, out, seconds=10)
    assert code == 1 and result["state"] == "failed"
    line = _failed_line(lines, "recorder error", "Input/output error")
    flushed = int(re.search(r"the first (\d+) samples", line).group(1))  # type: ignore[union-attr]
    figures = check_recording(out)
    assert flushed > 0 and figures.samples >= flushed  # nothing flushed is lost
    report("write error", exit=code, flushed=flushed, kept=figures.samples)


def test_a_stalled_display_consumer_never_slows_or_stops_the_run(tmp_path: Path) -> None:
    from tests.rig.session_helpers import config_with, sim_session

    out = tmp_path / "display.h5"
    session, _card, _logged = sim_session(config_with(), 6.0, out)
    taken = threading.Event()
    release = threading.Event()

    def stalled_display() -> None:  # takes one frame, then hangs like a frozen window
        session.frames.get(timeout=30)
        taken.set()
        release.wait(60)

    display = threading.Thread(target=stalled_display, name="stalled display")
    display.start()
    try:
        result = session.run()
    finally:
        release.set()
        display.join(30)
    assert taken.is_set()
    assert result.state == "finished" and result.samples_per_channel == 6 * RATE
    assert session.frames_skipped > 0 and session.frames.qsize() <= session.frames.maxsize
    figures = check_recording(out)
    assert figures.complete and figures.samples == 6 * RATE
    report("stalled display", frames_skipped=session.frames_skipped, samples=figures.samples)


def _flushed(child: subprocess.Popen[str]) -> int:
    assert child.stdout is not None
    line = child.stdout.readline()
    assert line.startswith("flushed "), line
    return int(line.split()[1])


def test_sigkilled_writers_lose_nothing_they_flushed(tmp_path: Path) -> None:
    rng = random.Random(20261215)
    for trial in range(3):
        path = tmp_path / f"killed{trial}.h5"
        with subprocess.Popen(
            [sys.executable, str(WRITER_CHILD), "kill", str(path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        ) as child:
            for _ in range(rng.randint(1, 6)):  # a seeded moment, in flushes
                last = _flushed(child)
            child.kill()  # SIGKILL; TerminateProcess on Windows
            child.wait(timeout=30)
        assert child.returncode == KILLED
        figures = check_recording(path)
        assert not figures.complete and figures.samples >= last
        with Recording.open(path) as rec:
            assert rec.live
        report("SIGKILL (writer)", flushed=last, kept=figures.samples)
