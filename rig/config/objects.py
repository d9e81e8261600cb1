"""The resolved rig file as the program sees it: frozen dataclasses, every value checked.

The rig file's TOML is validated by the schema (``rig/config/schema/``) and resolved into these by
``rig/config/loader.py``; nothing else builds them from text.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import platformdirs

from daq import (
    USB_6251,
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DaqConfigurationError,
    DigitalOutput,
    DriveRamp,
    Heartbeat,
    SpeedInput,
    default_block_size,
    validate,
)
from rig.config.profiles import SpinProfile
from sim import RigParameters

SensorKind = Literal["lvdt", "spring_cell", "damper_cell", "voltage"]
Terminal = Literal["differential", "rse", "nrse"]
SENSOR_KINDS: tuple[str, ...] = ("lvdt", "spring_cell", "damper_cell", "voltage")
# The units each kind of sensor may be calibrated in, and the factor to SI (m, N, V).
SENSOR_UNITS: Mapping[str, Mapping[str, float]] = {
    "lvdt": {"mm": 1e-3, "m": 1.0},
    "spring_cell": {"N": 1.0},
    "damper_cell": {"N": 1.0},
    "voltage": {"V": 1.0},
}
RECORDING_MODES = ("all", "events")
CALIBRATION_DIR_ENV = "HWM_CALIBRATION_DIR"


def default_calibration_dir() -> Path:
    """The user's data folder for the calibration history, as the platform keeps it
    (``platformdirs``): Linux ``$XDG_DATA_HOME/hwm-rig/calibration`` (``~/.local/share`` when
    unset), Windows ``%LOCALAPPDATA%\\hwm-rig\\calibration``, macOS
    ``~/Library/Application Support/hwm-rig/calibration``."""
    return platformdirs.user_data_path("hwm-rig", appauthor=False) / "calibration"


# The quantities an alarm may watch besides a channel (a channel is watched in its calibrated
# unit: mm for an LVDT, N for a load cell). Derived values are computed by the session per block.
DERIVED_QUANTITIES: Mapping[str, str] = {
    "displacement_mm": "orbit radius |(x, y)| of the tub, mm",
    "speed_rpm": "drum speed in use, rpm",
    "speed_error_rpm": "|measured speed − setpoint|, rpm (needs a tach or speed monitor)",
    "damper_force_n": "largest |damper force| of all damper cells, N",
    "model_residual_mm": "RMS of measured − model displacement over a block, mm (steady spin)",
    "model_residual_pct": "RMS of measured − model orbit (each centred) over a block, % of the "
    "model orbit's RMS radius (steady spin)",
}

# The longest tare or measurement window: the card's samples are held in memory and the
# simulated card runs the rig's physics for all of them (a typo such as 1e6 must not run for
# minutes or hours).
MAX_TARE_SECONDS = 60.0
# The most memory the display ring or the pre-trigger buffer of a run may take, and the most
# blocks a second the session is asked to process (each block is processed whole).
MAX_BUFFER_BYTES = 1 << 30
MAX_READS_PER_SECOND = 100.0
# The longest block a rig file may ask for is daq's MAX_BLOCK_SIZE, and at most 1 s of samples;
# without block_size the block is daq's default (1/20 s: daq/source.py says why).


class ConfigError(ValueError):
    """A rig file that cannot be used; the message names the key path, the value and the rule."""


@dataclass(frozen=True, slots=True)
class ChannelConfig:
    """One analog input and the transducer on it.

    ``scale`` is the datasheet sensitivity in ``units`` per volt and ``offset_v`` the nominal zero
    (volts read at zero load); the calibration in force may replace both
    (rig/calibration/history.py).
    ``axis`` (LVDT "x"/"y"), ``spring`` ("right"/"left") and ``damper`` (index into the model's
    dampers, right ones first) say which model quantity the channel is compared with.
    """

    name: str
    physical_channel: str
    sensor: SensorKind
    scale: float
    units: str
    terminal: Terminal = "differential"
    range_v: float = 10.0
    offset_v: float = 0.0
    sensor_model: str = ""
    sensor_output_v: float | None = None
    """The sensor's (or its conditioner's) full-scale output, ±volts; None: not stated."""
    serial: str = ""
    axis: Literal["x", "y"] | None = None
    spring: Literal["right", "left"] | None = None
    damper: int | None = None

    @property
    def si_per_unit(self) -> float:
        return SENSOR_UNITS[self.sensor][self.units]

    def daq_channel(self) -> AnalogInputChannel:
        return AnalogInputChannel(self.name, self.physical_channel, self.terminal, self.range_v)


@dataclass(frozen=True, slots=True)
class AlarmConfig:
    """Warning and critical thresholds on ``quantity``; the level falls back only once the value
    is ``hysteresis`` below the threshold (above it for ``direction = "below"``)."""

    name: str
    quantity: str
    warning: float | None
    critical: float | None
    hysteresis: float = 0.0
    direction: Literal["above", "below"] = "above"
    absolute: bool = True


@dataclass(frozen=True, slots=True)
class SessionSettings:
    """How a run is processed and recorded (see rig/session.py)."""

    recording_mode: Literal["all", "events"] = "all"
    pre_trigger_s: float = 2.0
    post_trigger_s: float = 2.0
    steady_window_s: float = 2.0
    display_seconds: float = 10.0
    record_model: bool = True
    # The LVDT speed estimate is trusted once the orbit radius exceeds this (a stuck tub shows
    # only noise, whose angle turns at random).
    min_orbit_mm: float = 0.3
    # The LVDT speed estimate is rejected (the drive's ramp-limited setpoint is used) when it is
    # further than this fraction (speed_ramp_tolerance while the drive ramps), or than
    # speed_floor_rpm if that is larger, from that setpoint.
    speed_tolerance: float = 0.15
    speed_ramp_tolerance: float = 0.05
    speed_floor_rpm: float = 10.0
    # The model-residual alarm is armed only once the drive has held a constant speed this long:
    # during a ramp the tub's free vibration makes a residual the model does not try to follow.
    residual_settle_s: float = 2.0
    # Fraction of the measured-vs-model phase difference removed per revolution
    # (rig/session/phase_lock.py): a slow loop, so the model's unbalance is nudged rather than
    # jerked into place.
    phase_gain: float = 0.3
    recorder_queue_blocks: int = 64
    display_queue_frames: int = 8


@dataclass(frozen=True, slots=True)
class SimulatedRig:
    """The simulated card: its "true" physics (what the virtual rig really is) and its seed."""

    true_parameters: RigParameters
    seed: int = 0


@dataclass(frozen=True, slots=True)
class RigConfig:
    """The whole rig file, resolved. ``text`` is the file as written (a recording keeps it)."""

    sample_rate_hz: float
    channels: tuple[ChannelConfig, ...]
    model: RigParameters
    simulated: SimulatedRig
    profile: SpinProfile
    session: SessionSettings
    block_size: int | None = None
    speed_input: SpeedInput | None = None
    speed_setpoint: AnalogOutput | None = None
    drive_enable: DigitalOutput | None = None
    heartbeat: Heartbeat | None = None
    # How fast the motor drive follows its setpoint: the one ramp of the session's prior and of
    # the simulated drive (``daq.drive.DriveRamp``).
    drive: DriveRamp = field(default_factory=DriveRamp)
    alarms: tuple[AlarmConfig, ...] = ()
    calibration_directory: str = ""
    tare_seconds: float = 2.0
    text: str = field(default="", repr=False)

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    def channel(self, name: str) -> ChannelConfig:
        for c in self.channels:
            if c.name == name:
                return c
        raise KeyError(f"no channel {name!r}; channels are {', '.join(self.channel_names)}")

    @property
    def instrumented_dampers(self) -> tuple[int, ...]:
        """The model's dampers (indices, right ones first) that a damper cell measures."""
        return tuple(sorted(c.damper for c in self.channels if c.damper is not None))

    @property
    def uninstrumented_dampers(self) -> tuple[int, ...]:
        """The model's dampers no damper cell measures (the measured E_d lacks them)."""
        have = set(self.instrumented_dampers)
        return tuple(i for i in range(len(self.model.dampers)) if i not in have)

    def lvdt(self, axis: str) -> ChannelConfig | None:
        return next((c for c in self.channels if c.sensor == "lvdt" and c.axis == axis), None)

    def calibration_dir(self) -> Path:
        """Where the calibration history lives: the rig file's ``calibration.directory``, else
        $HWM_CALIBRATION_DIR, else the user's data folder (``default_calibration_dir()``)."""
        chosen = self.calibration_directory or os.environ.get(CALIBRATION_DIR_ENV, "")
        return Path(chosen).expanduser() if chosen else default_calibration_dir()

    @property
    def samples_per_block(self) -> int:
        """The block the card delivers and a replay repeats: ``block_size``, else daq's default
        (1/20 s)."""
        if self.block_size is not None:
            return self.block_size
        return default_block_size(self.sample_rate_hz)

    def with_rate(self, sample_rate_hz: float) -> RigConfig:
        return dataclasses.replace(self, sample_rate_hz=float(sample_rate_hz))

    def acquisition(
        self, device: str = "sim", samples_per_channel: int | None = None
    ) -> AcquisitionConfig:
        """What the card is asked for; checked against the USB-6251's limits (ConfigError)."""
        config = AcquisitionConfig(
            channels=tuple(c.daq_channel() for c in self.channels),
            sample_rate_hz=self.sample_rate_hz,
            device=device,
            block_size=self.samples_per_block,
            speed_input=self.speed_input,
            speed_setpoint=self.speed_setpoint,
            drive_enable=self.drive_enable,
            samples_per_channel=samples_per_channel,
            heartbeat=self.heartbeat,
        )
        try:
            validate(config, USB_6251)
        except DaqConfigurationError as error:
            raise ConfigError(str(error)) from None
        return config
