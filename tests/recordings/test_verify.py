"""Checksums: every chunk carries Fletcher-32, `hwm info --verify` finds a flipped bit and says
which dataset and chunk, and a read of a damaged chunk is one clear error, never a wrong value."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

from recordings import DamagedRecordingError, Recording
from recordings.verify import verify
from rig.cli.main import main

from .support import block, blocks, write

CHUNK = 1024  # at 1000 S/s (recordings.format.chunk_samples)


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "run.h5"
    write(path, blocks([2500] * 4))
    return path


def _chunk_offsets(path: Path, dataset: str) -> list[tuple[int, int, int]]:
    """(chunk number, byte offset, stored size) of each chunk, from HDF5's own chunk index."""
    with h5py.File(path, "r") as f:
        ds = f[dataset]
        out = []
        for i in range(ds.id.get_num_chunks()):
            info = ds.id.get_chunk_info(i)
            out.append((int(info.chunk_offset[0]) // ds.chunks[0], info.byte_offset, info.size))
    return out


def _flip(path: Path, offset: int, bit: int = 3) -> None:
    with path.open("r+b") as f:
        f.seek(offset)
        byte = f.read(1)[0]
        f.seek(offset)
        f.write(bytes([byte ^ (1 << bit)]))


def test_every_chunked_dataset_carries_fletcher32(recording: Path) -> None:
    with h5py.File(recording, "r") as f:
        chunked: list[Any] = []
        f.visititems(lambda _, o: chunked.append(o) if getattr(o, "chunks", None) else None)
        assert len(chunked) > 10
        assert all(ds.fletcher32 for ds in chunked), [d.name for d in chunked if not d.fletcher32]


def test_an_intact_file_verifies(recording: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(recording), "--verify"]) == 0
    out = capsys.readouterr().out
    assert "verify      intact: " in out and "with a Fletcher-32 checksum that matches" in out
    with Recording.open(recording) as rec:
        report = verify(rec)
    assert report.intact and report.checked_chunks == report.chunks - 2  # config and complete
    # 10 000 samples in 1024-sample chunks: 10 a channel, for 3 channels, and the rest.
    assert report.chunks > 3 * 10


def test_random_bit_flips_in_sample_data_are_found_in_the_right_chunk(
    recording: Path, tmp_path: Path
) -> None:
    rng = np.random.default_rng(7)
    original = recording.read_bytes()
    for trial in range(12):
        dataset = ["/channels/lvdt_x", "/channels/lvdt_y", "/channels/cell_spring_l"][trial % 3]
        chunks = _chunk_offsets(recording, dataset)
        number, offset, size = chunks[int(rng.integers(len(chunks)))]
        damaged = tmp_path / f"flip{trial}.h5"
        damaged.write_bytes(original)
        at = offset + int(rng.integers(size - 4))  # inside the samples, not the checksum
        _flip(damaged, at, bit=int(rng.integers(8)))
        with Recording.open(damaged) as rec:
            report = verify(rec)
        assert not report.intact
        assert [(d.dataset, d.chunk) for d in report.damaged] == [(dataset, number)], trial
        assert "checksum mismatch" in report.damaged[0].reason


def test_a_flip_in_the_checksum_itself_is_found(recording: Path) -> None:
    _, offset, size = _chunk_offsets(recording, "/channels/cell_spring_l")[2]
    _flip(recording, offset + size - 2)
    with Recording.open(recording) as rec:
        report = verify(rec)
    assert [(d.dataset, d.chunk, d.first_row, d.stop_row) for d in report.damaged] == [
        ("/channels/cell_spring_l", 2, 2 * CHUNK, 3 * CHUNK)
    ]


def test_info_verify_names_the_damage_and_reading_it_is_one_clear_error(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, offset, _ = _chunk_offsets(recording, "/channels/lvdt_y")[3]
    _flip(recording, offset + 100)
    assert main(["info", str(recording), "--verify"]) == 1
    out = capsys.readouterr().out
    assert "verify      DAMAGED: 1 of" in out
    assert "/channels/lvdt_y chunk 3 (rows 3072–4095, 3.072–4.096 s): checksum mismatch" in out
    assert "duration    10.000 s" in out  # what still reads is shown
    assert main(["info", str(recording), "--verify", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["verify"]["intact"] is False
    assert data["verify"]["damaged"][0]["dataset"] == "/channels/lvdt_y"
    assert main(["info", str(recording)]) == 0  # without --verify: nothing read, nothing found
    capsys.readouterr()
    out_csv = tmp_path / "x.csv"
    assert main(["export", str(recording), "-o", str(out_csv)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "/channels/lvdt_y samples" in err and "--verify" in err
    assert not out_csv.exists()  # no half-written CSV left behind
    with Recording.open(recording) as rec:
        good = rec.read_indices(0, 3 * CHUNK)  # the chunks before it still read
        np.testing.assert_array_equal(good, block(0, 3 * CHUNK).volts.astype(np.float32))
        with pytest.raises(DamagedRecordingError, match="lvdt_y samples 3000–3099"):
            rec.read_indices(3000, 3100)


def test_verify_of_a_tdms_file_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nptdms import ChannelObject, TdmsWriter

    path = tmp_path / "run.tdms"
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("G", "a", np.zeros(8), properties={"wf_increment": 0.1})])
    assert main(["info", str(path), "--verify"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "stores none" in err


def test_a_file_written_without_checksums_is_read_and_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = h5py.Group.create_dataset

    def without(self: h5py.Group, name: str, *args: Any, **kwargs: Any) -> h5py.Dataset:
        kwargs.pop("fletcher32", None)
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", without)
    path = tmp_path / "old.h5"
    write(path, blocks([1500]))
    monkeypatch.undo()
    with Recording.open(path) as rec:
        report = verify(rec)
    assert report.intact and report.checked_chunks == 0
    assert "/channels/lvdt_x" in report.unchecked
    assert "no checksums in" in report.lines()[1]
