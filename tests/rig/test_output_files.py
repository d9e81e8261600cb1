"""The shared output opener: never onto the file read (by any name), never onto a recording,
replace only with force, and a failed write leaves the old file as it was."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from rig.output_files import (
    OutputFileError,
    check_output,
    is_recording_file,
    missing_folder,
    open_output,
)
from tests.locked_folder import unenterable

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


@pytest.fixture
def source(tmp_path: Path) -> Path:
    path = tmp_path / "run.h5"
    path.write_bytes(HDF5_SIGNATURE + b"\0" * 100)
    return path


def _same_file_spellings(
    source: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> list[str]:
    monkeypatch.chdir(tmp_path)
    os.symlink(source, tmp_path / "link.csv")
    os.link(source, tmp_path / "hard.csv")
    (tmp_path / "sub").mkdir()
    os.symlink(tmp_path, tmp_path / "dirlink")
    return [
        str(source),
        "run.h5",
        "./run.h5",
        "sub/../run.h5",
        str(tmp_path / "dirlink" / "run.h5"),
        "link.csv",
        "hard.csv",
    ]


def test_the_file_read_is_refused_by_every_name_even_with_force(
    source: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = source.read_bytes()
    for spelling in _same_file_spellings(source, tmp_path, monkeypatch):
        with (
            pytest.raises(OutputFileError, match="the file this command reads"),
            open_output(spelling, reads=[str(source)], force=True) as out,
        ):
            out.write("time_s\n")
        assert source.read_bytes() == before, spelling


def test_a_recording_is_never_overwritten_even_with_force(tmp_path: Path) -> None:
    other = tmp_path / "other.dat"  # named like anything: the content makes it a recording
    other.write_bytes(HDF5_SIGNATURE + b"\0" * 10)
    tdms = tmp_path / "run.csv"
    tdms.write_bytes(b"TDSm" + b"\0" * 24)
    for path in (other, tdms):
        before = path.read_bytes()
        with pytest.raises(OutputFileError, match="a recording is never overwritten"):
            check_output(path, force=True)
        assert path.read_bytes() == before


def test_an_hdf5_file_with_a_user_block_is_a_recording(tmp_path: Path) -> None:
    path = tmp_path / "ub.h5"
    path.write_bytes(b"x" * 512 + HDF5_SIGNATURE)
    assert is_recording_file(path)
    text = tmp_path / "notes.txt"
    text.write_text("HDF is not at the start\n")
    assert not is_recording_file(text)


def test_an_existing_file_is_replaced_only_with_force(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    with pytest.raises(OutputFileError, match="exists; give --force"):
        check_output(target, option="-o")
    with open_output(target, force=True) as out:
        out.write("new\n")
    assert target.read_text() == "new\n"


def test_a_failed_write_leaves_the_old_file_and_no_leftovers(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    with pytest.raises(RuntimeError), open_output(target, force=True) as out:
        out.write("half")
        raise RuntimeError("disk gone")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_a_symlinked_output_keeps_its_link(tmp_path: Path) -> None:
    real = tmp_path / "real.csv"
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    os.symlink(real, link)
    with open_output(link, force=True) as out:
        out.write("new\n")
    assert link.is_symlink() and real.read_text() == "new\n"


def test_a_new_file_gets_the_users_permissions(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        with open_output(tmp_path / "new.csv") as out:
            out.write("x\n")
    finally:
        os.umask(old)
    assert (tmp_path / "new.csv").stat().st_mode & 0o777 == 0o644


def test_a_folder_or_a_missing_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(OutputFileError, match="is a folder"):
        check_output(tmp_path, force=True)
    with pytest.raises(OutputFileError, match="no such folder"):
        check_output(tmp_path / "nope" / "out.csv")


def test_a_file_in_the_way_of_the_folder_is_named(tmp_path: Path) -> None:
    (tmp_path / "notes").write_text("x")
    for target in (tmp_path / "notes" / "out.csv", tmp_path / "notes" / "a" / "b" / "out.csv"):
        with pytest.raises(OutputFileError) as raised:
            check_output(target)
        assert str(raised.value) == f"{target}: {tmp_path / 'notes'} is a file, not a folder"
    assert missing_folder(tmp_path) is None
    assert missing_folder(tmp_path / "a" / "b") == f"no such folder {tmp_path / 'a' / 'b'}"


def test_an_output_that_became_the_input_meanwhile_is_not_renamed_onto_it(
    source: Path, tmp_path: Path
) -> None:
    target = tmp_path / "out.csv"
    before = source.read_bytes()
    with (
        pytest.raises(OutputFileError, match="the file this command reads"),
        open_output(target, reads=[source], force=True) as out,
    ):
        out.write("rows\n")
        os.symlink(source, target)  # someone links the output to the recording mid-write
    assert source.read_bytes() == before


def test_a_command_without_force_is_not_offered_one(source: Path, tmp_path: Path) -> None:
    """A command with no --force (hwm recover, hwm plot, hwm paper) never tells the user to
    give it, in any of the three refusals; a command with one names its own option."""
    existing = tmp_path / "out.csv"
    existing.write_text("old\n")
    refusals = [
        (existing, [], "exists; give another output file"),
        (source, [], "a recording is never overwritten; give another output file"),
        (tmp_path / "run.h5", [source], "it is never written onto; give another output file"),
    ]
    for target, reads, message in refusals:
        with pytest.raises(OutputFileError) as refused:
            check_output(target, reads=reads, force_option=None)
        assert message in str(refused.value)
        assert "--force" not in str(refused.value)
    with pytest.raises(OutputFileError, match="exists; give --overwrite to overwrite it"):
        check_output(existing, force_option="--overwrite")
    assert existing.read_text() == "old\n"


def test_a_folder_the_user_cannot_enter_or_write_in_is_said_not_raised(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    with unenterable(monkeypatch, locked):
        for target in (locked / "out.csv", locked / "sub" / "out.csv"):
            with pytest.raises(OutputFileError) as raised:
                check_output(target, force=True)
            assert str(raised.value) == (
                f"{target}: cannot enter the folder {locked} (permission denied)"
            )
        assert missing_folder(locked) == f"cannot enter the folder {locked} (permission denied)"
    monkeypatch.setattr(os, "access", lambda path, mode: not mode & os.W_OK)
    assert missing_folder(tmp_path) == f"no permission to write in the folder {tmp_path}"


def test_a_named_pipe_is_neither_opened_nor_replaced(tmp_path: Path) -> None:
    pipe = tmp_path / "out.csv"
    os.mkfifo(pipe)
    assert not is_recording_file(pipe)  # answered without opening it: no writer ever comes
    with pytest.raises(OutputFileError) as raised:
        check_output(pipe, force=True)
    assert str(raised.value) == (
        f"{pipe} is a named pipe (FIFO); an output is a regular file (not even with --force)"
    )
    with pytest.raises(OutputFileError, match="is a character device"):
        check_output(os.devnull, force=True)


def test_a_target_that_cannot_be_replaced_is_one_line_and_left_as_it_was(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On Windows a file open in another program (a CSV in a spreadsheet) cannot be replaced."""
    target = tmp_path / "out.csv"
    target.write_text("old\n")

    def in_use(src: object, dst: object) -> None:
        raise PermissionError(13, "Access is denied")

    monkeypatch.setattr(os, "replace", in_use)
    with (
        pytest.raises(OutputFileError) as refused,
        open_output(target, force=True, option="-o") as out,
    ):
        out.write("new\n")
    assert str(refused.value).startswith(f"-o {target}: cannot be replaced (Access is denied); ")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_a_replaced_file_keeps_its_permissions_and_the_umask_is_never_changed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    target.chmod(0o640)

    def umask(mask: int) -> int:
        raise AssertionError("the umask is process-wide: never changed")

    monkeypatch.setattr(os, "umask", umask)
    with open_output(target, force=True) as out:
        out.write("new\n")
    assert target.stat().st_mode & 0o777 == 0o640 and target.read_text() == "new\n"
