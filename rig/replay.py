"""Replaying a recording through the same session pipeline as a live run.

An HDF5 recording made by ``hwm acquire`` holds the resolved rig file it ran with, the calibration
in force on every channel, the raw volts and the commanded speed (``setpoint_rpm``, the speed the
model falls back on while the tub does not orbit). Replayed with those, in blocks of the size the
run used, the session repeats the live run's arithmetic exactly, so its figures are the live
run's figures. A TDMS file (or a recording without a usable rig file) is replayed with the rig
file given, or the bundled default: its channels must carry that file's channel names (map them
with a channel map) and their volts are calibrated with that file's datasheet values.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from daq import Clock
from recordings import (
    Recording,
    RecordingBase,
    RecordingFormatError,
    ReplaySource,
    open_recording,
)
from rig.calibration import Calibration, ChannelCalibration
from rig.config import ConfigError, RigConfig, load_config, parse_config
from rig.session import SETPOINT_TRACE, Session

FloatArray = npt.NDArray[np.float64]


class ReplayError(ValueError):
    """The file cannot be replayed; the message says which file and why."""


@dataclass(frozen=True, slots=True)
class ReplayPlan:
    session: Session
    recording: RecordingBase
    config_from_recording: bool
    calibration_from_recording: bool


def _recording_calibration(recording: RecordingBase, config: RigConfig) -> Calibration | None:
    """The calibration stored with the recording, when it matches the rig file's channels."""
    by_name = {c.name: c for c in recording.channels}
    entries = []
    for channel in config.channels:
        info = by_name.get(channel.name)
        if info is None or info.calibration.units != channel.units:
            return None
        cal = info.calibration
        entries.append(
            ChannelCalibration(
                channel=channel.name,
                scale=cal.scale,
                offset_v=cal.offset,
                units=cal.units,
                method="manual",
                date=cal.date,
                sensor_model=cal.sensor_model,
                serial=cal.serial,
                note="from the recording",
            )
        )
    return Calibration(tuple(entries))


def open_replay(
    path: str | os.PathLike[str],
    *,
    config_path: str | os.PathLike[str] | None = None,
    channel_map: Mapping[str, str] | None = None,
    speed: float | None = None,
    clock: Clock | None = None,
) -> ReplayPlan:
    """A Session over the recording at ``path``, not started. Raises ReplayError, ConfigError."""
    file = Path(path)
    if not file.exists():
        raise ReplayError(f"{file}: no such file")
    try:
        recording = open_recording(file, channel_map)
    except (RecordingFormatError, ValueError) as error:
        raise ReplayError(str(error)) from None
    try:
        return _plan(recording, config_path, speed, clock)
    except BaseException:
        recording.close()
        raise


def _plan(
    recording: RecordingBase,
    config_path: str | os.PathLike[str] | None,
    speed: float | None,
    clock: Clock | None,
) -> ReplayPlan:
    config: RigConfig | None = None
    from_recording = False
    if config_path is None and recording.metadata.config_text:
        try:
            config = parse_config(recording.metadata.config_text, f"{recording.description}")
            from_recording = True
        except ConfigError:
            config = None  # e.g. a TDMS file's properties: not a rig file
    if config is None:
        config = load_config(Path(config_path) if config_path is not None else None)
    rate = recording.sample_rate_hz
    if not math.isclose(rate, config.sample_rate_hz):
        config = config.with_rate(rate)
    missing = [c.name for c in config.channels if c.name not in recording.channel_names]
    if missing:
        raise ReplayError(
            f"{recording.description} has no channel {missing[0]!r} of the rig file (it has "
            f"{', '.join(recording.channel_names)}); give a channel map NAME=TDMS_CHANNEL"
        )
    calibration = _recording_calibration(recording, config) if from_recording else None
    source = ReplaySource(recording, speed=speed, clock=clock, block_size=config.samples_per_block)
    setpoint = None
    if isinstance(recording, Recording) and SETPOINT_TRACE in recording.sim_trace_names:
        setpoint = _SetpointTrace(recording)
    session = Session(
        config,
        source,
        None,
        calibration=calibration,
        samples_expected=recording.n_samples,
        setpoint_trace=setpoint,
    )
    return ReplayPlan(session, recording, from_recording, calibration is not None)


class _SetpointTrace:
    """The commanded speed recorded with the run, read block by block (rpm)."""

    def __init__(self, recording: Recording) -> None:
        self._recording = recording
        self._rate = recording.sample_rate_hz

    def __call__(self, first_index: int, n: int) -> FloatArray:
        start, end = first_index / self._rate, (first_index + n) / self._rate
        values = self._recording.read_sim(start, end)[SETPOINT_TRACE]
        out = np.zeros(n)
        have = min(n, values.size)
        out[:have] = values[:have]
        # float32 storage: the value the live run used was rounded the same way (rig/session.py).
        return np.nan_to_num(out, nan=0.0)
