"""The calibration history on disk: a full disk or a crash never corrupts it, a last line cut
short is set aside with a notice, a bad line elsewhere is refused naming file:line."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest

import rig.calibration.history as calibration
from rig.calibration.history import CalibrationError, CalibrationHistory, ChannelCalibration
from rig.cli.main import main

REPO = Path(__file__).resolve().parents[3]


def _entry(n: int, note: str = "") -> ChannelCalibration:
    return ChannelCalibration(
        channel="damper_r1",
        scale=50.0 + n,
        offset_v=-0.001 * n,
        units="N",
        method="tare",
        date=f"2026-12-0{n + 1}T10:00:00Z",
        device="sim",
        note=note or f"tare number {n}",
    )


def _history(tmp_path: Path, n: int = 3) -> CalibrationHistory:
    history = CalibrationHistory(tmp_path / "cal")
    for i in range(n):
        history.append([_entry(i)])
    return history


def _leftovers(history: CalibrationHistory) -> list[str]:
    return sorted(p.name for p in history.directory.iterdir() if p.name.endswith(".part"))


class _DiskFullAfter:
    """A file opened by the writer that takes ``budget`` bytes, then raises ENOSPC (as a full
    disk does: the bytes that fitted are written, the rest is refused)."""

    def __init__(self, handle: Any, budget: int) -> None:
        self._handle = handle
        self._budget = budget

    def write(self, data: bytes) -> int:
        fits = max(0, min(len(data), self._budget))
        self._handle.write(data[:fits])
        self._budget -= fits
        if fits < len(data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return fits

    def __getattr__(self, name: str) -> Any:
        return getattr(self._handle, name)

    def __enter__(self) -> _DiskFullAfter:
        return self

    def __exit__(self, *exc: object) -> None:
        self._handle.close()


def test_a_full_disk_at_any_byte_leaves_the_history_as_it_was(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    history = _history(tmp_path)
    before = history.path.read_bytes()
    new_line = len(json.dumps(_entry(7).as_record(), sort_keys=True)) + 1
    real_fdopen = os.fdopen
    for budget in range(0, len(before) + new_line, 37):
        monkeypatch.setattr(
            calibration.os,
            "fdopen",
            lambda fd, *a, budget=budget, **k: _DiskFullAfter(real_fdopen(fd, *a, **k), budget),
        )
        with pytest.raises(
            CalibrationError, match=r"No space left on device.*history is unchanged"
        ):
            history.append([_entry(7)])
        assert history.path.read_bytes() == before, budget
        assert _leftovers(history) == []
    monkeypatch.setattr(calibration.os, "fdopen", real_fdopen)
    history.append([_entry(7)])  # the disk has room again: nothing stands in the way
    assert history.entries() == [_entry(0), _entry(1), _entry(2), _entry(7)]


def test_a_sync_that_fails_leaves_the_history_as_it_was(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    history = _history(tmp_path)
    before = history.path.read_bytes()

    def no_space(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(calibration.os, "fsync", no_space)
    with pytest.raises(CalibrationError, match="No space left on device"):
        history.append([_entry(7)])
    assert history.path.read_bytes() == before and _leftovers(history) == []


def _child(script: str, limit: int) -> subprocess.CompletedProcess[str]:
    """Run ``script`` in a child whose files may not grow beyond ``limit`` bytes (a full disk)."""
    prelude = textwrap.dedent(
        f"""
        import resource, signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of being killed
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
        """
    )
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(script)],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
        check=False,
    )


@pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE is POSIX")
def test_a_child_with_a_file_size_limit_cannot_tear_the_history(tmp_path: Path) -> None:
    history = _history(tmp_path)
    before = history.path.read_bytes()
    child = _child(
        f"""
        from pathlib import Path
        from rig.calibration.history import CalibrationHistory, CalibrationError, ChannelCalibration
        entry = ChannelCalibration("damper_r1", 55.0, 0.002, "N", "tare", note="x" * 400)
        try:
            CalibrationHistory(Path({str(history.directory)!r})).append([entry])
        except CalibrationError as error:
            print(error)
            raise SystemExit(2)
        """,
        limit=len(before) + 100,
    )
    assert child.returncode == 2, child.stderr
    assert "File too large" in child.stdout and "history is unchanged" in child.stdout
    assert history.path.read_bytes() == before and _leftovers(history) == []
    assert len(history.entries()) == 3


@pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE is POSIX")
def test_an_append_cut_short_by_a_full_disk_elsewhere_is_set_aside(tmp_path: Path) -> None:
    """Another tool (an older hwm-rig, a script) appending in place hits the full disk: the
    history then ends in a torn line, and the next run must not be blocked by it."""
    history = _history(tmp_path)
    before = history.path.read_bytes()
    line = json.dumps(_entry(5).as_record(), sort_keys=True) + "\n"
    child = _child(
        f"""
        with open({str(history.path)!r}, "a") as f:
            f.write({line!r})
        """,
        limit=len(before) + 60,
    )
    assert child.returncode != 0  # the write failed: the disk was full
    assert len(history.path.read_bytes()) == len(before) + 60  # and left 60 bytes of a line
    notices: list[str] = []
    history = CalibrationHistory(history.directory, notify=notices.append)
    assert history.entries() == [_entry(0), _entry(1), _entry(2)]
    assert len(notices) == 1 and "history.jsonl:4: the last line is cut short" in notices[0]


def test_a_history_cut_at_every_byte_of_its_last_line(tmp_path: Path) -> None:
    history = _history(tmp_path)
    data = history.path.read_bytes()
    # A hand-written last entry with text beyond ASCII: a cut may fall inside a character.
    last = json.dumps(_entry(3, note="tare at 21 °C, ±0.5 N").as_record(), ensure_ascii=False)
    data += last.encode("utf-8") + b"\n"
    start = len(data) - len(last.encode("utf-8")) - 1
    whole = [_entry(0), _entry(1), _entry(2)]
    for cut in range(start, len(data) + 1):
        folder = tmp_path / f"cut{cut}"
        folder.mkdir()
        (folder / "history.jsonl").write_bytes(data[:cut])
        notices: list[str] = []
        cut_history = CalibrationHistory(folder, notify=notices.append)
        torn = start < cut < len(data) - 1  # the closing brace is at len(data) - 2
        entries = cut_history.entries()
        if torn:
            assert entries == whole, cut
            assert (
                len(notices) == 1 and "history.jsonl:4: the last line is cut short" in (notices[0])
            ), notices
            assert "using the 3 entries before it" in notices[0]
        else:
            noted = _entry(3, note="tare at 21 °C, ±0.5 N")
            assert entries == (whole if cut == start else [*whole, noted]), cut
            assert notices == []
        # The next calibration written lands on a whole history; the torn bytes are kept aside.
        cut_history.append([_entry(8)])
        again: list[str] = []
        after = CalibrationHistory(folder, notify=again.append).entries()
        assert after == [*entries, _entry(8)] and again == [], cut
        torn_file = folder / "history.torn.jsonl"
        if torn:
            assert torn_file.read_bytes() == data[start:cut] + b"\n"
            assert "moved to" in cut_history.notices[-1]
        else:
            assert not torn_file.exists()


def test_a_bad_line_before_the_last_is_refused_naming_it_and_the_fix(tmp_path: Path) -> None:
    history = _history(tmp_path)
    lines = history.path.read_bytes().split(b"\n")
    for bad, message in (
        (b'{"channel": "damper_r1", "scale": 50', "not a JSON object"),
        (b"[1, 2]", "not a JSON object"),
        (b"\xff\xfe garbage", "not UTF-8 text"),
        (b'{"channel": "damper_r1", "scale": 0, "offset_v": 0, "units": "N"}', "scale 0"),
        (b"[" * 100_000, "not a JSON object"),
    ):
        history.path.write_bytes(b"\n".join([lines[0], bad, *lines[1:]]))
        with pytest.raises(CalibrationError) as caught:
            history.entries()
        text = str(caught.value)
        assert f"{history.path}:2: " in text and message in text, text
        assert "correct or delete that line" in text
        with pytest.raises(CalibrationError, match=":2: "):  # and nothing is added after it
            history.append([_entry(9)])


def test_a_bad_last_line_that_ends_in_a_newline_is_refused_not_set_aside(tmp_path: Path) -> None:
    """A line with its newline was written whole: wrong content, not a write cut short."""
    history = _history(tmp_path)
    history.path.write_bytes(history.path.read_bytes() + b'{"channel": "damper_r1"\n')
    with pytest.raises(CalibrationError, match=r"history.jsonl:4: not a JSON object"):
        history.entries()


def test_a_run_with_a_torn_history_goes_ahead_with_a_note(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    history = _history(tmp_path)
    history.path.write_bytes(history.path.read_bytes() + b'{"channel": "damp')
    cal = ["--calibration-dir", str(history.directory)]
    assert main(["calibrate", "show", "--json", "--device", "sim", *cal]) == 0
    out, err = capsys.readouterr()
    damper = next(e for e in json.loads(out) if e["channel"] == "damper_r1")
    assert damper["scale"] == 52.0  # the last whole entry
    assert err.startswith("hwm: note: ") and "history.jsonl:4: the last line is cut short" in err
    assert err.count("\n") == 1


_WRITER = """
import sys, warnings
if sys.argv[3] == "no-fcntl":
    sys.modules["fcntl"] = None  # as on Windows
    warnings.simplefilter("ignore")  # filelock says it falls back to a lock file here
sys.path.insert(0, {repo!r})
from pathlib import Path
from rig.calibration.history import CalibrationHistory, ChannelCalibration
history = CalibrationHistory(Path(sys.argv[1]))
print("ready", flush=True)
sys.stdin.readline()
for i in range({n}):
    entry = ChannelCalibration(
        channel="damper_r1", scale=1.0 + i, offset_v=0.0, units="N", method="tare",
        note=f"{{sys.argv[2]}} {{i}}",
    )
    history.append([entry])
"""


@pytest.mark.parametrize("fcntl", ["fcntl", "no-fcntl"])
def test_two_writers_at_once_lose_no_entry_with_or_without_fcntl(
    tmp_path: Path, fcntl: str
) -> None:
    """Each append reads the history and replaces it whole: two writers unlocked lose entries
    (each replaces the other's). The lock holds without fcntl too, as on Windows."""
    n = 30
    folder = tmp_path / "cal"
    script = _WRITER.format(repo=str(REPO), n=n)
    writers = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(folder), who, fcntl],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for who in ("cli", "window")
    ]
    try:
        for writer in writers:
            assert writer.stdout is not None and writer.stdout.readline() == "ready\n"
        for writer in writers:
            assert writer.stdin is not None
            writer.stdin.write("go\n")
            writer.stdin.flush()
        for writer in writers:
            _, err = writer.communicate(timeout=120)
            assert writer.returncode == 0, err
    finally:
        for writer in writers:
            if writer.poll() is None:
                writer.kill()
                writer.wait(timeout=30)
    notes = sorted(e.note for e in CalibrationHistory(folder).entries())
    assert notes == sorted(f"{who} {i}" for who in ("cli", "window") for i in range(n))


def test_a_writer_that_holds_the_lock_too_long_is_named_not_waited_for_forever(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import filelock

    history = _history(tmp_path)
    before = history.path.read_bytes()
    monkeypatch.setattr(calibration, "LOCK_TIMEOUT_S", 0.0)  # one try, no waiting here
    with (
        filelock.FileLock(history.directory / calibration.LOCK_FILE),
        pytest.raises(CalibrationError) as refused,
    ):
        history.append([_entry(7)])
    assert str(refused.value) == (
        f"the calibration history {history.path} is being written by another program (it held "
        f"{history.directory / calibration.LOCK_FILE} for 0 s); try again once it has finished"
    )
    assert history.path.read_bytes() == before
    history.append([_entry(7)])  # released: the next append goes ahead
    assert history.entries()[-1] == _entry(7)
