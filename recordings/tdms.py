"""TDMS files from LabVIEW or FlexLogger, read as recordings and converted to HDF5 ones.

Channels are mapped by name: the map says which TDMS channel holds each rig channel, as
``"Group/Channel"`` or just ``"Channel"`` when the name is unique in the file. Values are taken
as npTDMS returns them, with the file's own scaling applied (volts for a DAQmx voltage channel).
The rate comes from the waveform property ``wf_increment`` (seconds per sample).

A TDMS channel name may hold a '/' (DAQmx logs name channels ``Dev1/ai0``); without a map such a
channel is read as ``Dev1_ai0``. Channels must be of equal length (they are sampled together);
a file whose last segment is cut off is refused as truncated, or read at its whole segments with
``salvage``. npTDMS's log warnings are kept in ``notices``, never printed.
"""

from __future__ import annotations

import io
import logging
import math
import os
import struct
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from nptdms import TdmsFile

from recordings.base import RecordingBase
from recordings.errors import (
    DamagedRecordingError,
    RecordingFormatError,
    TdmsChannelError,
    TruncatedRecordingError,
)
from recordings.file_view import FixedLengthView
from recordings.metadata import ChannelInfo, RecordingMetadata
from recordings.writer import RecordingWriter

_LEAD_IN_BYTES = 28
_SEGMENT_INCOMPLETE = 0xFFFF_FFFF_FFFF_FFFF
_TOC_BIG_ENDIAN = 1 << 6


@dataclass(frozen=True, slots=True)
class TdmsSegments:
    """How much of a TDMS file is whole: ``whole`` segments in its first ``intact_bytes``.

    ``cut`` says what is wrong with the rest (empty when the file ends after a whole segment).
    """

    whole: int
    intact_bytes: int
    size: int
    cut: str = ""


def scan_segments(stream: Any, size: int) -> TdmsSegments:
    """Walk the segments' lead-ins (tag, ToC mask, version, next-segment offset, raw offset).

    A segment is whole when the file holds all of it: its lead-in, metadata and raw data up to
    where its next-segment offset points. LabVIEW writes an all-ones offset into a segment it
    did not finish (it stopped, crashed or lost power).
    """
    at, whole = 0, 0
    while at < size:
        stream.seek(at)
        lead = stream.read(_LEAD_IN_BYTES)
        number = f"segment {whole + 1} (at byte {at})"
        if len(lead) < _LEAD_IN_BYTES:
            return TdmsSegments(whole, at, size, f"{number} is cut inside its lead-in")
        if lead[:4] != b"TDSm":
            return TdmsSegments(
                whole, at, size, f"{number} does not start with TDSm but {lead[:4]!r}"
            )
        toc = int.from_bytes(lead[4:8], "little")
        order = ">" if toc & _TOC_BIG_ENDIAN else "<"
        _version, next_offset, _raw_offset = struct.unpack(order + "lQQ", lead[8:28])
        if next_offset == _SEGMENT_INCOMPLETE:
            return TdmsSegments(whole, at, size, f"{number} was never finished by its writer")
        end = at + _LEAD_IN_BYTES + next_offset
        if end > size:
            return TdmsSegments(whole, at, size, f"{number} needs the file to reach byte {end}")
        whole += 1
        at = end
    return TdmsSegments(whole, at, size)


# A notice quotes at most this much of a message: npTDMS puts whole damaged segments in some.
_NOTICE_LENGTH = 160
# What npTDMS logs when a name or a property of the file is not UTF-8 text: damaged metadata.
_DECODING_WARNING = "Error decoding string"


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        message = " ".join(record.getMessage().split())
        if len(message) > _NOTICE_LENGTH:
            message = message[: _NOTICE_LENGTH - 1] + "…"
        self.messages.append(message)


@contextmanager
def _nptdms_warnings(into: list[str]) -> Iterator[None]:
    """Keep what npTDMS logs (``[nptdms.reader WARNING] …``) out of the terminal, in ``into``.

    npTDMS gives each of its modules a logger with its own stderr handler, so each of them is
    redirected, not only the package's."""
    names = ["nptdms"] + [
        name for name in logging.Logger.manager.loggerDict if name.startswith("nptdms.")
    ]
    loggers = [logging.getLogger(name) for name in names]
    saved = [(lg.handlers[:], lg.propagate) for lg in loggers]
    handler = _Collect()
    for lg in loggers:
        lg.handlers = [handler]
        lg.propagate = False
    try:
        yield
    finally:
        for lg, (handlers, propagate) in zip(loggers, saved, strict=True):
            lg.handlers = handlers
            lg.propagate = propagate
        into.extend(m for m in handler.messages if m not in into)


def safe_channel_name(name: str, index: int) -> str:
    """A TDMS channel name as a rig channel name: '/' becomes '_' (``Dev1/ai0`` → ``Dev1_ai0``)."""
    safe = name.replace("/", "_")
    return safe if safe and safe not in (".", "..") else f"channel{index}"


class TdmsRecording(RecordingBase):
    """A TDMS file opened in streaming mode: samples are read only when a window is asked."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        channel_map: Mapping[str, str] | None = None,
        sample_rate_hz: float | None = None,
        *,
        salvage: bool = False,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingFormatError(f"{self.path}: no such file")
        self.notices: list[str] = []
        self._truncated = False
        # Our own stream, so it is closed on every failure (npTDMS leaves its own open then).
        self._stream = self.path.open("rb")
        try:
            if self._stream.read(4) != b"TDSm":
                raise RecordingFormatError(
                    f"{self.path} is not a readable TDMS file (no TDSm lead-in)"
                )
            size = self.path.stat().st_size
            segments = scan_segments(self._stream, size)
            if segments.cut and segments.whole == 0:
                raise TruncatedRecordingError(
                    f"{self.path}: truncated TDMS file ({size} bytes; {segments.cut}); it has "
                    f"no whole segment, so nothing can be read"
                )
            # npTDMS sees only the whole segments: it would read a cut one as empty or ragged.
            view = io.BufferedReader(FixedLengthView(self._stream, segments.intact_bytes), 1 << 16)
            try:
                with _nptdms_warnings(self.notices):
                    self._tdms = TdmsFile.open(view)
            except Exception as error:  # npTDMS raises ValueError, struct.error, EOFError, ...
                raise RecordingFormatError(
                    f"{self.path} is not a readable TDMS file: {error}"
                ) from None
            self._check_metadata(salvage)
            try:
                self._setup(channel_map, sample_rate_hz)
            except RecordingFormatError as error:
                if segments.cut:
                    raise TruncatedRecordingError(
                        f"{self.path}: truncated TDMS file ({size} bytes; {segments.cut}); "
                        f"its {segments.whole} whole segments do not make a recording: {error}"
                    ) from None
                raise
            if segments.cut:
                whole = f"{segments.whole} whole segment{'s' if segments.whole > 1 else ''}"
                read = (
                    f"the first {whole} ({segments.intact_bytes} of {size} bytes): {self._n} "
                    f"samples a channel ({self._n / self.sample_rate_hz:.3f} s)"
                )
                if not salvage:
                    raise TruncatedRecordingError(
                        f"{self.path}: truncated TDMS file ({segments.cut}); intact are {read}, "
                        f"which can be read with salvage (--salvage)"
                    )
                self._truncated = True
                self.notices.insert(0, f"truncated TDMS file ({segments.cut}); read only {read}")
        except BaseException:
            self.close()
            raise

    def _setup(self, channel_map: Mapping[str, str] | None, sample_rate_hz: float | None) -> None:
        by_path = {}
        by_name: dict[str, list[str]] = {}
        by_safe: dict[str, list[str]] = {}
        for group in self._tdms.groups():
            for channel in group.channels():
                key = f"{group.name}/{channel.name}"
                by_path[key] = channel
                by_name.setdefault(channel.name, []).append(key)
                by_safe.setdefault(safe_channel_name(channel.name, len(by_path)), []).append(key)

        def spec_of(key: str) -> str:
            """How --map names a channel: its name, or Group/Channel when the name repeats."""
            name = by_path[key].name
            return name if len(by_name[name]) == 1 else key

        if channel_map is None:
            duplicates = {n: keys for n, keys in by_safe.items() if len(keys) > 1}
            if duplicates:
                name, keys = next(iter(duplicates.items()))
                raise TdmsChannelError(
                    f"{self.path} has more than one channel that would be read as "
                    f"{sorted(duplicates)} (the same name in more than one group, or names alike "
                    f"once '/' is read as '_': "
                    f"{', '.join(k for ks in duplicates.values() for k in ks)}, as "
                    f"Group/Channel); say which to read with a channel map NAME=CHANNEL, e.g. "
                    f"--map {name}={keys[0]}"
                )
            channel_map = {n: keys[0] for n, keys in by_safe.items()}
        if not channel_map:
            raise TdmsChannelError(f"{self.path} has no channels")
        chosen = []
        missing, ambiguous = [], []
        for name, spec in channel_map.items():
            if spec in by_path:
                chosen.append((name, spec))
            elif len(by_name.get(spec, [])) == 1:
                chosen.append((name, by_name[spec][0]))
            elif spec in by_name:
                ambiguous.append(f"{spec} (in {by_name[spec]})")
            elif len(by_safe.get(spec, [])) == 1:
                chosen.append((name, by_safe[spec][0]))
            else:
                missing.append(f"{name}={spec}")
        if missing or ambiguous:
            parts = []
            if missing:
                parts.append(f"has no channel for {missing}")
            if ambiguous:
                parts.append(f"has ambiguous channel names {ambiguous}")
            example = spec_of(next(iter(by_path))) if by_path else "CHANNEL"
            raise TdmsChannelError(
                f"{self.path} {' and '.join(parts)}; its channels are {sorted(by_path)} "
                f"(map one as NAME=Channel or NAME=Group/Channel, e.g. --map lvdt_x={example})"
            )
        self._channels = [by_path[key] for _, key in chosen]
        try:
            self.channels = tuple(
                ChannelInfo(
                    name,
                    physical_channel=spec_of(key),
                    units=str(by_path[key].properties.get("unit_string", "V")),
                    range_v=math.nan,
                )
                for name, key in chosen
            )
        except ValueError as error:
            raise TdmsChannelError(f"{self.path}: in the channel map, {error}") from None
        lengths = {name: len(by_path[key]) for name, key in chosen}
        if len(set(lengths.values())) > 1:
            listed = ", ".join(
                f"{name}{'' if name == spec_of(key) else f' ({spec_of(key)})'} "
                f"{lengths[name]} samples"
                for name, key in chosen
            )
            raise TdmsChannelError(
                f"{self.path}: its channels differ in length: {listed}; hwm-rig reads channels "
                f"sampled together and does not cut them to the shortest (map only channels of "
                f"equal length)"
            )
        self.sample_rate_hz = self._rate(sample_rate_hz)
        self._n = min(lengths.values())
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
                    f"unknown; give its sample rate (--rate HZ)"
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

    @property
    def truncated(self) -> bool:
        """True when opened with salvage at the whole segments of a cut file."""
        return self._truncated

    def _check_metadata(self, salvage: bool) -> None:
        """Names or properties that are not UTF-8 text: the file's metadata is damaged (npTDMS
        would read it with the bad bytes replaced). Refused unless salvaged, then noted."""
        damaged = [m for m in self.notices if _DECODING_WARNING in m]
        if not damaged:
            return
        count = f"{len(damaged)} name{'s' if len(damaged) > 1 else ''} or propert"
        count += "ies" if len(damaged) > 1 else "y"
        if not salvage:
            raise DamagedRecordingError(
                f"{self.path}: its TDMS metadata is damaged ({count} not UTF-8 text); with "
                "salvage (--salvage) it is read with the damaged characters replaced"
            )
        self.notices[:] = [m for m in self.notices if _DECODING_WARNING not in m]
        self.notices.insert(
            0, f"TDMS metadata damaged ({count} not UTF-8 text): read with U+FFFD in their place"
        )

    def _read_into(self, start: int, stop: int, out: npt.NDArray[np.float64]) -> None:
        try:
            with _nptdms_warnings(self.notices):
                for row, channel in zip(out, self._channels, strict=True):
                    row[:] = channel[start:stop]
        except Exception as error:  # npTDMS raises ValueError, struct.error, EOFError, ...
            raise DamagedRecordingError(
                f"{self.path}: samples {start}–{stop - 1} cannot be read (the file is damaged: "
                f"{' '.join(str(error).split())[:_NOTICE_LENGTH] or type(error).__name__})"
            ) from None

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
    *,
    salvage: bool = False,
) -> TdmsRecording:
    """Open a TDMS file as a recording; every mapped channel must exist.

    A file whose last segment is cut off raises TruncatedRecordingError, saying how much its
    whole segments hold; with ``salvage`` those are read (``truncated`` is true, ``notices``
    says what was read).
    """
    return TdmsRecording(path, channel_map, sample_rate_hz, salvage=salvage)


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
