"""The fault trials that take minutes, run only with `pytest -m faults`: real-time `hwm acquire`
runs SIGKILLed at 20 seeded moments, and a run whose files may not grow past a limit (the full
disk of a small filesystem, as RLIMIT_FSIZE), each in its own process (docs/reliability.md).

A kill trial waits in real time on purpose: the moment of the kill is the point of the trial."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import textwrap
import time
from datetime import datetime
from pathlib import Path

import h5py
import pytest

from recordings import Recording, RecordingFormatError
from rig.cli.main import main
from tests.platforms import KILLED, posix_only

from .trials import check_recording, compile_the_model, report

pytestmark = [pytest.mark.faults, pytest.mark.slow]


@pytest.fixture(autouse=True, scope="module")
def _compiled_model() -> None:
    compile_the_model()  # the children then load the compiled copy, saying nothing


REPO = Path(__file__).resolve().parents[2]
KILLS = 20
FLUSH_INTERVAL_S = 1024 / 2000  # the writer flushes as each chunk completes: 1 Ki at 2 kS/s
# What a kill may lose: the samples since the last flush (at most a chunk), the block the
# session was handling, and the slack of a loaded PC between the kill and the last flush.
LOSS_BOUND_S = FLUSH_INTERVAL_S + 1.0


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO), "QT_QPA_PLATFORM": "offscreen"}


def _wait_for_samples(path: Path, child: subprocess.Popen[bytes], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert child.poll() is None, "the run ended before it was killed"
        if path.exists():
            try:
                with Recording.open(path) as rec:
                    if rec.n_samples > 0:
                        return
            except RecordingFormatError:
                pass
        time.sleep(0.05)
    raise AssertionError(f"no samples in {path} after {timeout_s} s")


@pytest.mark.timeout(1200)  # 20 runs, each started, killed and recovered: minutes, not seconds
def test_sigkill_at_20_seeded_moments_of_a_real_time_run(tmp_path: Path) -> None:
    rng = random.Random(9)
    losses = []
    for trial in range(KILLS):
        path = tmp_path / f"kill{trial:02d}.h5"
        argv = ["acquire", "--device", "sim", "--rpm", "400", "--seconds", "120"]
        argv += ["--rate", "2000", "--out", str(path), "--json"]
        with subprocess.Popen(
            [sys.executable, "-m", "rig.cli.main", *argv],
            env=_env(),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        ) as child:
            _wait_for_samples(path, child, timeout_s=60)
            time.sleep(rng.uniform(0.05, 3.0))
            killed_at = datetime.now().astimezone()
            child.kill()  # SIGKILL; TerminateProcess on Windows
            child.wait(timeout=30)
        assert child.returncode == KILLED
        figures = check_recording(path)
        assert not figures.complete and figures.samples > 0
        # A flush stops where the model traces do: the model is never a block behind.
        assert figures.sim_rows == figures.samples, (trial, figures)
        with Recording.open(path) as rec:
            started = datetime.fromisoformat(rec.start_time_utc.replace("Z", "+00:00"))
        # Wall time from the first sample to the kill, less what the file holds: at least
        # what was lost (the card may have lagged real time, never led it).
        loss = (killed_at - started).total_seconds() - figures.seconds
        losses.append(loss)
        assert loss <= LOSS_BOUND_S, (trial, loss)
        copy = tmp_path / f"kill{trial:02d}-recovered.h5"
        assert main(["recover", str(path), "-o", str(copy), "--json"]) == 0
        with h5py.File(copy, "r") as f:  # plain h5py, as MATLAB and HDFView
            assert f["complete"][()] == 1
            assert f["channels/lvdt_x"].shape[0] == figures.samples
        report(
            f"SIGKILL {trial + 1}/{KILLS}",
            kept_s=round(figures.seconds, 3),
            loss_s=round(loss, 3),
            sim_rows=figures.sim_rows,
            samples=figures.samples,
        )
    report(
        "SIGKILL summary",
        kills=KILLS,
        loss_min_s=round(min(losses), 3),
        loss_median_s=round(sorted(losses)[len(losses) // 2], 3),
        loss_max_s=round(max(losses), 3),
    )


@posix_only("a file size limit (RLIMIT_FSIZE)")
@pytest.mark.timeout(600)
def test_a_file_size_limit_ends_the_run_with_exit_1_and_a_readable_file(tmp_path: Path) -> None:
    path = tmp_path / "limited.h5"
    limit = 3_000_000
    script = textwrap.dedent(
        f"""
        import resource, signal, sys
        # EFBIG past the limit, as on a filesystem whose files cannot grow further (FAT32's
        # 4 GiB); a soft limit, as a user's ulimit -S -f.
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))
        from rig.cli.main import main
        # In real time: the writer flushes as each chunk completes on the card's clock, so
        # several flushes come before the limit (as fast as possible, none might).
        sys.exit(main(["acquire", "--device", "sim", "--rpm", "400", "--seconds",
                       "30", "--out", {str(path)!r}, "--json"]))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1, done.stderr
    assert len(lines) == 1 and lines[0].startswith("hwm acquire: RUN FAILED: "), lines
    assert "File too large" in lines[0] and "safe state" in lines[0]
    flushed = int(lines[0].split("the first ")[1].split(" samples")[0])
    assert path.stat().st_size <= limit
    # The writes are of whole chunks, so the failed one (a chunk past the limit, or the flush
    # after it) leaves the file as at its last flush, not shorter than its header says: it opens
    # as a file whose writer stopped, and is recovered as a closed copy; every flushed sample is
    # there.
    with Recording.open(path) as rec:
        assert not rec.complete
    figures = check_recording(path)
    assert figures.samples >= flushed > 0
    copy = tmp_path / "copy.h5"
    assert main(["recover", str(path), "-o", str(copy), "--json"]) == 0
    with h5py.File(copy, "r") as f:
        assert f["complete"][()] == 1 and f["channels/lvdt_x"].shape[0] == figures.samples
    report("file size limit", exit=done.returncode, flushed=flushed, kept=figures.samples)
