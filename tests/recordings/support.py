"""Shared builders for the recordings tests: channels, deterministic blocks, small recordings."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from daq.block import Block
from daq.clock import ManualClock
from recordings import CalibrationInfo, ChannelInfo, RecordingMetadata, RecordingWriter

RATE = 1000.0
NAMES = ("lvdt_x", "lvdt_y", "cell_spring_l")


def channels(names: Sequence[str] = NAMES) -> list[ChannelInfo]:
    return [
        ChannelInfo(
            name,
            physical_channel=f"Dev1/ai{i}",
            units="V",
            range_v=10.0,
            calibration=CalibrationInfo(
                scale=5.0 * (i + 1) * (-1 if i == 2 else 1),
                offset=0.01 * i,
                units="mm" if i < 2 else "N",
                date="2026-11-02",
                sensor_model="DCT 1000A" if i < 2 else "MT 1041-100",
                serial=f"SN{i:04d}",
            ),
        )
        for i, name in enumerate(names)
    ]


def metadata() -> RecordingMetadata:
    return RecordingMetadata(
        operator="A. Tester",
        notes="spin-up ramp, 4 dampers",
        source="simulated USB-6251",
        simulated=True,
        test_properties={"unbalance_mass_kg": 0.5, "damper_configuration": "4 friction dampers"},
        config_text='[card]\nrate_hz = 1000\nname = "Dev1"\n',
        software_version="0.1.0-test",
    )


def signal(first: int, n: int, n_channels: int = len(NAMES)) -> npt.NDArray[np.float64]:
    """Deterministic 16-bit-like readings: codes × LSB of a ±10 V range, distinct per channel."""
    idx = np.arange(first, first + n, dtype=np.int64)
    codes = ((idx[None, :] * 37 + np.arange(n_channels)[:, None] * 1009) % 65536) - 32768
    return (codes * (20.0 / 65536)).astype(np.float64)


def block(first: int, n: int, names: Sequence[str] = NAMES, rate: float = RATE) -> Block:
    return Block(first, rate, tuple(names), signal(first, n, len(names)))


def blocks(sizes: Iterable[int], start: int = 0, skip: dict[int, int] | None = None) -> list[Block]:
    """Consecutive blocks; ``skip`` maps a block number to samples lost before it."""
    out, at = [], start
    for k, size in enumerate(sizes):
        at += (skip or {}).get(k, 0)
        out.append(block(at, size))
        at += size
    return out


def write(path: Path, bl: Sequence[Block], **kwargs: object) -> RecordingWriter:
    """Write blocks to a new recording and close it; returns the (closed) writer."""
    kwargs.setdefault("clock", ManualClock())
    writer = RecordingWriter(path, channels(), RATE, metadata(), **kwargs)  # type: ignore[arg-type]
    with writer:
        for b in bl:
            writer.submit(b, timeout_s=10.0)
    assert writer.error is None, writer.error
    return writer


def expected(bl: Sequence[Block], n: int) -> npt.NDArray[np.float64]:
    """What the file must hold: the blocks' samples at their indices (as float32), NaN elsewhere."""
    out = np.full((len(NAMES), n), np.nan)
    for b in bl:
        out[:, b.first_index : b.end_index] = b.volts.astype(np.float32)
    return out


class SteppingClock:
    """A writer's clock that moves 1 s per reading: every loop of the writer is a flush (and a
    disk-space check), without sleeping."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        self.t += 1.0
        return self.t

    def sleep_until(self, deadline: float) -> None:
        self.t = max(self.t, deadline)
