"""Calibration: volts → engineering units, and the history of every calibration made.

A channel's calibration is ``value = (volts − offset_v) × scale`` in the channel's units (mm for
an LVDT, N for a load cell). Three ways to get one:

- datasheet: the rig file's ``scale`` and ``offset_v`` (the starting point of every channel);
- tare: the load cells at rest, averaged over a window, give the zero (``offset_v``); the scale
  is kept. A cell that carries a known load at rest (a spring cell carries its share of the tub's
  weight) can be tared to that load instead of to 0;
- two-point: two known loads and the volts read under each give scale and offset.

The history is one JSON object per line in ``history.jsonl`` under the calibration directory
(``RigConfig.calibration_dir()``); entries are only ever added (the file is replaced whole by a
copy with the new lines, so a crash or a full disk cannot tear it); each entry records the card
it was made on (``device``). The calibration in force for a card is the datasheet overlaid by each
channel's latest entry made on that card (an entry without a card counts for every card). The
session writes the calibration in force into every recording, next to the raw volts, so a wrong
one can be corrected afterwards.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import filelock
import numpy as np
import numpy.typing as npt

from daq import SIMULATED_DEVICE, BlockSource
from recordings import CalibrationInfo
from rig.config import RigConfig
from rig.config.textfiles import TextFileError, refuse_special_file
from rig.output_files import write_atomically

FloatArray = npt.NDArray[np.float64]
HISTORY_FILE = "history.jsonl"
# Where a last line cut short is moved when the next entry is written (kept, never dropped), and
# the lock file that serialises writers.
TORN_FILE = "history.torn.jsonl"
LOCK_FILE = ".history.lock"
# How long a writer waits for another to finish (a write takes milliseconds; a writer that holds
# the lock longer is stuck, and the operator is told rather than left waiting).
LOCK_TIMEOUT_S = 10.0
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

    def info(self) -> CalibrationInfo:
        """What a recording stores of it (``recordings`` cannot import this layer)."""
        return CalibrationInfo(
            scale=self.scale,
            offset=self.offset_v,
            units=self.units,
            date=self.date,
            sensor_model=self.sensor_model,
            serial=self.serial,
            method=self.method,
        )

    @classmethod
    def from_info(cls, channel: str, info: CalibrationInfo, note: str = "") -> ChannelCalibration:
        """A recording's stored calibration. Files written before the method was stored may
        hold it in the date ("datasheet" where no date was known); an unknown method reads as
        "manual"."""
        method, date = info.method, info.date
        if not method and date in METHODS:
            method, date = date, ""
        return cls(
            channel=channel,
            scale=info.scale,
            offset_v=info.offset,
            units=info.units,
            method=method if method in METHODS else "manual",
            date=date,
            sensor_model=info.sensor_model,
            serial=info.serial,
            note=note,
        )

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


def rest_loads(config: RigConfig, channels: Iterable[str]) -> dict[str, float]:
    """What each channel really carries with the rig at rest, in its units, from the model: a
    spring cell its spring's static tension (the pair carries the tub's weight:
    M·g / (2 cos θs), about 162 N on the paper's rig), everything else 0 (a damper carries no
    static load, an LVDT reads the rest position as its zero)."""
    preload = config.model.spring_preload_n
    return {
        name: preload if config.channel(name).sensor == "spring_cell" else 0.0 for name in channels
    }


def tare(
    calibration: Calibration,
    volts_by_channel: Mapping[str, FloatArray],
    *,
    rest_loads: Mapping[str, float] | None = None,
    note: str = "",
    device: str = "",
) -> list[ChannelCalibration]:
    """New zeros for the given channels from their readings at rest, averaged; the scale stays.

    ``rest_loads`` (units) is what a channel really carries at rest (default 0; see
    ``rest_loads()``): the zero is set so that the channel reads that load at rest."""
    loads = rest_loads or {}
    out: list[ChannelCalibration] = []
    for name, volts in volts_by_channel.items():
        current = calibration.get(name)
        values = np.asarray(volts, dtype=np.float64)
        if values.size == 0 or not np.all(np.isfinite(values)):
            raise CalibrationError(f"tare of {name!r}: no finite readings to average")
        mean = float(values.mean())
        load = float(loads.get(name, 0.0))
        if not math.isfinite(load):
            raise CalibrationError(f"tare of {name!r}: the load at rest {load!r} is not finite")
        offset = mean - load / current.scale
        reads = f", set to read {load:.6g} {current.units}" if load else ""
        out.append(
            dataclasses.replace(
                current,
                offset_v=offset,
                method="tare",
                date=_now(),
                device=device,
                note=note
                or (
                    f"mean of {values.size} samples at rest {mean:+.6g} V, sd "
                    f"{float(values.std()):.3g} V{reads}"
                ),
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
    """Every calibration ever made for this rig, in ``directory/history.jsonl``.

    Written so that a crash or a full disk cannot corrupt it: a new entry is added by writing the
    whole history beside it under a temporary name, syncing it, and renaming it over the old one
    (a write that fails leaves the old history as it was). Read so that a history cut short by
    someone else (an append interrupted by a crash, a copy cut short) still serves: a last line
    cut short is set aside with a notice and the entries before it are used; a bad line anywhere
    else is refused, naming the file and line. ``notify`` receives each notice (they are also
    kept in ``notices``)."""

    def __init__(self, directory: Path, notify: Callable[[str], None] | None = None) -> None:
        self.directory = directory
        self.path = directory / HISTORY_FILE
        self.torn_path = directory / TORN_FILE
        self.notices: list[str] = []
        self._notify = notify

    def _notice(self, message: str) -> None:
        self.notices.append(message)
        if self._notify is not None:
            self._notify(message)

    def append(self, entries: Iterable[ChannelCalibration]) -> None:
        lines = [json.dumps(e.as_record(), sort_keys=True) + "\n" for e in entries]
        if not lines:
            return
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            with _history_lock(self.directory):
                parsed = self._parse(self._read_bytes())
                if parsed.torn:
                    # Kept, not dropped: it may be the only trace of a calibration someone made.
                    _append_synced(self.torn_path, parsed.torn + b"\n")
                write_atomically(self.path, parsed.whole + "".join(lines).encode("utf-8"))
        except OSError as error:
            raise CalibrationError(
                f"cannot write the calibration history {self.path}: {error.strerror or error}; "
                "the history is unchanged"
            ) from None
        if parsed.torn:
            self._notice(
                f"{self.path}:{parsed.torn_line}: the last line was cut short (a write "
                f"interrupted by a crash or a full disk); moved to {self.torn_path}"
            )

    def entries(self) -> list[ChannelCalibration]:
        """All entries, oldest first; a missing file is an empty history."""
        parsed = self._parse(self._read_bytes())
        if parsed.torn:
            self._notice(
                f"{self.path}:{parsed.torn_line}: the last line is cut short (a write "
                f"interrupted by a crash or a full disk): set aside, using the "
                f"{len(parsed.entries)} entries before it; the next calibration written moves it "
                f"to {self.torn_path}"
            )
        return parsed.entries

    def _read_bytes(self) -> bytes:
        try:
            refuse_special_file(self.path, "calibration history")
        except TextFileError as error:
            raise CalibrationError(str(error)) from None
        try:
            return self.path.read_bytes()
        except FileNotFoundError:
            return b""
        except OSError as error:
            raise CalibrationError(
                f"cannot read the calibration history {self.path}: {error.strerror or error}"
            ) from None

    def _parse(self, data: bytes) -> _ParsedHistory:
        lines = data.split(b"\n")
        # The text after the last newline: "" for a history whose last line is whole.
        tail = lines.pop()
        entries: list[ChannelCalibration] = []
        fix = (
            "correct or delete that line (one JSON calibration entry per line; "
            "`hwm calibrate history` lists the entries)"
        )
        for number, raw in enumerate(lines, start=1):
            entry = self._entry(raw, number, fix)
            if entry is not None:
                entries.append(entry)
        whole = data[: len(data) - len(tail)]
        if tail.strip(b" \t\r\0"):
            number = len(lines) + 1
            try:
                entry = self._entry(tail, number, fix)
            except CalibrationError:
                # A line with no newline that is not a whole entry: the end of a write cut short
                # (any proper prefix of a JSON object is not one).
                return _ParsedHistory(entries, whole, tail, number)
            if entry is not None:
                entries.append(entry)
                whole = data + b"\n"
        return _ParsedHistory(entries, whole, b"", 0)

    def _entry(self, raw: bytes, number: int, fix: str) -> ChannelCalibration | None:
        where = f"{self.path}:{number}"
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise CalibrationError(f"{where}: not UTF-8 text; {fix}") from None
        if not line.strip():
            return None
        try:
            record = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            raise CalibrationError(f"{where}: not a JSON object; {fix}") from None
        if not isinstance(record, dict):
            raise CalibrationError(f"{where}: not a JSON object; {fix}")
        try:
            return ChannelCalibration.from_record(record)
        except CalibrationError as error:
            raise CalibrationError(f"{where}: {error}; {fix}") from None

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


@dataclass(frozen=True, slots=True)
class _ParsedHistory:
    entries: list[ChannelCalibration]
    whole: bytes  # the history's whole lines, each ending in a newline
    torn: bytes  # a last line cut short ("" when there is none)
    torn_line: int


@contextmanager
def _history_lock(directory: Path) -> Iterator[None]:
    """Serialise writers (the CLI and the window may calibrate at once): read, add, replace.
    A lock the operating system holds (``filelock``: ``flock`` on POSIX, a byte-range lock on
    Windows), so it is released when its holder dies, however it dies; a writer waits at most
    ``LOCK_TIMEOUT_S`` for another."""
    timeout_s = LOCK_TIMEOUT_S
    lock = filelock.FileLock(directory / LOCK_FILE, timeout=timeout_s)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise CalibrationError(
            f"the calibration history {directory / HISTORY_FILE} is being written by another "
            f"program (it held {directory / LOCK_FILE} for {timeout_s:g} s); try again once it "
            "has finished"
        ) from None
    try:
        yield
    finally:
        lock.release()


def _append_synced(path: Path, data: bytes) -> None:
    with open(path, "ab") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())


def applies_to(entry: ChannelCalibration, device: str | None) -> bool:
    """Whether a history entry counts for ``device`` (None: for any)."""
    return device is None or not entry.device or entry.device.lower() == device.lower()


def refuse_generated_zeros(source: BlockSource, device: str) -> None:
    """A tare is recorded for its card by name: taken on a device NI MAX simulates (generated
    waveforms, not the sensors) it would become the zeros of the real card of that name. The
    simulated card's tares are its own ("sim"). Stops ``source`` when it refuses."""
    if source.simulated and device != SIMULATED_DEVICE:
        source.stop()
        raise CalibrationError(
            f"{device} is simulated by NI MAX: its inputs are generated waveforms, not the "
            f"sensors, and a tare would become the zeros of the real {device}; tare on the "
            "rig's card"
        )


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
