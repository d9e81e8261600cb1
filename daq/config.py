"""What to acquire and what to drive: the card-independent configuration of a run.

The session builds one of these from the rig's TOML file; every card (the NI USB-6251 through
nidaqmx, the simulated card) takes the same object, and ``validate`` checks it against the card's
limits before anything starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from daq.errors import DaqConfigurationError
from daq.source import default_block_size

Terminal = Literal["differential", "rse", "nrse"]
SpeedKind = Literal["tach", "monitor"]


@dataclass(frozen=True, slots=True)
class AnalogInputChannel:
    """One voltage input: ``physical_channel`` is relative to the device ("ai0"), ``range_v`` the
    symmetric input range (±range_v), which must be one the card has."""

    name: str
    physical_channel: str
    terminal: Terminal = "differential"
    range_v: float = 10.0


@dataclass(frozen=True, slots=True)
class SpeedInput:
    """The drum-speed measurement, delivered as the last row of every block.

    ``kind="tach"``: a pulse train on a counter (``counter``, ``pulses_per_rev``), its edges
    counted on the AI sample clock; the row holds the measured pulse frequency in Hz (see
    daq/tach.py), 0 while no pulse arrives within ``1/min_frequency_hz``. ``max_frequency_hz`` is
    the fastest pulse rate expected, for the session's plausibility checks.
    ``input_terminal``: the PFI the tach is wired to ("PFI8"), None for the counter's default
    source; ``filter_min_pulse_s``: the counter's digital filter, pulses shorter than this are
    ignored (None: no filter).
    ``kind="monitor"``: the drive's analog speed monitor on an AI channel, the row holds volts;
    ``volts_per_rpm`` is the drive's monitor scale (kept here so calibration can use it).
    """

    kind: SpeedKind = "tach"
    name: str = "speed"
    counter: str = "ctr0"
    pulses_per_rev: float = 1.0
    min_frequency_hz: float = 1.0
    max_frequency_hz: float = 2000.0
    physical_channel: str = "ai7"
    terminal: Terminal = "differential"
    range_v: float = 10.0
    volts_per_rpm: float = 0.01
    input_terminal: str | None = None
    filter_min_pulse_s: float | None = None

    def analog_channel(self) -> AnalogInputChannel | None:
        """The AI channel a speed monitor occupies; None for a tach (it uses a counter)."""
        if self.kind != "monitor":
            return None
        return AnalogInputChannel(self.name, self.physical_channel, self.terminal, self.range_v)


@dataclass(frozen=True, slots=True)
class AnalogOutput:
    """The motor drive's speed setpoint: ``volts_per_rpm`` converts a requested speed to volts,
    never above ``max_volts`` (the drive's input span)."""

    physical_channel: str = "ao0"
    volts_per_rpm: float = 0.01
    max_volts: float = 10.0

    def volts_for(self, rpm: float) -> float:
        """The setpoint voltage for ``rpm``; DaqConfigurationError outside 0…``max_volts``, so
        a bad request never reaches the drive (both cards write through this)."""
        volts = rpm * self.volts_per_rpm
        if not (math.isfinite(volts) and 0.0 <= volts <= self.max_volts):
            raise DaqConfigurationError(
                f"speed_setpoint: {rpm:g} rpm is {volts:g} V, outside 0–{self.max_volts:g} V "
                f"({self.volts_per_rpm:g} V/rpm)"
            )
        return volts


@dataclass(frozen=True, slots=True)
class DigitalOutput:
    """The drive-enable line, ``line`` relative to the device ("port0/line0"); high = enabled.

    ``run_without_heartbeat``: the rig file's explicit statement that this drive runs without a
    heartbeat relay (a real card is refused otherwise: it keeps its outputs when the program
    dies, ``daq.validation.refuse_unguarded_drive``)."""

    line: str = "port0/line0"
    run_without_heartbeat: bool = False


@dataclass(frozen=True, slots=True)
class Heartbeat:
    """A DO line the session toggles once per block it has processed, for a missing-pulse relay
    in the drive's enable circuit: when the program dies, hangs or loses the card, the toggling
    stops and the relay opens the drive's safe-stop input within ``relay_timeout_s`` (the
    relay's own setting; the simulated rig models it). docs/hardware.md shows the wiring."""

    line: str = "port0/line1"
    relay_timeout_s: float = 0.5


@dataclass(frozen=True, slots=True)
class AcquisitionConfig:
    """A whole run: inputs, rate, block size, outputs and an optional finite length.

    ``block_size=None`` means ``default_block_size(sample_rate_hz)`` (1/20 s, ``daq.source``).
    ``samples_per_channel=None`` runs until stopped; a number ends the run on exactly that count.
    ``device`` names the card: "sim" for the simulated USB-6251, else the NI device ("Dev1").
    """

    channels: tuple[AnalogInputChannel, ...]
    sample_rate_hz: float
    device: str = "sim"
    block_size: int | None = None
    speed_input: SpeedInput | None = None
    speed_setpoint: AnalogOutput | None = None
    drive_enable: DigitalOutput | None = None
    samples_per_channel: int | None = None
    heartbeat: Heartbeat | None = None

    @property
    def samples_per_block(self) -> int:
        if self.block_size is not None:
            return self.block_size
        return default_block_size(self.sample_rate_hz)

    @property
    def analog_channels(self) -> tuple[AnalogInputChannel, ...]:
        """Every AI channel the card samples, the speed monitor (if any) last."""
        monitor = self.speed_input.analog_channel() if self.speed_input is not None else None
        return self.channels if monitor is None else (*self.channels, monitor)

    @property
    def channel_names(self) -> tuple[str, ...]:
        """The rows of every block: the AI channels in order, then the speed input."""
        names = tuple(channel.name for channel in self.channels)
        return names if self.speed_input is None else (*names, self.speed_input.name)

    @property
    def has_tach(self) -> bool:
        return self.speed_input is not None and self.speed_input.kind == "tach"
