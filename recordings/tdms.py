"""TDMS files from LabVIEW or FlexLogger, read as recordings and converted to HDF5 ones.

Channels are mapped by name: the map says which TDMS channel holds each rig channel, as
``"Group/Channel"`` or just ``"Channel"`` when the name is unique in the file. Values are taken
as npTDMS returns them, with the file's own scaling applied (volts for a DAQmx voltage channel).
The rate comes from the waveform property ``wf_increment`` (seconds per sample).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt
from nptdms import TdmsFile

from recordings.base import RecordingBase
from recordings.errors import RecordingFormatError, TdmsChannelError
from recordings.metadata import ChannelInfo, RecordingMetadata
from recordings.writer import RecordingWriter


class TdmsRecording(RecordingBase):
    """A TDMS file opened in streaming mode: samples are read only when a window is asked."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        channel_map: Mapping[str, str] | None = None,
        sample_rate_hz: float | None = None,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingFormatError(f"{self.path}: no such file")
        # Our own stream, so it is closed on every failure (npTDMS leaves its own open then).
        self._stream = self.path.open("rb")
        try:
            if self._stream.read(4) != b"TDSm":
                raise RecordingFormatError(
                    f"{self.path} is not a readable TDMS file (no TDSm lead-in)"
                )
            self._stream.seek(0)
            try:
                self._tdms = TdmsFile.open(self._stream)
            except Exception as error:  # npTDMS raises ValueError, struct.error, EOFError, ...
                raise RecordingFormatError(
                    f"{self.path} is not a readable TDMS file: {error}"
                ) from None
            self._setup(channel_map, sample_rate_hz)
        except BaseException:
            self.close()
            raise

    def _setup(self, channel_map: Mapping[str, str] | None, sample_rate_hz: float | None) -> None:
        by_path = {}
        by_name: dict[str, list[str]] = {}
        for group in self._tdms.groups():
            for channel in group.channels():
                key = f"{group.name}/{channel.name}"
                by_path[key] = channel
                by_name.setdefault(channel.name, []).append(key)
        if channel_map is None:
            names = [c.name for c in by_path.values()]
            duplicates = sorted({n for n in names if names.count(n) > 1})
            if duplicates:
                raise TdmsChannelError(
                    f"{self.path} has channels {duplicates} in more than one group; give a "
                    f"channel map (NAME=Group/Channel)"
                )
            channel_map = {c.name: key for key, c in by_path.items()}
        if not channel_map:
            raise TdmsChannelError(f"{self.path} has no channels")
        chosen = []
        missing, ambiguous = [], []
        for name, spec in channel_map.items():
            if spec in by_path:
                chosen.append((name, by_path[spec]))
            elif len(by_name.get(spec, [])) == 1:
                chosen.append((name, by_path[by_name[spec][0]]))
            elif spec in by_name:
                ambiguous.append(f"{spec} (in {by_name[spec]})")
            else:
                missing.append(f"{name}={spec}")
        if missing or ambiguous:
            parts = []
            if missing:
                parts.append(f"has no channel for {missing}")
            if ambiguous:
                parts.append(f"has ambiguous channel names {ambiguous}")
            raise TdmsChannelError(
                f"{self.path} {' and '.join(parts)}; its channels are {sorted(by_path)}"
            )
        self._channels = [channel for _, channel in chosen]
        self.channels = tuple(
            ChannelInfo(
                name,
                physical_channel=ch.path,
                units=str(ch.properties.get("unit_string", "V")),
                range_v=math.nan,
            )
            for name, ch in chosen
        )
        self.sample_rate_hz = self._rate(sample_rate_hz)
        self._n = min(len(ch) for ch in self._channels)
        props = self._tdms.properties
        self.metadata = RecordingMetadata(
            notes=str(props.get("description", "")),
            source=f"TDMS file {self.path.name}",
            config_text="\n".join(f"{k} = {v}" for k, v in props.items()),
        )

    def _rate(self, override: float | None) -> float:
        if override is not None:
            if not (math.isfinite(override) and override > 0):
                raise ValueError(f"sample_rate_hz must be > 0, got {override}")
            return float(override)
        increments = {}
        for ch in self._channels:
            inc = ch.properties.get("wf_increment")
            if inc is None or not float(inc) > 0:
                raise TdmsChannelError(
                    f"{self.path}: channel {ch.path} has no wf_increment property, so its rate is "
                    f"unknown; give the sample rate"
                )
            increments[ch.path] = float(inc)
        values = list(increments.values())
        if max(values) - min(values) > 1e-9 * max(values):
            raise TdmsChannelError(
                f"{self.path}: the mapped channels have different sample intervals {increments}"
            )
        return 1.0 / values[0]

    @property
    def description(self) -> str:
        return f"TDMS file {self.path}"

    @property
    def n_samples(self) -> int:
        return self._n

    def _read_into(self, start: int, stop: int, out: npt.NDArray[np.float64]) -> None:
        for row, channel in zip(out, self._channels, strict=True):
            row[:] = channel[start:stop]

    def close(self) -> None:
        tdms = getattr(self, "_tdms", None)
        if tdms is not None:
            tdms.close()
        self._stream.close()

    def __enter__(self) -> TdmsRecording:
        return self


def open_tdms(
    path: str | os.PathLike[str],
    channel_map: Mapping[str, str] | None = None,
    sample_rate_hz: float | None = None,
) -> TdmsRecording:
    """Open a TDMS file as a recording; every mapped channel must exist."""
    return TdmsRecording(path, channel_map, sample_rate_hz)


def import_tdms(
    tdms_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    channel_map: Mapping[str, str] | None = None,
    *,
    metadata: RecordingMetadata | None = None,
    sample_rate_hz: float | None = None,
    block_samples: int = 100_000,
) -> Path:
    """Convert a TDMS file into an HDF5 recording written by the same writer (with overview)."""
    # Deferred: any daq import runs daq/__init__ (the simulated card, numba); opening a TDMS
    # file for reading needs none of it.
    from daq.block import Block

    with open_tdms(tdms_path, channel_map, sample_rate_hz) as tdms:
        meta = metadata or tdms.metadata
        writer = RecordingWriter(out_path, tdms.channels, tdms.sample_rate_hz, meta, queue_blocks=8)
        with writer:
            for start in range(0, tdms.n_samples, block_samples):
                data = tdms.read_indices(start, start + block_samples)
                block = Block(start, tdms.sample_rate_hz, tdms.channel_names, data)
                writer.submit(block, timeout_s=60.0)
        if writer.error is not None:
            raise writer.error
    return Path(out_path)
