"""What a fit knows of a recording: its samples, its measured speed, and the nominal model.

``FitRecording`` is the fit's only input. It holds the calibrated displacements and load-cell
forces (SI units), the measured drum speed at the same times, which model quantity each channel
is (LVDT x or y, spring right or left, damper j), and the nominal model of the rig file's
``[model]`` table: nothing else. A simulated recording's stored rig file also holds the simulated
card's true parameters (its ``[simulated]`` table); ``load_recording`` drops that table from the
text before the rig file is even parsed, and ``FitRecording`` has no field that could carry it,
so a fit works from what a real rig's recording holds and nothing more.

The samples are averaged in groups to about ``DEFAULT_FIT_RATE_HZ`` (the first harmonic at the
drum speed loses less than 1e-4 of its amplitude to that average at 1 000 rpm) so that each model
evaluation integrates and compares a few thousand points a second, not the card's 10 000.

The measured speed is the recording's own ``speed_rpm`` trace (what the live run used: a tach, the
drive's speed monitor, or the LVDT orbit, see docs/session.md); a recording without one (a TDMS
file, a run that did not record the model) has its speed estimated from the LVDT orbit here.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from recordings import Recording, RecordingBase, RecordingFormatError, open_recording
from rig.analysis.speed.orbit import OrbitSpeed
from rig.config import (
    SENSOR_UNITS,
    ChannelConfig,
    ConfigError,
    default_config_path,
    parse_config,
    to_toml,
)
from rig.config.textfiles import TextFileError, parse_toml, read_text
from sim import RigParameters, rpm_to_rad_s

FloatArray = npt.NDArray[np.float64]
ChannelRole = Literal["x", "y", "spring", "damper"]
DEFAULT_FIT_RATE_HZ = 2000.0
SPEED_TRACE = "speed_rpm"


class FitInputError(ValueError):
    """A file or rig file a fit cannot use; the message names the file and what is wrong."""


@dataclass(frozen=True, slots=True, eq=False)
class FitChannel:
    """One measured quantity: LVDT ``x``/``y`` (m), ``spring`` cell ``index`` 0 right / 1 left
    (N), ``damper`` cell on the model's damper ``index`` (N, right ones first). NaN where the
    recording lost samples."""

    name: str
    role: ChannelRole
    index: int
    values: FloatArray


@dataclass(frozen=True, slots=True, eq=False)
class FitRecording:
    """The samples of one recording and the nominal model they are compared with."""

    name: str
    times_s: FloatArray
    speed_rad_s: FloatArray
    channels: tuple[FitChannel, ...]
    nominal: RigParameters
    speed_source: Literal["recorded", "orbit"]

    @property
    def sample_rate_hz(self) -> float:
        return float(1.0 / np.median(np.diff(self.times_s))) if self.times_s.size > 1 else 0.0

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0]) if self.times_s.size else 0.0

    def channel(self, role: ChannelRole, index: int = 0) -> FitChannel | None:
        return next((c for c in self.channels if c.role == role and c.index == index), None)


def nominal_rig_text(text: str) -> str:
    """The rig file's text without its ``[simulated]`` table: all a fit may know of a rig file."""
    try:
        data = parse_toml(text, "the rig file")
    except TextFileError as error:
        raise ConfigError(str(error)) from None
    data.pop("simulated", None)
    try:
        return to_toml(data)
    except TypeError as error:
        raise ConfigError(f"a value the rig file format does not have ({error})") from None


@dataclass(frozen=True, slots=True)
class _NominalRig:
    model: RigParameters
    channels: tuple[ChannelConfig, ...]


def _nominal_rig(text: str, source: str, base_dir: Path | None) -> _NominalRig:
    try:
        config = parse_config(nominal_rig_text(text), source, base_dir)
    except ConfigError as error:
        message = str(error)
        where = message if message.startswith(source) else f"{source}: {message}"
        raise FitInputError(where) from None
    return _NominalRig(config.model, config.channels)


def _role(channel: ChannelConfig) -> tuple[ChannelRole, int] | None:
    if channel.sensor == "lvdt" and channel.axis is not None:
        return channel.axis, 0
    if channel.sensor == "spring_cell" and channel.spring is not None:
        return "spring", 0 if channel.spring == "right" else 1
    if channel.sensor == "damper_cell" and channel.damper is not None:
        return "damper", channel.damper
    return None


def _average(values: FloatArray, group: int) -> FloatArray:
    """Means of consecutive groups of ``group`` samples along the last axis (a partial group at
    the end is dropped); NaN in a group makes its mean NaN."""
    n = values.shape[-1] // group
    shaped = values[..., : n * group].reshape(*values.shape[:-1], n, group)
    return np.asarray(shaped.mean(axis=-1), dtype=np.float64)


def _orbit_speed(x_m: FloatArray, y_m: FloatArray, rate_hz: float) -> FloatArray:
    """ω per sample from the LVDT orbit (0 where the tub does not orbit), block by block."""
    estimator = OrbitSpeed(rate_hz)
    block = max(1, round(rate_hz / 20.0))
    out = np.zeros(x_m.size)
    for start in range(0, x_m.size, block):
        stop = min(x_m.size, start + block)
        times = np.arange(start, stop, dtype=np.float64) / rate_hz
        xs = np.nan_to_num(x_m[start:stop])
        ys = np.nan_to_num(y_m[start:stop])
        estimate = estimator.update(times, xs, ys, np.zeros(stop - start))
        out[start:stop] = estimate.omega_rad_s
    return out


def load_recording(
    path: str | os.PathLike[str],
    *,
    config_path: str | os.PathLike[str] | None = None,
    channel_map: Mapping[str, str] | None = None,
    fit_rate_hz: float = DEFAULT_FIT_RATE_HZ,
) -> FitRecording:
    """Read a recording (HDF5 or TDMS) for a fit. Raises FitInputError.

    The nominal model and the channels' meaning come from ``config_path`` if given, else from the
    rig file an HDF5 recording stores, else from the bundled rig file; in each case without its
    ``[simulated]`` table. An HDF5 recording's stored calibration is used; a TDMS file's volts
    are calibrated with the rig file's datasheet values, its channels found by the rig file's
    names or by ``channel_map`` (rig channel → TDMS channel)."""
    file = Path(path)
    if not file.exists():
        raise FitInputError(f"{file}: no such file")
    try:
        recording = open_recording(file, channel_map or None)
    except (RecordingFormatError, ValueError, OSError) as error:
        raise FitInputError(str(error)) from None
    try:
        return _load(recording, file, config_path, fit_rate_hz)
    finally:
        recording.close()


def _rig_text(
    recording: RecordingBase, config_path: str | os.PathLike[str] | None
) -> tuple[str, str, Path | None]:
    if config_path is not None:
        source = Path(config_path)
    elif isinstance(recording, Recording) and recording.metadata.config_text:
        return recording.metadata.config_text, f"{recording.description} (its rig file)", None
    else:
        source = default_config_path()
    try:
        return read_text(source, "rig file"), str(source), source.parent
    except TextFileError as error:
        raise FitInputError(str(error)) from None


def _load(
    recording: RecordingBase,
    file: Path,
    config_path: str | os.PathLike[str] | None,
    fit_rate_hz: float,
) -> FitRecording:
    text, source, base_dir = _rig_text(recording, config_path)
    rig = _nominal_rig(text, source, base_dir)
    rate = recording.sample_rate_hz
    if recording.n_samples < 2 or not math.isfinite(rate) or rate <= 0:
        raise FitInputError(f"{file}: holds no samples to fit")
    stores_calibration = isinstance(recording, Recording)
    index = {name: i for i, name in enumerate(recording.channel_names)}
    volts = recording.read_indices(0, recording.n_samples)
    engineering = recording.to_engineering(volts) if stores_calibration else None
    rows: list[tuple[ChannelConfig, ChannelRole, int, FloatArray]] = []
    for channel in rig.channels:
        role = _role(channel)
        if role is None or channel.name not in index:
            continue
        i = index[channel.name]
        if engineering is not None:
            units = recording.channels[i].calibration.units
            factor = SENSOR_UNITS[channel.sensor].get(units)
            if factor is None:
                allowed = ", ".join(SENSOR_UNITS[channel.sensor])
                raise FitInputError(
                    f"{file}: channel {channel.name!r} is calibrated in {units!r}; a "
                    f"{channel.sensor} must be in {allowed}"
                )
            values = engineering[i] * factor
        else:
            values = (volts[i] - channel.offset_v) * channel.scale * channel.si_per_unit
        rows.append((channel, role[0], role[1], values))
    roles = {(r, j) for _, r, j, _ in rows}
    if ("x", 0) not in roles or ("y", 0) not in roles:
        have = ", ".join(recording.channel_names)
        raise FitInputError(
            f"{file}: a fit needs both LVDTs (x and y) of the rig file {source}; the recording "
            f"has {have} (a TDMS file's channels are named with --map NAME=CHANNEL)"
        )
    speed, speed_source = _speed(recording, rows, rate)
    group = max(1, math.floor(rate / fit_rate_hz)) if fit_rate_hz > 0 else 1
    n = recording.n_samples // group
    if n < 2:
        raise FitInputError(f"{file}: too few samples ({recording.n_samples}) to fit")
    times = (np.arange(n, dtype=np.float64) * group + (group - 1) / 2.0) / rate
    channels = tuple(
        FitChannel(channel.name, role, j, _average(values, group))
        for channel, role, j, values in rows
    )
    return FitRecording(
        name=str(file),
        times_s=times,
        speed_rad_s=_average(speed, group),
        channels=channels,
        nominal=rig.model,
        speed_source=speed_source,
    )


def _speed(
    recording: RecordingBase,
    rows: list[tuple[ChannelConfig, ChannelRole, int, FloatArray]],
    rate: float,
) -> tuple[FloatArray, Literal["recorded", "orbit"]]:
    recorded = recording.read_sim(0.0, None) if isinstance(recording, Recording) else {}
    if SPEED_TRACE in recorded:
        rpm = recorded[SPEED_TRACE][: recording.n_samples]
        if rpm.size == recording.n_samples and np.isfinite(rpm).mean() > 0.99:
            finite = np.isfinite(rpm)
            filled = np.interp(np.arange(rpm.size), np.flatnonzero(finite), rpm[finite])
            return rpm_to_rad_s(np.maximum(filled, 0.0)), "recorded"
    by_role: Mapping[str, Any] = {r: v for _, r, _, v in rows if r in ("x", "y")}
    return _orbit_speed(by_role["x"], by_role["y"], rate), "orbit"
