"""TDMS files (LabVIEW, FlexLogger): channels mapped by name, replayed, imported to HDF5."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, TdmsWriter

from recordings import (
    Recording,
    RecordingFormatError,
    ReplaySource,
    TdmsChannelError,
    TdmsRecording,
    TruncatedRecordingError,
    import_tdms,
    open_recording,
    open_tdms,
)
from recordings.tdms import TdmsSegments, scan_segments
from rig.cli.main import main

RATE = 2000.0


def _write_tdms(path: Path, n: int = 5000, increment: float | None = 1 / RATE) -> np.ndarray:
    data = np.vstack([np.sin(np.arange(n) / 50.0 + k) for k in range(3)])
    props = {"wf_increment": increment} if increment else {}
    with TdmsWriter(path) as writer:
        # Two segments, as a logger writes them while it runs.
        for half in (slice(0, n // 2), slice(n // 2, n)):
            writer.write_segment(
                [
                    GroupObject("Analog", properties={}),
                    ChannelObject("Analog", "Dev1_ai0", data[0, half], properties=props),
                    ChannelObject("Analog", "Dev1_ai1", data[1, half], properties=props),
                    ChannelObject(
                        "Loads", "Dev1_ai2", data[2, half], properties={**props, "unit_string": "V"}
                    ),
                ]
            )
    return data


MAP = {"lvdt_x": "Dev1_ai0", "lvdt_y": "Analog/Dev1_ai1", "cell_damper": "Loads/Dev1_ai2"}


def test_open_tdms_maps_channels_by_name(tmp_path: Path) -> None:
    path = tmp_path / "run.tdms"
    data = _write_tdms(path)
    with open_tdms(path, MAP) as rec:
        assert rec.channel_names == ("lvdt_x", "lvdt_y", "cell_damper")
        assert rec.sample_rate_hz == pytest.approx(RATE)
        assert rec.n_samples == 5000 and rec.duration_s == pytest.approx(2.5)
        np.testing.assert_array_equal(rec.read(0.5, 1.0).data, data[:, 1000:2000])
        # physical_channel names the TDMS channel as --map does (its name when unique).
        assert rec.channels[2].physical_channel == "Dev1_ai2"
        ov = rec.overview(level=1)
        np.testing.assert_array_equal(ov.max[0, 0], data[0, :512].max())


def test_replay_accepts_a_tdms_file(tmp_path: Path) -> None:
    path = tmp_path / "run.tdms"
    data = _write_tdms(path)
    source = ReplaySource(path, speed=None, block_size=1000, channel_map=MAP)
    source.start()
    blocks = []
    while (b := source.read_block()) is not None:
        blocks.append(b)
    source.stop()
    np.testing.assert_array_equal(np.hstack([b.volts for b in blocks]), data)
    assert "TDMS file" in source.description and source.simulated is False


def test_info_of_a_tdms_file_says_its_ranges_are_not_in_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A TDMS file stores no input range: the text says so, the JSON gives null (not NaN)."""
    path = tmp_path / "run.tdms"
    _write_tdms(path)
    maps = [a for name, spec in MAP.items() for a in ("--map", f"{name}={spec}")]
    assert main(["info", str(path), *maps]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.strip().startswith(tuple(MAP))]
    assert len(rows) == 3 and all("range not in the file" in r for r in rows), rows
    assert "nan" not in out.lower()
    assert main(["info", str(path), *maps, "--json"]) == 0
    text = capsys.readouterr().out
    assert "NaN" not in text
    assert [c["range_v"] for c in json.loads(text)["channels"]] == [None, None, None]


def test_import_tdms_writes_a_recording(tmp_path: Path) -> None:
    path = tmp_path / "run.tdms"
    data = _write_tdms(path)
    out = import_tdms(path, tmp_path / "run.h5", MAP, block_samples=1500)
    with Recording.open(out) as rec:
        assert rec.complete and rec.channel_names == tuple(MAP)
        np.testing.assert_array_equal(rec.read().data, data.astype(np.float32))
        assert rec.metadata.source == "TDMS file run.tdms"


def test_without_a_map_every_channel_keeps_its_name(tmp_path: Path) -> None:
    path = tmp_path / "run.tdms"
    _write_tdms(path)
    with open_recording(path) as rec:
        assert rec.channel_names == ("Dev1_ai0", "Dev1_ai1", "Dev1_ai2")


def test_missing_mapped_channels_are_named(tmp_path: Path) -> None:
    path = tmp_path / "run.tdms"
    _write_tdms(path)
    with pytest.raises(TdmsChannelError, match=r"no channel for \['lvdt_z=Dev1_ai9'\].*Dev1_ai0"):
        open_tdms(path, {"lvdt_x": "Dev1_ai0", "lvdt_z": "Dev1_ai9"})


def test_a_tdms_without_rate_or_with_ambiguous_names_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "norate.tdms"
    _write_tdms(path, increment=None)
    with pytest.raises(TdmsChannelError, match="wf_increment"):
        open_tdms(path, MAP)
    with open_tdms(path, MAP, sample_rate_hz=500.0) as rec:
        assert rec.sample_rate_hz == 500.0
    dup = tmp_path / "dup.tdms"
    with TdmsWriter(dup) as writer:
        writer.write_segment(
            [ChannelObject(g, "ai0", np.zeros(4), properties={"wf_increment": 0.1}) for g in "AB"]
        )
    with pytest.raises(TdmsChannelError, match="more than one group"):
        open_tdms(dup)
    with pytest.raises(TdmsChannelError, match="ambiguous"):
        open_tdms(dup, {"x": "ai0"})


def test_a_file_that_is_not_tdms(tmp_path: Path) -> None:
    path = tmp_path / "fake.tdms"
    path.write_bytes(b"hello, not a tdms file at all")
    with pytest.raises(RecordingFormatError, match="not a readable TDMS file"):
        open_tdms(path)
    with pytest.raises(ValueError, match="TDMS files only"):
        open_recording(tmp_path / "x.h5", {"a": "b"})


def _segments(path: Path, segments: int = 4, n: int = 1000) -> np.ndarray:
    data = np.vstack([np.arange(segments * n, dtype=np.float64) + 1000 * k for k in range(2)])
    props = {"wf_increment": 1 / RATE}
    with TdmsWriter(path) as writer:
        for s in range(segments):
            part = slice(s * n, (s + 1) * n)
            writer.write_segment(
                [ChannelObject("Analog", f"ai{k}", data[k, part], properties=props) for k in (0, 1)]
            )
    return data


def test_a_tdms_cut_inside_its_first_segment_is_truncated_and_npTDMS_stays_quiet(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good.tdms"
    _segments(good, segments=1, n=20_000)
    cut = tmp_path / "cut.tdms"
    cut.write_bytes(good.read_bytes()[:200_000])
    truncated = pytest.raises(TruncatedRecordingError, match=r"cut.tdms: truncated TDMS file \(")
    for salvage in (False, True):
        with caplog.at_level("DEBUG"), truncated:
            open_tdms(cut, salvage=salvage)
    assert not [r for r in caplog.records if r.name.startswith("nptdms")]
    capsys.readouterr()
    assert main(["info", str(cut)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "truncated TDMS file" in err and "nothing can be read" in err
    assert "nptdms" not in err and err.count("\n") == 1, err


def test_a_tdms_cut_after_whole_segments_says_what_they_hold(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good.tdms"
    data = _segments(good)
    whole = good.read_bytes()
    cut = tmp_path / "cut.tdms"
    cut.write_bytes(whole[: len(whole) * 5 // 8])  # two whole segments and half of the third
    with pytest.raises(
        TruncatedRecordingError, match=r"first 2 whole segments .*: 2000 samples a channel"
    ):
        open_recording(cut)
    with caplog.at_level("DEBUG"), open_recording(cut, salvage=True) as rec:
        assert isinstance(rec, TdmsRecording) and rec.truncated
        assert rec.n_samples == 2000
        np.testing.assert_array_equal(rec.read().data, data[:, :2000])
        assert rec.notices[0].startswith("truncated TDMS file (segment 3")
    assert not [r for r in caplog.records if r.name.startswith("nptdms")]
    assert main(["info", str(cut), "--salvage"]) == 0
    out = capsys.readouterr().out
    assert "NOTE        truncated TDMS file" in out and "(2000 samples)" in out
    with open_tdms(good) as rec:
        assert not rec.truncated and rec.notices == [] and rec.n_samples == 4000


def test_segment_scan(tmp_path: Path) -> None:
    good = tmp_path / "good.tdms"
    _segments(good, segments=3)
    size = good.stat().st_size
    with good.open("rb") as stream:
        assert scan_segments(stream, size) == TdmsSegments(3, size, size)
        cut = scan_segments(stream, size - 1)
    assert cut.whole == 2 and "segment 3" in cut.cut
    unfinished = tmp_path / "unfinished.tdms"
    raw = bytearray(good.read_bytes())
    raw[12:20] = b"\xff" * 8  # LabVIEW's mark of a segment it never finished
    unfinished.write_bytes(bytes(raw))
    with unfinished.open("rb") as stream:
        found = scan_segments(stream, len(raw))
    assert found.whole == 0 and "never finished" in found.cut


def test_channels_of_unequal_length_are_refused_with_their_lengths(tmp_path: Path) -> None:
    path = tmp_path / "ragged.tdms"
    props = {"wf_increment": 1 / RATE}
    with TdmsWriter(path) as writer:
        writer.write_segment(
            [
                ChannelObject("A", "ai0", np.zeros(40_000), properties=props),
                ChannelObject("A", "ai1", np.zeros(80_000), properties=props),
            ]
        )
    with pytest.raises(
        TdmsChannelError, match=r"ragged.tdms: .*differ in length: ai0 40000 samples, ai1 80000"
    ):
        open_tdms(path)
    with pytest.raises(TdmsChannelError, match=r"lvdt_x \(ai0\) 40000 samples"):
        open_tdms(path, {"lvdt_x": "ai0", "lvdt_y": "A/ai1"})
    with open_tdms(path, {"lvdt_y": "ai1"}) as rec:  # one channel: nothing to cut
        assert rec.n_samples == 80_000


def test_daqmx_channel_names_with_a_slash(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "renamed.tdms"
    props = {"wf_increment": 1 / RATE}
    with TdmsWriter(path) as writer:
        writer.write_segment(
            [ChannelObject("Log", f"Dev1/ai{k}", np.full(10, k), properties=props) for k in (0, 1)]
        )
    with open_tdms(path) as rec:
        assert rec.channel_names == ("Dev1_ai0", "Dev1_ai1")
        assert [c.physical_channel for c in rec.channels] == ["Dev1/ai0", "Dev1/ai1"]
    for spec in ("Dev1/ai1", "Log/Dev1/ai1", "Dev1_ai1"):
        with open_tdms(path, {"lvdt_x": spec}) as rec:
            assert rec.channel_names == ("lvdt_x",) and rec.read().data[0, 0] == 1.0
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Dev1_ai0" in out and "Dev1/ai0" in out
    with pytest.raises(TdmsChannelError, match=r"renamed.tdms .*e\.g\. --map lvdt_x=Dev1/ai0"):
        open_tdms(path, {"lvdt_x": "ai7"})
    with pytest.raises(TdmsChannelError, match=r"renamed.tdms: in the channel map.*'a/b'"):
        open_tdms(path, {"a/b": "Dev1/ai0"})
    out_h5 = import_tdms(path, tmp_path / "renamed.h5")
    with Recording.open(out_h5) as rec:
        assert rec.channel_names == ("Dev1_ai0", "Dev1_ai1")
        assert rec.channels[0].physical_channel == "Dev1/ai0"
    clash = tmp_path / "clash.tdms"
    with TdmsWriter(clash) as writer:
        writer.write_segment(
            [ChannelObject("Log", n, np.zeros(4), properties=props) for n in ("a/b", "a_b")]
        )
    with pytest.raises(TdmsChannelError, match=r"clash.tdms .*'a_b'.*--map a_b=Log/a/b"):
        open_tdms(clash)


def test_nptdms_warnings_are_kept_as_notices_not_printed(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "odd.tdms"
    _segments(path, segments=1, n=10)
    raw = bytearray(path.read_bytes())
    raw[8:12] = (4711).to_bytes(4, "little")  # a version npTDMS does not know: it warns
    path.write_bytes(bytes(raw))
    with caplog.at_level("DEBUG"), open_tdms(path) as rec:
        assert rec.n_samples == 10
        assert any("4711" in n for n in rec.notices), rec.notices
    assert not [r for r in caplog.records if r.name.startswith("nptdms")]
    assert main(["info", str(path)]) == 0
    out, err = capsys.readouterr()
    assert "NOTE" in out and "4711" in out and err == ""
