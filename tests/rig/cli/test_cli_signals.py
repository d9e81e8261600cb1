"""`hwm acquire` ended by a signal, in a real process on the simulated card: SIGTERM and SIGHUP
end it as Stop does (outputs safe, the recording closed and complete, the reason in its events,
exit 1) and double Ctrl-C at 10 ms, 150 ms and 1 s apart, or Ctrl-C to the whole process group,
never leave the file open, hang, or report samples the file does not hold (exit 130)."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from recordings import Recording

REPO = Path(__file__).resolve().parents[3]
POSIX_ONLY = pytest.mark.skipif(
    sys.platform == "win32", reason="POSIX signals; Windows' console events: test_stop_signals"
)
SIGNAL_TO_EXIT_S = 5.0  # the bound for a termination signal
DOUBLE_INTERRUPT_TO_EXIT_S = 15.0
# A progress line of a run under way: "acquire    2.0/60.0 s ..." (every 2 s when not a tty).
PROGRESS = re.compile(r"^acquire\s+(\d+\.\d)/")


class Run:
    """A real-time `hwm acquire --device sim` in its own process group (a signal to the group
    reaches nobody else); its stderr read on a thread so that a wait has a deadline."""

    def __init__(self, out: Path) -> None:
        argv = ["acquire", "--device", "sim", "--rpm", "300", "--seconds", "60"]
        argv += ["--rate", "2000", "--out", str(out)]
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        self.child = subprocess.Popen(
            [sys.executable, "-m", "rig.cli", *argv],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.stderr: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.child.stderr is not None
        for line in self.child.stderr:
            self.stderr.append(line)
            self.lines.put(line)
        self.lines.put(None)

    def wait_for_samples(self, timeout_s: float = 90.0) -> None:
        """Until a progress line says samples were recorded (the first says 0.0 s)."""
        deadline = time.monotonic() + timeout_s
        while True:
            line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            assert line is not None, f"the run ended before it was signalled: {self.stderr}"
            match = PROGRESS.match(line.strip())
            if match and float(match.group(1)) > 0.0:
                return

    def end(self, timeout_s: float) -> tuple[int, str, float]:
        started = time.monotonic()
        # stdout is only the result (far less than a pipe holds); stderr is the reader's.
        self.child.wait(timeout=timeout_s)
        took = time.monotonic() - started
        assert self.child.stdout is not None
        stdout = self.child.stdout.read()
        self.child.stdout.close()
        self._reader.join(10)
        assert self.child.stderr is not None
        self.child.stderr.close()
        return self.child.returncode, stdout, took


@pytest.fixture
def run(tmp_path: Path) -> Iterator[Run]:
    started = Run(tmp_path / "run.h5")
    yield started
    if started.child.poll() is None:  # a failed test leaves no run behind
        os.killpg(started.child.pid, signal.SIGKILL)
        started.child.wait(30)


def _closed_with_every_sample(path: Path, stdout: str, reason: str) -> None:
    with Recording.open(path) as rec:
        assert rec.complete, "the recording was not closed"
        events = rec.events
        held = rec.n_samples
    assert held > 0
    assert any(reason in e.message for e in events), [e.message for e in events]
    said = re.search(r"samples per channel: (\d+)", stdout)
    assert said is not None, stdout
    assert int(said.group(1)) == held  # the result counts what the file holds
    info = subprocess.run(
        [sys.executable, "-m", "rig.cli", "info", str(path)],
        env={**os.environ, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert info.returncode == 0 and re.search(r"format\s+\S+, complete", info.stdout), info


def _ended_as_a_stop(stdout: str) -> None:
    # A stop, not a failure (the outputs' safe state on a stop: test_stop_signals, in-process).
    assert "RUN FAILED" not in stdout, stdout


@POSIX_ONLY
@pytest.mark.parametrize(
    ("name", "meaning"), [("SIGTERM", "a termination signal"), ("SIGHUP", "its terminal closed")]
)
def test_a_termination_signal_mid_run_ends_it_as_stop_does_exit_1(
    run: Run, tmp_path: Path, name: str, meaning: str
) -> None:
    run.wait_for_samples()
    run.child.send_signal(getattr(signal, name))
    code, stdout, took = run.end(timeout_s=60)
    reason = f"stopped by {name} ({meaning})"
    assert code == 1, run.stderr
    assert took < SIGNAL_TO_EXIT_S, took
    assert f"run {reason}" in stdout
    _ended_as_a_stop(stdout)
    _closed_with_every_sample(tmp_path / "run.h5", stdout, reason)
    assert any(reason in line for line in run.stderr)


@POSIX_ONLY
@pytest.mark.parametrize("apart_s", [0.01, 0.15, 1.0])
def test_two_interrupts_leave_a_closed_complete_file_and_exit_130(
    run: Run, tmp_path: Path, apart_s: float
) -> None:
    run.wait_for_samples()
    run.child.send_signal(signal.SIGINT)
    # The gap between the two is the point of the test, so it is slept (not a wait for an
    # event: there is none to wait for).
    time.sleep(apart_s)
    if run.child.poll() is None:
        run.child.send_signal(signal.SIGINT)
    code, stdout, took = run.end(timeout_s=60)
    assert code == 130, run.stderr
    assert took < DOUBLE_INTERRUPT_TO_EXIT_S, took
    _ended_as_a_stop(stdout)
    _closed_with_every_sample(tmp_path / "run.h5", stdout, "stopped by the operator (interrupt)")


@POSIX_ONLY
def test_an_interrupt_to_the_process_group_leaves_a_closed_complete_file(
    run: Run, tmp_path: Path
) -> None:
    # As `timeout -s INT` does: the signal to the process and to its group, at once.
    run.wait_for_samples()
    run.child.send_signal(signal.SIGINT)
    os.killpg(run.child.pid, signal.SIGINT)
    code, stdout, took = run.end(timeout_s=60)
    assert code == 130, run.stderr
    assert took < DOUBLE_INTERRUPT_TO_EXIT_S, took
    _closed_with_every_sample(tmp_path / "run.h5", stdout, "stopped by the operator (interrupt)")
