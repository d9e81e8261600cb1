"""Calibration: volts → engineering units, and the history of every calibration made.

A channel's calibration is ``value = (volts − offset_v) × scale`` in the channel's units (mm for
an LVDT, N for a load cell). Three ways to get one:

- datasheet: the rig file's ``scale`` and ``offset_v`` (the starting point of every channel);
- tare: the load cells at rest, averaged over a window, give the zero (``offset_v``); the scale
  is kept. A cell that carries a known load at rest (a spring cell carries its share of the tub's
  weight) can be tared to that load instead of to 0;
- two-point: two known loads and the volts read under each give scale and offset.

The history is one JSON object per line in ``history.jsonl`` under the calibration directory
(``RigConfig.calibration_dir()``), appended, never rewritten; each entry records the card it was
made on (``device``). The calibration in force for a card is the datasheet overlaid by each
channel's latest entry made on that card (an entry without a card counts for every card). The
session writes the calibration in force into every recording, next to the raw volts, so a wrong
one can be corrected afterwards.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from daq import BlockSource
from rig.config import RigConfig

FloatArray = npt.NDArray[np.float64]
HISTORY_FILE = "history.jsonl"
METHODS = ("datasheet", "tare", "two-point", "manual")


class CalibrationError(ValueError):
    """A calibration that cannot be made or read; the message says which channel and why."""


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")


@dataclass(frozen=True, slots=True)
class ChannelCalibration:
    """One channel's calibration in force: ``(volts − offset_v) × scale`` in ``units``."""

    channel: str
    scale: float
    offset_v: float
    units: str
    method: str = "datasheet"
    date: str = ""
    sensor_model: str = ""
    serial: str = ""
    note: str = ""
    # The card the calibration was made on ("sim", "Dev1"); "" = every card (a datasheet value,
    # or an entry of a history written before entries recorded their card).
    device: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale != 0):
            raise CalibrationError(
                f"channel {self.channel!r}: scale {self.scale!r} must be finite and non-zero"
            )
        if not math.isfinite(self.offset_v):
            raise CalibrationError(
                f"channel {self.channel!r}: offset_v {self.offset_v!r} must be finite"
            )
        if self.method not in METHODS:
            raise CalibrationError(
                f"channel {self.channel!r}: method {self.method!r} is not one of {METHODS}"
            )

    def to_units(self, volts: FloatArray | float) -> FloatArray | float:
        return (volts - self.offset_v) * self.scale

    def as_record(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_record(cls, record: Mapping[str, Any]) -> ChannelCalibration:
        known = {f.name for f in dataclasses.fields(cls)}
        try:
            return cls(**{k: v for k, v in record.items() if k in known})
        except TypeError as error:
            raise CalibrationError(f"calibration record {dict(record)!r}: {error}") from None


@dataclass(frozen=True, slots=True)
class Calibration:
    """The calibration of every channel of a run, in channel order."""

    channels: tuple[ChannelCalibration, ...]

    @classmethod
    def datasheet(cls, config: RigConfig) -> Calibration:
        return cls(
            tuple(
                ChannelCalibration(
                    channel=c.name,
                    scale=c.scale,
                    offset_v=c.offset_v,
                    units=c.units,
                    method="datasheet",
                    sensor_model=c.sensor_model,
                    serial=c.serial,
                )
                for c in config.channels
            )
        )

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.channel for c in self.channels)

    def get(self, name: str) -> ChannelCalibration:
        for c in self.channels:
            if c.channel == name:
                return c
        raise CalibrationError(f"no calibration for channel {name!r} (channels: {self.names})")

    def replaced(self, updates: Iterable[ChannelCalibration]) -> Calibration:
        by_name = {u.channel: u for u in updates}
        unknown = set(by_name) - set(self.names)
        if unknown:
            raise CalibrationError(
                f"no channel {sorted(unknown)[0]!r} in this rig (channels: {', '.join(self.names)})"
            )
        return Calibration(tuple(by_name.get(c.channel, c) for c in self.channels))

    def as_records(self) -> list[dict[str, Any]]:
        return [c.as_record() for c in self.channels]


def tare(
    calibration: Calibration,
    volts_by_channel: Mapping[str, FloatArray],
    *,
    rest_loads: Mapping[str, float] | None = None,
    note: str = "",
    device: str = "",
) -> list[ChannelCalibration]:
    """New zeros for the given channels from their readings at rest, averaged; the scale stays.

    ``rest_loads`` (units) is what a channel really carries at rest (default 0)."""
    loads = rest_loads or {}
    out: list[ChannelCalibration] = []
    for name, volts in volts_by_channel.items():
        current = calibration.get(name)
        values = np.asarray(volts, dtype=np.float64)
        if values.size == 0 or not np.all(np.isfinite(values)):
            raise CalibrationError(f"tare of {name!r}: no finite readings to average")
        mean = float(values.mean())
        offset = mean - float(loads.get(name, 0.0)) / current.scale
        out.append(
            dataclasses.replace(
                current,
                offset_v=offset,
                method="tare",
                date=_now(),
                device=device,
                note=note
                or f"mean of {values.size} samples at rest, sd {float(values.std()):.3g} V",
            )
        )
    return out


def two_point(
    calibration: Calibration,
    channel: str,
    points: Sequence[tuple[float, float]],
    note: str = "",
    device: str = "",
) -> ChannelCalibration:
    """Scale and offset from two (known load in units, volts read) points."""
    if len(points) != 2:
        raise CalibrationError(f"two-point calibration of {channel!r}: needs exactly 2 points")
    (load1, v1), (load2, v2) = points
    for value in (load1, v1, load2, v2):
        if not math.isfinite(value):
            raise CalibrationError(f"two-point calibration of {channel!r}: {value!r} is not finite")
    if load1 == load2:
        raise CalibrationError(
            f"two-point calibration of {channel!r}: the two loads are equal ({load1:g}); use two "
            "different known loads"
        )
    if abs(v2 - v1) < 1e-6:
        raise CalibrationError(
            f"two-point calibration of {channel!r}: the readings {v1:g} V and {v2:g} V do not "
            "differ: is the sensor connected?"
        )
    scale = (load2 - load1) / (v2 - v1)
    offset = v1 - load1 / scale
    current = calibration.get(channel)
    return dataclasses.replace(
        current,
        scale=scale,
        offset_v=offset,
        method="two-point",
        date=_now(),
        device=device,
        note=note
        or f"{load1:g} {current.units} at {v1:.6g} V, {load2:g} {current.units} at {v2:.6g} V",
    )


class CalibrationHistory:
    """Every calibration ever made for this rig, appended to ``directory/history.jsonl``."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.path = directory / HISTORY_FILE

    def append(self, entries: Iterable[ChannelCalibration]) -> None:
        lines = [json.dumps(e.as_record(), sort_keys=True) + "\n" for e in entries]
        if not lines:
            return
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            with self.path.open("a", encoding="utf-8") as f:
                f.writelines(lines)
                f.flush()
                os.fsync(f.fileno())
        except OSError as error:
            raise CalibrationError(
                f"cannot write the calibration history {self.path}: {error.strerror or error}"
            ) from None

    def entries(self) -> list[ChannelCalibration]:
        """All entries, oldest first; a missing file is an empty history."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return []
        except OSError as error:
            raise CalibrationError(
                f"cannot read the calibration history {self.path}: {error.strerror or error}"
            ) from None
        out = []
        for number, line in enumerate(text.splitlines(), start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                raise CalibrationError(f"{self.path}:{number}: not a JSON object") from None
            if not isinstance(record, dict):
                raise CalibrationError(f"{self.path}:{number}: not a JSON object")
            try:
                out.append(ChannelCalibration.from_record(record))
            except CalibrationError as error:
                raise CalibrationError(f"{self.path}:{number}: {error}") from None
        return out

    def in_force(self, config: RigConfig, device: str | None = None) -> Calibration:
        """The datasheet calibration overlaid by each channel's latest entry made on ``device``.

        ``device`` None takes the entries of every card. An entry without a card (a datasheet
        reset for every card, or a history written before entries recorded their card) counts
        for every device: a tare on the simulated card never becomes the real card's zero.
        An entry whose units differ from the rig file's channel (the sensor was re-declared) is
        not applied: a mm/V scale must never be read as N/V."""
        base = Calibration.datasheet(config)
        latest: dict[str, ChannelCalibration] = {}
        for entry in self.entries():
            if not applies_to(entry, device):
                continue
            if entry.channel in base.names and entry.units == base.get(entry.channel).units:
                latest[entry.channel] = entry
        return base.replaced(latest.values())


def applies_to(entry: ChannelCalibration, device: str | None) -> bool:
    """Whether a history entry counts for ``device`` (None: for any)."""
    return device is None or not entry.device or entry.device.lower() == device.lower()


def read_at_rest(
    source: BlockSource, channels: Sequence[str], samples: int, timeout_s: float = 2.0
) -> dict[str, FloatArray]:
    """Start ``source``, read ``samples`` per channel (volts, as the recording keeps them), stop.

    The caller keeps the drive disabled: a tare is taken with the drum at rest."""
    names = source.channel_names
    missing = [c for c in channels if c not in names]
    if missing:
        raise CalibrationError(f"no channel {missing[0]!r} on this card (it has {names})")
    rows = [names.index(c) for c in channels]
    pieces: list[FloatArray] = []
    have = 0
    source.start()
    try:
        while have < samples:
            block = source.read_block(timeout_s)
            if block is None:
                break
            pieces.append(block.volts[rows].astype(np.float32).astype(np.float64))
            have += block.n_samples
    finally:
        source.stop()
    if not pieces:
        raise CalibrationError("the card delivered no samples to average")
    data = np.concatenate(pieces, axis=1)[:, :samples]
    return {name: data[i] for i, name in enumerate(channels)}
