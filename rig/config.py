"""The rig file: TOML → one frozen ``RigConfig``, validated field by field.

Every error is a ``ConfigError`` whose message starts with the TOML key path
(``channels.lvdt_x.range_v``), gives the value found and says what is allowed, so a user can fix
the file without reading this code. Unknown keys are errors too: a misspelt key that is silently
ignored is a setting the operator believes in and the rig does not have.

The bundled ``rig/data/default_rig.toml`` describes the paper's rig (1R2L, θD = 33°) on the
simulated or a real USB-6251; ``hwm config show`` prints the resolved configuration in the same
format, so its output is itself a valid rig file.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal, cast

from daq import (
    USB_6251,
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DaqConfigurationError,
    DigitalOutput,
    DriveParameters,
    SpeedInput,
    VirtualRig,
    validate,
)
from rig.profiles import ProfileError, SpinProfile, from_table, washing_spin_up
from sim import DamperLaw, ParameterError, RigParameters, dampers_for

SensorKind = Literal["lvdt", "spring_cell", "damper_cell", "voltage"]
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
DEFAULT_CALIBRATION_DIR = "~/.local/share/hwm-rig/calibration"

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


# Reads per second when the rig file gives no block_size: 20 rather than the usual 10, so that a
# revolution's figure is out within 200 ms of its first sample and a trip within 100 ms of the
# sample that crossed (a block must be complete before it is processed).
READS_PER_SECOND = 20.0
# The longest block a rig file may ask for (samples per channel); also at most 1 s of samples.
MAX_BLOCK_SIZE = 10_000


class ConfigError(ValueError):
    """A rig file that cannot be used; the message names the key path, the value and the rule."""


def default_config_path() -> Path:
    return Path(str(resources.files("rig") / "data" / "default_rig.toml"))


# -- the configuration -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ChannelConfig:
    """One analog input and the transducer on it.

    ``scale`` is the datasheet sensitivity in ``units`` per volt and ``offset_v`` the nominal zero
    (volts read at zero load); the calibration in force may replace both (rig/calibration.py).
    ``axis`` (LVDT "x"/"y"), ``spring`` ("right"/"left") and ``damper`` (index into the model's
    dampers, right ones first) say which model quantity the channel is compared with.
    """

    name: str
    physical_channel: str
    sensor: SensorKind
    scale: float
    units: str
    terminal: Literal["differential", "rse", "nrse"] = "differential"
    range_v: float = 10.0
    offset_v: float = 0.0
    sensor_model: str = ""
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
    # Fraction of the measured-vs-model orbit phase difference removed per block: a slow loop,
    # so the model's unbalance is nudged rather than jerked into place.
    phase_gain: float = 0.3
    recorder_queue_blocks: int = 64
    display_queue_frames: int = 8


@dataclass(frozen=True, slots=True)
class DriveRamp:
    """How fast the motor drive follows its setpoint (rpm/s up, and braking down). The session
    uses it to know where the drum should be during a ramp (the prior of the LVDT speed
    estimate, the model's speed while the tub does not orbit); the simulated card's drive
    follows the same limits."""

    accel_rpm_per_s: float = 150.0
    brake_rpm_per_s: float = 300.0


@dataclass(frozen=True, slots=True)
class SimulatedRig:
    """The simulated card: its "true" physics (what the virtual rig really is) and its seed."""

    true_parameters: RigParameters
    seed: int = 0


@dataclass(frozen=True, slots=True)
class RigConfig:
    """The whole rig file, resolved."""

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
    drive: DriveRamp = field(default_factory=DriveRamp)
    alarms: tuple[AlarmConfig, ...] = ()
    calibration_directory: str = ""
    tare_seconds: float = 2.0
    source_path: str = ""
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
        $HWM_CALIBRATION_DIR, else ~/.local/share/hwm-rig/calibration."""
        chosen = self.calibration_directory or os.environ.get(CALIBRATION_DIR_ENV, "")
        return Path(chosen or DEFAULT_CALIBRATION_DIR).expanduser()

    @property
    def samples_per_block(self) -> int:
        """The block the card delivers and a replay repeats: ``block_size``, else 1/20 s."""
        if self.block_size is not None:
            return self.block_size
        return max(1, min(MAX_BLOCK_SIZE, round(self.sample_rate_hz / READS_PER_SECOND)))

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
        )
        try:
            validate(config, USB_6251)
        except DaqConfigurationError as error:
            raise ConfigError(str(error)) from None
        return config


# -- reading TOML with key paths ---------------------------------------------------------------


class _Table:
    """A TOML table that remembers its key path and which keys were read."""

    def __init__(self, data: Mapping[str, Any], path: str) -> None:
        self.data = data
        self.path = path
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str) -> Any:
        self.used.add(name)
        return self.data.get(name)

    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        positive: bool = False,
        minimum: float | None = None,
        maximum: float | None = None,
        required: bool = False,
    ) -> float:
        value = self.raw(name)
        if value is None:
            if required or default is None:
                raise ConfigError(f"{self.key(name)}: missing (a number is required)")
            return default
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise ConfigError(f"{self.key(name)} = {value!r}: must be a number")
        number = float(value)
        if not math.isfinite(number):
            raise ConfigError(f"{self.key(name)} = {value!r}: must be a finite number")
        if positive and number <= 0:
            raise ConfigError(f"{self.key(name)} = {value!r}: must be > 0")
        if minimum is not None and number < minimum:
            raise ConfigError(f"{self.key(name)} = {value!r}: must be >= {minimum:g}")
        if maximum is not None and number > maximum:
            raise ConfigError(f"{self.key(name)} = {value!r}: must be <= {maximum:g}")
        return number

    def optional_number(self, name: str) -> float | None:
        return self.number(name) if self.data.get(name) is not None else self.raw(name)

    def integer(self, name: str, default: int, *, minimum: int | None = None) -> int:
        value = self.raw(name)
        if value is None:
            return default
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(f"{self.key(name)} = {value!r}: must be a whole number")
        if minimum is not None and value < minimum:
            raise ConfigError(f"{self.key(name)} = {value!r}: must be >= {minimum}")
        return value

    def string(self, name: str, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
        value = self.raw(name)
        if value is None:
            if default is None:
                allowed = f" (one of {', '.join(repr(c) for c in choices)})" if choices else ""
                raise ConfigError(f"{self.key(name)}: missing (a string is required{allowed})")
            return default
        if not isinstance(value, str):
            raise ConfigError(f"{self.key(name)} = {value!r}: must be a string")
        if choices and value not in choices:
            allowed = ", ".join(repr(c) for c in choices)
            raise ConfigError(f"{self.key(name)} = {value!r}: must be one of {allowed}")
        return value

    def boolean(self, name: str, default: bool) -> bool:
        value = self.raw(name)
        if value is None:
            return default
        if not isinstance(value, bool):
            raise ConfigError(f"{self.key(name)} = {value!r}: must be true or false")
        return value

    def table(self, name: str, *, required: bool = False) -> _Table | None:
        value = self.raw(name)
        if value is None:
            if required:
                raise ConfigError(f"{self.key(name)}: missing table [{self.key(name)}]")
            return None
        if not isinstance(value, dict):
            raise ConfigError(f"{self.key(name)}: must be a table, got {value!r}")
        return _Table(value, self.key(name))

    def tables(self) -> Iterator[tuple[str, _Table]]:
        for name, value in self.data.items():
            self.used.add(name)
            if not isinstance(value, dict):
                raise ConfigError(f"{self.key(name)}: must be a table, got {value!r}")
            yield name, _Table(value, self.key(name))

    def finish(self, known: tuple[str, ...] = ()) -> None:
        """Refuse keys nobody read: they are misspellings or settings this version lacks."""
        extra = [k for k in self.data if k not in self.used]
        if extra:
            names = sorted(set(known) | self.used)
            raise ConfigError(
                f"{self.key(extra[0])}: unknown key (known keys here: {', '.join(names)})"
            )


# -- the sections ------------------------------------------------------------------------------


def _channel(name: str, t: _Table, owners: dict[str, str]) -> ChannelConfig:
    spec = USB_6251
    if not name or "/" in name or name in (".", ".."):
        raise ConfigError(f"{t.path}: channel name {name!r} must be non-empty without '/'")
    physical = t.string("physical_channel")
    if physical not in spec.ai_physical_channels:
        raise ConfigError(
            f"{t.key('physical_channel')} = {physical!r}: must be an analog input of the "
            f"{spec.product_type}, ai0–ai{len(spec.ai_physical_channels) - 1}"
        )
    if physical in owners:
        raise ConfigError(
            f"{t.key('physical_channel')} = {physical!r}: already used by channel "
            f"{owners[physical]!r}"
        )
    owners[physical] = name
    terminal = t.string("terminal", "differential", ("differential", "rse", "nrse"))
    range_v = t.number("range_v", 10.0)
    if range_v not in spec.ai_voltage_ranges_v:
        ranges = ", ".join(f"{r:g}" for r in spec.ai_voltage_ranges_v)
        raise ConfigError(
            f"{t.key('range_v')} = {range_v:g}: must be one of the {spec.product_type}'s input "
            f"ranges ±{{{ranges}}} V"
        )
    sensor = t.string("sensor", choices=SENSOR_KINDS)
    units_allowed = tuple(SENSOR_UNITS[sensor])
    units = t.string("units", units_allowed[0], units_allowed)
    scale = t.number("scale", required=True)
    if scale == 0:
        raise ConfigError(f"{t.key('scale')} = 0: must be non-zero ({units} per volt)")
    offset = t.number("offset_v", 0.0, minimum=-range_v, maximum=range_v)
    axis = spring = None
    damper = None
    if sensor == "lvdt":
        axis = cast(Literal["x", "y"], t.string("axis", choices=("x", "y")))
    elif sensor == "spring_cell":
        spring = cast(Literal["right", "left"], t.string("spring", choices=("right", "left")))
    elif sensor == "damper_cell":
        damper = t.integer("damper", -1, minimum=0)
        if damper < 0:
            raise ConfigError(
                f"{t.key('damper')}: missing (which damper of the model, 0 = first right one)"
            )
    channel = ChannelConfig(
        name=name,
        physical_channel=physical,
        sensor=cast(SensorKind, sensor),
        scale=scale,
        units=units,
        terminal=cast(Literal["differential", "rse", "nrse"], terminal),
        range_v=range_v,
        offset_v=offset,
        sensor_model=t.string("sensor_model", ""),
        serial=t.string("serial", ""),
        axis=axis,
        spring=spring,
        damper=damper,
    )
    t.finish(
        (
            "physical_channel",
            "terminal",
            "range_v",
            "sensor",
            "units",
            "scale",
            "offset_v",
            "sensor_model",
            "serial",
            "axis",
            "spring",
            "damper",
        )
    )
    return channel


_MODEL_NUMBERS = (
    "tub_mass_kg",
    "unbalance_mass_kg",
    "unbalance_radius_m",
    "spring_stiffness_n_m",
    "spring_angle_deg",
    "stick_velocity_m_s",
)


def _model(t: _Table | None, base: RigParameters) -> RigParameters:
    if t is None:
        return base
    changes: dict[str, Any] = {}
    for name in _MODEL_NUMBERS:
        if t.has(name):
            changes[name] = t.number(name)
    configuration = t.string("configuration", base.configuration)
    theta = t.number("theta_d_deg", base.theta_d_deg)
    try:
        changes["dampers"] = dampers_for(configuration, theta)
    except ParameterError as error:
        raise ConfigError(f"{t.key('configuration')} / {t.key('theta_d_deg')}: {error}") from None
    law_table = t.table("damper_law")
    if law_table is not None:
        law = base.damper_law
        try:
            law = DamperLaw(
                c0=law_table.number("c0", law.c0),
                c1=law_table.number("c1", law.c1),
                c2=law_table.number("c2", law.c2),
                fit_limit_m_s=law_table.optional_number("fit_limit_m_s"),
            )
        except ParameterError as error:
            raise ConfigError(f"{law_table.path}: {error}") from None
        law_table.finish(("c0", "c1", "c2", "fit_limit_m_s"))
        changes["damper_law"] = law
    try:
        params = dataclasses.replace(base, **changes)
    except ParameterError as error:
        raise ConfigError(f"{t.path}: {error}") from None
    t.finish((*_MODEL_NUMBERS, "configuration", "theta_d_deg", "damper_law"))
    return params


def _simulated(t: _Table | None, model: RigParameters) -> SimulatedRig:
    """True parameters = the model scaled by the factors, then any absolute overrides."""
    if t is None:
        t = _Table({}, "simulated")
    radius_factor = t.number("unbalance_radius_factor", 1.04, positive=True)
    damper_factor = t.number("damper_law_factor", 1.1, positive=True)
    seed = t.integer("seed", 0, minimum=0)
    try:
        base = dataclasses.replace(
            model,
            unbalance_radius_m=model.unbalance_radius_m * radius_factor,
            damper_law=model.damper_law.scaled(damper_factor),
        )
    except ParameterError as error:
        raise ConfigError(f"{t.path}: {error}") from None
    parameters = t.table("parameters")
    true_parameters = _model(parameters, base)
    t.finish(("unbalance_radius_factor", "damper_law_factor", "seed", "parameters"))
    return SimulatedRig(true_parameters, seed)


def _speed_input(t: _Table | None) -> SpeedInput | None:
    if t is None:
        return None
    kind = t.string("kind", choices=("tach", "monitor"))
    if kind == "tach":
        speed = SpeedInput(
            kind="tach",
            name=t.string("name", "speed"),
            counter=t.string("counter", "ctr0", USB_6251.counters),
            pulses_per_rev=t.number("pulses_per_rev", 1.0, positive=True),
            min_frequency_hz=t.number("min_frequency_hz", 1.0, positive=True),
            max_frequency_hz=t.number("max_frequency_hz", 2000.0, positive=True),
        )
    else:
        physical = t.string("physical_channel", "ai7", USB_6251.ai_physical_channels)
        range_v = t.number("range_v", 10.0)
        if range_v not in USB_6251.ai_voltage_ranges_v:
            raise ConfigError(
                f"{t.key('range_v')} = {range_v:g}: must be one of ±"
                f"{', ±'.join(f'{r:g}' for r in USB_6251.ai_voltage_ranges_v)} V"
            )
        speed = SpeedInput(
            kind="monitor",
            name=t.string("name", "speed"),
            physical_channel=physical,
            terminal=cast(
                Literal["differential", "rse", "nrse"],
                t.string("terminal", "differential", ("differential", "rse", "nrse")),
            ),
            range_v=range_v,
            volts_per_rpm=t.number("volts_per_rpm", 0.01, positive=True),
        )
    t.finish()
    return speed


def _alarm(index: int, t: _Table, channels: tuple[str, ...]) -> AlarmConfig:
    name = t.string("name", f"alarm{index}")
    quantity = t.string("quantity")
    if quantity not in channels and quantity not in DERIVED_QUANTITIES:
        raise ConfigError(
            f"{t.key('quantity')} = {quantity!r}: must be a channel ({', '.join(channels)}) or a "
            f"derived value ({', '.join(DERIVED_QUANTITIES)})"
        )
    warning = t.optional_number("warning")
    critical = t.optional_number("critical")
    if warning is None and critical is None:
        raise ConfigError(f"{t.path}: give a warning or a critical threshold (or both)")
    direction = t.string("direction", "above", ("above", "below"))
    if warning is not None and critical is not None:
        wrong = critical < warning if direction == "above" else critical > warning
        if wrong:
            relation = "above" if direction == "above" else "below"
            raise ConfigError(
                f"{t.key('critical')} = {critical:g}: must be {relation} the warning level "
                f"{warning:g} (direction = {direction!r})"
            )
    alarm = AlarmConfig(
        name=name,
        quantity=quantity,
        warning=warning,
        critical=critical,
        hysteresis=t.number("hysteresis", 0.0, minimum=0.0),
        direction=cast(Literal["above", "below"], direction),
        absolute=t.boolean("absolute", True),
    )
    t.finish()
    return alarm


def _session(t: _Table | None) -> SessionSettings:
    if t is None:
        return SessionSettings()
    d = SessionSettings()
    settings = SessionSettings(
        recording_mode=cast(
            Literal["all", "events"], t.string("recording_mode", d.recording_mode, RECORDING_MODES)
        ),
        pre_trigger_s=t.number("pre_trigger_s", d.pre_trigger_s, minimum=0.0, maximum=600.0),
        post_trigger_s=t.number("post_trigger_s", d.post_trigger_s, minimum=0.0, maximum=600.0),
        steady_window_s=t.number("steady_window_s", d.steady_window_s, positive=True),
        display_seconds=t.number(
            "display_seconds", d.display_seconds, positive=True, maximum=600.0
        ),
        record_model=t.boolean("record_model", d.record_model),
        min_orbit_mm=t.number("min_orbit_mm", d.min_orbit_mm, positive=True),
        speed_tolerance=t.number("speed_tolerance", d.speed_tolerance, positive=True, maximum=1.0),
        speed_ramp_tolerance=t.number(
            "speed_ramp_tolerance", d.speed_ramp_tolerance, positive=True, maximum=1.0
        ),
        speed_floor_rpm=t.number("speed_floor_rpm", d.speed_floor_rpm, minimum=0.0),
        residual_settle_s=t.number("residual_settle_s", d.residual_settle_s, minimum=0.0),
        phase_gain=t.number("phase_gain", d.phase_gain, minimum=0.0, maximum=1.0),
        recorder_queue_blocks=t.integer(
            "recorder_queue_blocks", d.recorder_queue_blocks, minimum=2
        ),
        display_queue_frames=t.integer("display_queue_frames", d.display_queue_frames, minimum=1),
    )
    t.finish()
    return settings


def parse_config(
    text: str,
    source: str = "<string>",
    base_dir: Path | None = None,
    *,
    sample_rate_hz: float | None = None,
) -> RigConfig:
    """Parse and validate a rig file's text; raises ConfigError.

    ``sample_rate_hz`` (e.g. ``--rate``) replaces the file's rate before the card's limits are
    checked, so a file whose own rate is over them can still be run at a rate that is not."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{source}: not valid TOML: {error}") from None
    root = _Table(data, "")
    device = root.table("device", required=True)
    assert device is not None
    rate = device.number("sample_rate_hz", required=True, positive=True)
    if sample_rate_hz is not None:
        if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ConfigError(f"sample rate {sample_rate_hz!r}: must be a positive number")
        rate = float(sample_rate_hz)
    block_size = device.integer("block_size", 0, minimum=1) if device.has("block_size") else None
    if block_size is not None:
        limit = min(MAX_BLOCK_SIZE, max(1, math.floor(rate)))
        if block_size > limit:
            raise ConfigError(
                f"device.block_size = {block_size}: must be <= {limit} samples (at most "
                f"{MAX_BLOCK_SIZE} samples and at most 1 s of samples at {rate:g} S/s: a block "
                "must be complete before it is processed, so its length bounds every latency)"
            )
    device.string("product", "USB-6251", ("USB-6251",))
    device.finish()

    channel_tables = root.table("channels", required=True)
    assert channel_tables is not None
    owners: dict[str, str] = {}
    channels = tuple(_channel(name, t, owners) for name, t in channel_tables.tables())
    if not channels:
        raise ConfigError("channels: at least one channel is needed")

    model = _model(root.table("model"), RigParameters())
    n_dampers = len(model.dampers)
    damper_owner: dict[int, str] = {}
    for c in channels:
        if c.damper is None:
            continue
        if c.damper >= n_dampers:
            raise ConfigError(
                f"channels.{c.name}.damper = {c.damper}: the model's {model.configuration} "
                f"configuration has dampers {_index_range(n_dampers)} (right ones first)"
            )
        if c.damper in damper_owner:
            raise ConfigError(
                f"channels.{c.name}.damper = {c.damper}: damper {c.damper} is already measured "
                f"by channel {damper_owner[c.damper]!r}; each damper of the model's "
                f"{model.configuration} configuration ({_index_range(n_dampers)}) has at most "
                "one cell"
            )
        damper_owner[c.damper] = c.name
    for axis in ("x", "y"):
        found = [c.name for c in channels if c.axis == axis]
        if len(found) > 1:
            raise ConfigError(f"channels.{found[1]}.axis = {axis!r}: LVDT {found[0]!r} has it")
    simulated = _simulated(root.table("simulated"), model)

    setpoint_t = root.table("speed_setpoint")
    setpoint = None
    if setpoint_t is not None:
        setpoint = AnalogOutput(
            physical_channel=setpoint_t.string(
                "physical_channel", "ao0", USB_6251.ao_physical_channels
            ),
            volts_per_rpm=setpoint_t.number("volts_per_rpm", 0.01, positive=True),
            max_volts=setpoint_t.number(
                "max_volts", 10.0, positive=True, maximum=USB_6251.ao_max_volts
            ),
        )
        setpoint_t.finish()
    enable_t = root.table("drive_enable")
    enable = None
    if enable_t is not None:
        enable = DigitalOutput(line=enable_t.string("line", "port0/line0", USB_6251.do_lines))
        enable_t.finish()
    speed_input = _speed_input(root.table("speed_input"))
    drive_t = root.table("drive")
    drive = DriveRamp()
    if drive_t is not None:
        drive = DriveRamp(
            accel_rpm_per_s=drive_t.number("accel_rpm_per_s", drive.accel_rpm_per_s, positive=True),
            brake_rpm_per_s=drive_t.number("brake_rpm_per_s", drive.brake_rpm_per_s, positive=True),
        )
        drive_t.finish()

    profile_t = root.table("profile")
    try:
        profile = (
            from_table(profile_t.data, "profile", base_dir)
            if profile_t is not None
            else washing_spin_up()
        )
    except ProfileError as error:
        raise ConfigError(str(error)) from None
    if setpoint is not None and profile.max_rpm * setpoint.volts_per_rpm > setpoint.max_volts:
        raise ConfigError(
            f"profile: its top speed {profile.max_rpm:g} rpm needs "
            f"{profile.max_rpm * setpoint.volts_per_rpm:g} V, over speed_setpoint.max_volts = "
            f"{setpoint.max_volts:g} V"
        )

    names = tuple(c.name for c in channels)
    alarms_raw = root.raw("alarms") or []
    if not isinstance(alarms_raw, list):
        raise ConfigError("alarms: must be an array of tables ([[alarms]])")
    alarms = []
    for i, entry in enumerate(alarms_raw):
        if not isinstance(entry, dict):
            raise ConfigError(f"alarms[{i}]: must be a table")
        alarms.append(_alarm(i, _Table(entry, f"alarms[{i}]"), names))
    seen: set[str] = set()
    for alarm in alarms:
        if alarm.name in seen:
            raise ConfigError(f"alarms: the name {alarm.name!r} is used twice")
        seen.add(alarm.name)

    session = _session(root.table("session"))
    calibration_t = root.table("calibration")
    directory, tare_s = "", 2.0
    if calibration_t is not None:
        directory = calibration_t.string("directory", "")
        tare_s = calibration_t.number("tare_seconds", 2.0, positive=True, maximum=600.0)
        calibration_t.finish()
    root.finish()

    config = RigConfig(
        sample_rate_hz=rate,
        channels=channels,
        model=model,
        simulated=simulated,
        profile=profile,
        session=session,
        block_size=block_size,
        speed_input=speed_input,
        speed_setpoint=setpoint,
        drive_enable=enable,
        drive=drive,
        alarms=tuple(alarms),
        calibration_directory=directory,
        tare_seconds=tare_s,
        source_path=source,
        text=text,
    )
    config.acquisition()  # the card's own limits: rate × channels, differential pairs, lines
    return config


def _index_range(n: int) -> str:
    return "0" if n == 1 else f"0–{n - 1}"


def simulated_rig(config: RigConfig) -> VirtualRig:
    """The simulated card's rig for ``config``: its true physics, and a drive that ramps as the
    rig file says the drive does."""
    drive = DriveParameters(
        accel_rpm_per_s=config.drive.accel_rpm_per_s,
        brake_rpm_per_s=config.drive.brake_rpm_per_s,
    )
    return VirtualRig(true_parameters=config.simulated.true_parameters, drive=drive)


def load_config(
    path: Path | str | None = None, *, sample_rate_hz: float | None = None
) -> RigConfig:
    """The rig file at ``path``, or the bundled default; raises ConfigError (also for a missing
    or unreadable file). ``sample_rate_hz`` replaces the file's rate (see ``parse_config``)."""
    file = Path(path) if path is not None else default_config_path()
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{file}: no such rig file") from None
    except OSError as error:
        raise ConfigError(f"{file}: cannot read it ({error.strerror or error})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{file}: not a text file (a rig file is UTF-8 TOML)") from None
    try:
        return parse_config(text, str(file), file.parent, sample_rate_hz=sample_rate_hz)
    except ConfigError as error:
        message = str(error)
        if message.startswith(str(file)):
            raise
        raise ConfigError(f"{file}: {message}") from None  # which file, for `--config FILE`


# -- back to TOML ------------------------------------------------------------------------------


def _model_table(params: RigParameters) -> dict[str, Any]:
    law = params.damper_law
    table: dict[str, Any] = {name: getattr(params, name) for name in _MODEL_NUMBERS}
    table["configuration"] = params.configuration
    table["theta_d_deg"] = params.theta_d_deg
    law_table: dict[str, Any] = {"c0": law.c0, "c1": law.c1, "c2": law.c2}
    if law.fit_limit_m_s is not None:
        law_table["fit_limit_m_s"] = law.fit_limit_m_s
    table["damper_law"] = law_table
    return table


def as_dict(config: RigConfig) -> dict[str, Any]:
    """The resolved configuration as plain TOML-able values (``hwm config show``)."""
    device: dict[str, Any] = {"product": "USB-6251", "sample_rate_hz": config.sample_rate_hz}
    device["block_size"] = config.samples_per_block  # resolved: a replay repeats it
    channels: dict[str, Any] = {}
    for c in config.channels:
        entry: dict[str, Any] = {
            "physical_channel": c.physical_channel,
            "terminal": c.terminal,
            "range_v": c.range_v,
            "sensor": c.sensor,
            "scale": c.scale,
            "units": c.units,
            "offset_v": c.offset_v,
            "sensor_model": c.sensor_model,
            "serial": c.serial,
        }
        for key in ("axis", "spring", "damper"):
            if getattr(c, key) is not None:
                entry[key] = getattr(c, key)
        channels[c.name] = entry
    out: dict[str, Any] = {"device": device, "channels": channels}
    if config.speed_setpoint is not None:
        out["speed_setpoint"] = dataclasses.asdict(config.speed_setpoint)
    if config.drive_enable is not None:
        out["drive_enable"] = dataclasses.asdict(config.drive_enable)
    out["drive"] = dataclasses.asdict(config.drive)
    if config.speed_input is not None:
        s = config.speed_input
        if s.kind == "tach":
            out["speed_input"] = {
                "kind": "tach",
                "name": s.name,
                "counter": s.counter,
                "pulses_per_rev": s.pulses_per_rev,
                "min_frequency_hz": s.min_frequency_hz,
                "max_frequency_hz": s.max_frequency_hz,
            }
        else:
            out["speed_input"] = {
                "kind": "monitor",
                "name": s.name,
                "physical_channel": s.physical_channel,
                "terminal": s.terminal,
                "range_v": s.range_v,
                "volts_per_rpm": s.volts_per_rpm,
            }
    out["model"] = _model_table(config.model)
    # The simulated rig's true parameters, absolute (factors 1): the tests and tools that edit
    # this dict (``simulated.parameters.*``) rely on the table being there.
    out["simulated"] = {
        "unbalance_radius_factor": 1.0,
        "damper_law_factor": 1.0,
        "seed": config.simulated.seed,
        "parameters": _model_table(config.simulated.true_parameters),
    }
    washing = washing_spin_up()
    if (config.profile.name, config.profile.times_s, config.profile.rpm) == (
        washing.name,
        washing.times_s,
        washing.rpm,
    ):
        out["profile"] = {"kind": "washing"}  # keeps its name
    else:
        out["profile"] = {
            "kind": "points",
            "times_s": list(config.profile.times_s),
            "rpm": list(config.profile.rpm),
        }
    out["session"] = dataclasses.asdict(config.session)
    calibration: dict[str, Any] = {"tare_seconds": config.tare_seconds}
    if config.calibration_directory:
        calibration["directory"] = config.calibration_directory
    out["calibration"] = calibration
    alarms = []
    for a in config.alarms:
        entry = {k: v for k, v in dataclasses.asdict(a).items() if v is not None}
        alarms.append(entry)
    if alarms:
        out["alarms"] = alarms
    return out


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def to_toml(data: Mapping[str, Any], prefix: str = "") -> str:
    """A small TOML writer for what ``as_dict`` produces: scalars, lists, tables, arrays of
    tables (tomllib reads TOML; the standard library has no writer)."""
    lines: list[str] = []
    scalars = {
        k: v
        for k, v in data.items()
        if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict))
    }
    if prefix and scalars:
        lines.append(f"[{prefix}]")
    for key, value in scalars.items():
        lines.append(f"{key} = {_toml_value(value)}")
    if scalars:
        lines.append("")
    for key, value in data.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            if not any(not isinstance(v, dict) for v in value.values()) and not value:
                lines.append(f"[{name}]")
                lines.append("")
            lines.append(to_toml(value, name))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for entry in value:
                lines.append(f"[[{name}]]")
                lines.extend(f"{k} = {_toml_value(v)}" for k, v in entry.items())
                lines.append("")
    return "\n".join(line for line in lines if line is not None).rstrip("\n") + "\n"
