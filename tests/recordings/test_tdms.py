"""TDMS files (LabVIEW, FlexLogger): channels mapped by name, replayed, imported to HDF5."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, TdmsWriter

from recordings import (
    Recording,
    RecordingFormatError,
    ReplaySource,
    TdmsChannelError,
    import_tdms,
    open_recording,
    open_tdms,
)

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
        assert rec.channels[2].physical_channel == "/'Loads'/'Dev1_ai2'"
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
