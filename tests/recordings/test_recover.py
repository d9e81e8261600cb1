"""`hwm recover`: a file whose writer was killed becomes a closed, complete copy that plain
h5py and h5dump open (or has its flags cleared in place); the original is never changed."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest

from recordings import Recording
from recordings.errors import TruncatedRecordingError
from rig.cli.main import main
from tests.platforms import KILLED

CHILD = Path(__file__).with_name("writer_child.py")
H5DUMP = shutil.which("h5dump")


def _start(path: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, str(CHILD), "kill", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )


def _flushed(child: subprocess.Popen[str]) -> int:
    assert child.stdout is not None
    line = child.stdout.readline()
    assert line.startswith("flushed "), line
    return int(line.split()[1])


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    """A recording whose writer was SIGKILLed after at least three flushes, and the samples it
    had flushed last."""
    path = tmp_path_factory.mktemp("killed") / "killed.h5"
    with _start(path) as child:
        for _ in range(3):
            last = _flushed(child)
        child.kill()  # SIGKILL; TerminateProcess on Windows: no chance to close the file
        child.wait(timeout=30)
    assert child.returncode == KILLED
    return path, last


@pytest.fixture
def copy_of_killed(killed: tuple[Path, int], tmp_path: Path) -> tuple[Path, int]:
    path, last = killed
    mine = tmp_path / "killed.h5"
    shutil.copyfile(path, mine)
    return mine, last


def _h5dump(path: Path) -> subprocess.CompletedProcess[str]:
    assert H5DUMP is not None
    return subprocess.run(
        [H5DUMP, "-d", "/channels/lvdt_x", "-c", "4", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


@pytest.mark.skipif(H5DUMP is None, reason="h5dump (hdf5-tools) not installed")
def test_a_killed_file_is_refused_by_other_tools_and_info_says_so(
    copy_of_killed: tuple[Path, int], capsys: pytest.CaptureFixture[str]
) -> None:
    path, _ = copy_of_killed
    with pytest.raises(OSError, match="already open for write"):
        h5py.File(path, "r")
    assert _h5dump(path).returncode != 0
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["killed"] is True and f"hwm recover {path}" in info["state"]


@pytest.mark.skipif(H5DUMP is None, reason="h5dump (hdf5-tools) not installed")
def test_recover_writes_a_closed_complete_copy_that_every_tool_opens(
    copy_of_killed: tuple[Path, int], capsys: pytest.CaptureFixture[str]
) -> None:
    path, last = copy_of_killed
    original = path.read_bytes()
    assert main(["recover", str(path)]) == 0
    out = capsys.readouterr().out
    copy = path.with_name("killed-recovered.h5")
    assert f"wrote       {copy}: closed and complete" in out
    assert path.read_bytes() == original  # the evidence is untouched
    with Recording.open(path) as rec:
        n = rec.n_samples
        want = rec.read_indices(0, n)
        events = rec.events
    assert n >= last
    with h5py.File(copy, "r") as f:  # plain h5py, no SWMR
        assert f["complete"][()] == 1
        names = json.loads(f.attrs["channel_names"])
        assert all(f["channels"][c].shape == (n,) for c in names)
        assert f.attrs["recovered_from"] == str(path)
        np.testing.assert_array_equal(f["channels"][names[0]][:], want[0].astype(np.float32))
    dumped = _h5dump(copy)
    assert dumped.returncode == 0, dumped.stderr
    assert 'DATASET "/channels/lvdt_x"' in dumped.stdout
    with Recording.open(copy) as rec:
        assert rec.complete and not rec.live and rec.n_samples == n
        np.testing.assert_array_equal(rec.read_indices(0, n), want)
        assert rec.events[: len(events)] == events
        assert rec.events[-1].kind == "recovered" and f"{n} samples" in rec.events[-1].message
        assert rec.metadata.operator == "A. Tester"
    assert main(["info", str(copy), "--verify"]) == 0
    assert "complete" in capsys.readouterr().out
    assert main(["recover", str(copy)]) == 0  # a closed, complete file: nothing to do
    assert "nothing to recover" in capsys.readouterr().out
    assert main(["recover", str(path)]) == 2  # the copy is a recording: never overwritten
    refusal = capsys.readouterr().err
    assert "a recording is never overwritten" in refusal
    assert "--force" not in refusal  # recover has no such option to offer


def test_recover_never_writes_onto_the_file_it_reads(
    copy_of_killed: tuple[Path, int], capsys: pytest.CaptureFixture[str]
) -> None:
    path, _ = copy_of_killed
    original = path.read_bytes()
    link = path.with_name("link.h5")
    link.symlink_to(path)
    for out in (str(path), str(link)):
        assert main(["recover", str(path), "-o", out]) == 2
        assert "the file this command reads" in capsys.readouterr().err
    assert path.read_bytes() == original


@pytest.mark.skipif(H5DUMP is None, reason="h5dump (hdf5-tools) not installed")
def test_recover_in_place_clears_the_flags(
    copy_of_killed: tuple[Path, int], capsys: pytest.CaptureFixture[str]
) -> None:
    path, last = copy_of_killed
    size = path.stat().st_size
    assert main(["recover", str(path), "--in-place"]) == 0
    assert "cleared its HDF5 status flags in place" in capsys.readouterr().out
    assert path.stat().st_size == size
    with h5py.File(path, "r") as f:
        assert f["channels/lvdt_x"].shape[0] >= last and f["complete"][()] == 0
    assert _h5dump(path).returncode == 0
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "not closed (its writer stopped without closing it)" in out


@pytest.fixture
def running(tmp_path: Path) -> Iterator[Path]:
    path = tmp_path / "running.h5"
    with _start(path) as child:
        _flushed(child)
        try:
            yield path
        finally:
            child.kill()
            child.wait(timeout=30)


def test_a_file_still_being_written_is_not_recovered(
    running: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for extra in ([], ["--in-place"]):
        assert main(["recover", str(running), *extra]) == 2
        err = capsys.readouterr().err
        assert "is being written (process" in err and err.count("\n") == 1
    assert main(["info", str(running)]) == 0
    assert "being written (process" in capsys.readouterr().out


@pytest.mark.parametrize("short_by", [200, 24600])
def test_a_file_caught_mid_flush_is_still_a_file_being_written(
    running: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    short_by: int,
) -> None:
    """Each flush extends the file's end in its header before it writes what lies there: a
    reader that opens it in between finds it shorter than its header says. Marked open for
    writing and held by a process, it is being written, not "truncated beyond repair"."""
    caught = tmp_path / "caught.h5"
    data = running.read_bytes()
    caught.write_bytes(data[: len(data) - short_by])  # the header still marks it open
    monkeypatch.setattr("recordings.recover.writers_of", lambda path: [4242])

    def cut_beyond_repair(path: Path, stored_eof: int) -> None:
        # What a closed file cut short gets; here the zeros past the end would fall on the
        # metadata the flush had not yet written (as they did on a loaded machine).
        raise TruncatedRecordingError(f"{path} is truncated beyond repair")

    monkeypatch.setattr("recordings.damaged.open_cut", cut_beyond_repair)
    assert main(["recover", str(caught)]) == 2
    err = capsys.readouterr().err
    assert "is being written (process 4242 has it open)" in err and err.count("\n") == 1


def test_recover_of_what_is_not_a_recording_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    assert main(["recover", str(text)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not an HDF5 file" in err
