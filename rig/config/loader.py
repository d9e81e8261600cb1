"""Reading a rig file: TOML → the schema (``RigFile``) → one frozen ``RigConfig``.

The schema checks each key on its own (type, bounds, choices, unknown keys); this module adds the
rules that join several keys (a damper index the model has, a block that fits the rate, one LVDT
per axis, a profile the setpoint span can ask for) and the card's own limits, so that a file
``hwm config check`` accepts is one ``hwm acquire`` runs. A model parameter file
(``hwm sim --params FILE``) is read by the same ``[model]`` schema.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from daq import (
    MAX_BLOCK_SIZE,
    AnalogOutput,
    DigitalOutput,
    DriveParameters,
    DriveRamp,
    Heartbeat,
    SpeedInput,
    VirtualRig,
)
from rig.config.file_schema import describe, join_key, key_value, value_text
from rig.config.objects import (
    DERIVED_QUANTITIES,
    MAX_BUFFER_BYTES,
    MAX_READS_PER_SECOND,
    AlarmConfig,
    ChannelConfig,
    ConfigError,
    RigConfig,
    SimulatedRig,
)
from rig.config.profiles import ProfileError, from_section
from rig.config.schema import (
    AlarmSection,
    ChannelSection,
    DamperCellChannel,
    LvdtChannel,
    ModelSection,
    MonitorInput,
    RigFile,
    SimulatedSection,
    SpeedInputSection,
    SpringCellChannel,
)
from rig.config.textfiles import TextFileError, parse_toml, read_text
from sim import DamperLaw, ParameterError, RigParameters, dampers_for


def default_config_path() -> Path:
    return Path(str(resources.files("rig") / "data" / "default_rig.toml"))


def validated(model: type[BaseModel], data: Any, prefix: str = "") -> Any:
    """``data`` validated by ``model``; the first problem as a ConfigError."""
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise ConfigError(describe(error, model, prefix)) from None
    except RecursionError:
        raise ConfigError(f"{prefix or 'the file'}: nested too deeply") from None


def parse_config(
    text: str,
    source: str = "<string>",
    base_dir: Path | None = None,
    *,
    sample_rate_hz: float | None = None,
    rate_option: str = "--rate",
) -> RigConfig:
    """Parse and validate a rig file's text; raises ConfigError.

    ``sample_rate_hz`` (e.g. ``--rate``, named ``rate_option`` in messages) replaces the file's
    rate before the card's limits are checked, so a file whose own rate is over them can still be
    run at a rate that is not."""
    try:
        data = parse_toml(text, source)
    except TextFileError as error:
        raise ConfigError(str(error)) from None
    file: RigFile = validated(RigFile, data)
    rate = file.device.sample_rate_hz
    if sample_rate_hz is not None:
        if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ConfigError(f"{rate_option} {sample_rate_hz!r}: must be a positive number")
        rate = float(sample_rate_hz)
    block_size = file.device.block_size
    if block_size is not None:
        limit = min(MAX_BLOCK_SIZE, max(1, math.floor(rate)))
        if block_size > limit:
            raise ConfigError(
                f"device.block_size = {block_size}: must be <= {limit} samples (at most "
                f"{MAX_BLOCK_SIZE} samples and at most 1 s of samples at {rate:g} S/s: a block "
                "must be complete before it is processed, so its length bounds every latency)"
            )
    channels = _channels(file.channels)
    _check_pace_and_memory(file, rate, sample_rate_hz is not None and rate_option, len(channels))
    model = model_parameters(file.model, RigParameters(), "model")
    _check_dampers(channels, model)
    simulated = _simulated(file.simulated, model)
    setpoint = None
    if file.speed_setpoint is not None:
        setpoint = AnalogOutput(**file.speed_setpoint.model_dump())
    enable = None
    if file.drive_enable is not None:
        enable = DigitalOutput(**file.drive_enable.model_dump())
    try:
        profile = from_section(file.profile, "profile", base_dir)
    except ProfileError as error:
        raise ConfigError(str(error)) from None
    if setpoint is not None and profile.max_rpm * setpoint.volts_per_rpm > setpoint.max_volts:
        raise ConfigError(
            f"profile: its top speed {profile.max_rpm:g} rpm needs "
            f"{profile.max_rpm * setpoint.volts_per_rpm:g} V, over speed_setpoint.max_volts = "
            f"{setpoint.max_volts:g} V"
        )
    speed_input = _speed_input(file.speed_input)
    _check_speed_input(speed_input, profile.max_rpm)
    alarms = _alarms(file.alarms, tuple(c.name for c in channels))
    _check_speed_error_alarms(alarms, speed_input, setpoint)
    config = RigConfig(
        sample_rate_hz=float(rate),
        channels=channels,
        model=model,
        simulated=simulated,
        profile=profile,
        session=file.session.settings(),
        block_size=block_size,
        speed_input=speed_input,
        speed_setpoint=setpoint,
        drive_enable=enable,
        heartbeat=Heartbeat(**file.heartbeat.model_dump()) if file.heartbeat else None,
        drive=DriveRamp(**file.drive.model_dump()),
        alarms=alarms,
        calibration_directory=file.calibration.directory,
        tare_seconds=file.calibration.tare_seconds,
        text=text,
    )
    try:
        config.acquisition()  # the card's own limits: rate × channels, differential pairs, lines
    except ConfigError as error:
        raise ConfigError(_rate_named(str(error), sample_rate_hz, rate_option)) from None
    return config


def _check_pace_and_memory(file: RigFile, rate: float, option: str | bool, n: int) -> None:
    """What the run keeps in memory and how often it processes a block, at this rate."""
    at = f"{rate:g} S/s" + (f" ({option})" if option else "")
    block = file.device.block_size
    if block is not None and rate / block > MAX_READS_PER_SECOND:
        least = math.ceil(rate / MAX_READS_PER_SECOND)
        raise ConfigError(
            f"device.block_size = {block}: at {at} that is {rate / block:,.0f} blocks a second; "
            f"at most {MAX_READS_PER_SECOND:g} (each block is processed whole, and more would "
            f"fall behind the card): at least {least} samples"
        )
    s = file.session
    buffers = (
        ("display_seconds", s.display_seconds, n + 3, "the display keeps"),
        (
            "pre_trigger_s",
            s.pre_trigger_s if s.recording_mode == "events" else 0.0,
            n + 12,
            "the event recording keeps",
        ),
    )
    for key, seconds, traces, what in buffers:
        size = seconds * rate * traces * 8
        if size > MAX_BUFFER_BYTES:
            most = MAX_BUFFER_BYTES / (rate * traces * 8)
            raise ConfigError(
                f"{key_value('session.' + key, seconds)}: at {at} {what} {seconds:g} s × "
                f"{traces} traces = {size / 2**30:.3g} GiB in memory; at most "
                f"{MAX_BUFFER_BYTES / 2**30:g} GiB, so at most {most:.3g} s at this rate"
            )


def _rate_named(message: str, given: float | None, option: str) -> str:
    """A card-limit message about the rate names where the rate came from."""
    if given is None or not message.startswith("sample_rate_hz"):
        return message
    return f"{option}{message[len('sample_rate_hz') :]}"


def load_config(
    path: Path | str | None = None,
    *,
    sample_rate_hz: float | None = None,
    rate_option: str = "--rate",
) -> RigConfig:
    """The rig file at ``path``, or the bundled default; raises ConfigError (also for a missing
    or unreadable file). ``sample_rate_hz`` replaces the file's rate (see ``parse_config``)."""
    file = Path(path) if path is not None else default_config_path()
    try:
        text = read_text(path if path is not None else file, "rig file")
    except TextFileError as error:
        raise ConfigError(str(error)) from None
    try:
        return parse_config(
            text,
            str(file),
            file.parent,
            sample_rate_hz=sample_rate_hz,
            rate_option=rate_option,
        )
    except ConfigError as error:
        message = str(error)
        if message.startswith(str(file)) or message.startswith(rate_option):
            raise
        raise ConfigError(f"{file}: {message}") from None  # which file, for `--config FILE`


# -- the sections that need more than their own keys -------------------------------------------


def _channels(tables: dict[str, ChannelSection]) -> tuple[ChannelConfig, ...]:
    if not tables:
        raise ConfigError("channels: at least one channel is needed")
    owners: dict[str, str] = {}
    axes: dict[str, str] = {}
    out = []
    for name, t in tables.items():
        path = join_key("channels", name)
        bad = next((c for c in name if ord(c) < 32 or ord(c) == 127), None)
        if not name.strip() or "/" in name or name in (".", "..") or bad is not None:
            raise ConfigError(
                f"{path}: channel name {name!r} must be non-empty, without '/' or control "
                "characters (it names the channel's data in a recording)"
            )
        if t.physical_channel in owners:
            raise ConfigError(
                f"{key_value(path + '.physical_channel', t.physical_channel)}: already used by "
                f"channel {owners[t.physical_channel]!r}"
            )
        owners[t.physical_channel] = name
        if t.scale == 0:
            raise ConfigError(f"{path}.scale = 0: must be non-zero ({t.units} per volt)")
        if abs(t.offset_v) > t.range_v:
            raise ConfigError(
                f"{key_value(path + '.offset_v', t.offset_v)}: must be within the input range "
                f"±{t.range_v:g} V (the volts read at zero load)"
            )
        if isinstance(t, LvdtChannel):
            if t.axis in axes:
                raise ConfigError(
                    f"{path}.axis = {t.axis!r}: LVDT {axes[t.axis]!r} has it (one LVDT per axis)"
                )
            axes[t.axis] = name
        out.append(
            ChannelConfig(
                name=name,
                physical_channel=t.physical_channel,
                sensor=t.sensor,
                scale=t.scale,
                units=t.units,
                terminal=t.terminal,
                range_v=t.range_v,
                sensor_output_v=t.sensor_output_v,
                offset_v=t.offset_v,
                sensor_model=t.sensor_model,
                serial=t.serial,
                axis=t.axis if isinstance(t, LvdtChannel) else None,
                spring=t.spring if isinstance(t, SpringCellChannel) else None,
                damper=t.damper if isinstance(t, DamperCellChannel) else None,
            )
        )
    return tuple(out)


def _index_range(n: int) -> str:
    return "0" if n == 1 else f"0–{n - 1}"


def _check_dampers(channels: tuple[ChannelConfig, ...], model: RigParameters) -> None:
    n = len(model.dampers)
    owner: dict[int, str] = {}
    for c in channels:
        if c.damper is None:
            continue
        key = f"{join_key('channels', c.name)}.damper = {c.damper}"
        if c.damper >= n:
            raise ConfigError(
                f"{key}: the model's {model.configuration} configuration has dampers "
                f"{_index_range(n)} (right ones first)"
            )
        if c.damper in owner:
            raise ConfigError(
                f"{key}: damper {c.damper} is already measured by channel {owner[c.damper]!r}; "
                "each damper of the model's "
                f"{model.configuration} configuration ({_index_range(n)}) has at most one cell"
            )
        owner[c.damper] = c.name


def model_parameters(table: ModelSection, base: RigParameters, path: str) -> RigParameters:
    """``base`` with what ``table`` sets; ``path`` is the table's key path in messages."""
    where = f"{path}." if path else ""
    configuration = table.configuration if table.configuration is not None else base.configuration
    theta = table.theta_d_deg if table.theta_d_deg is not None else base.theta_d_deg
    try:
        dampers = dampers_for(configuration, theta)
    except ParameterError as error:
        raise ConfigError(f"{key_value(where + 'configuration', configuration)}: {error}") from None
    law = base.damper_law
    if table.damper_law is not None:
        given = {k: v for k, v in table.damper_law.model_dump().items() if v is not None}
        try:
            law = DamperLaw(
                c0=given.get("c0", law.c0),
                c1=given.get("c1", law.c1),
                c2=given.get("c2", law.c2),
                fit_limit_m_s=given.get("fit_limit_m_s", law.fit_limit_m_s),
            )
        except ParameterError as error:
            raise ConfigError(f"{where}{error}") from None
    try:
        return dataclasses.replace(base, **table.scalars(), damper_law=law, dampers=dampers)
    except ParameterError as error:
        raise ConfigError(f"{where}{error}") from None


def _simulated(t: SimulatedSection, model: RigParameters) -> SimulatedRig:
    """True parameters = the model scaled by the factors, then any absolute overrides."""
    try:
        base = dataclasses.replace(
            model,
            unbalance_radius_m=model.unbalance_radius_m * t.unbalance_radius_factor,
            damper_law=model.damper_law.scaled(t.damper_law_factor),
        )
    except ParameterError as error:
        raise ConfigError(f"simulated: {error}") from None
    if t.parameters is None:
        return SimulatedRig(base, t.seed)
    return SimulatedRig(model_parameters(t.parameters, base, "simulated.parameters"), t.seed)


def _speed_input(t: SpeedInputSection | None) -> SpeedInput | None:
    if t is None:
        return None
    if isinstance(t, MonitorInput):
        return SpeedInput(
            kind="monitor",
            name=t.name,
            physical_channel=t.physical_channel,
            terminal=t.terminal,
            range_v=t.range_v,
            volts_per_rpm=t.volts_per_rpm,
        )
    if t.min_frequency_hz >= t.max_frequency_hz:
        raise ConfigError(
            f"{key_value('speed_input.max_frequency_hz', t.max_frequency_hz)}: must be above "
            f"min_frequency_hz = {value_text(t.min_frequency_hz)}"
        )
    return SpeedInput(
        kind="tach",
        name=t.name,
        counter=t.counter,
        pulses_per_rev=t.pulses_per_rev,
        min_frequency_hz=t.min_frequency_hz,
        max_frequency_hz=t.max_frequency_hz,
        input_terminal=t.input_terminal,
        filter_min_pulse_s=t.filter_min_pulse_s,
    )


def _check_speed_input(speed: SpeedInput | None, top_rpm: float) -> None:
    """A tach must be able to count the profile's top speed."""
    if speed is None or speed.kind != "tach":
        return
    needed = top_rpm * speed.pulses_per_rev / 60.0
    if needed > speed.max_frequency_hz:
        raise ConfigError(
            f"{key_value('speed_input.max_frequency_hz', speed.max_frequency_hz)}: the profile's "
            f"top speed {top_rpm:g} rpm at {speed.pulses_per_rev:g} pulses a revolution is "
            f"{needed:g} Hz; raise it to at least that"
        )


def _check_speed_error_alarms(
    alarms: tuple[AlarmConfig, ...], speed: SpeedInput | None, setpoint: AnalogOutput | None
) -> None:
    """``speed_error_rpm`` compares a measured speed with the setpoint: both must exist."""
    missing = [
        what
        for what, present in (("[speed_input]", speed), ("[speed_setpoint]", setpoint))
        if present is None
    ]
    for i, alarm in enumerate(alarms):
        if alarm.quantity == "speed_error_rpm" and missing:
            raise ConfigError(
                f"alarms[{i}].quantity = 'speed_error_rpm': compares the measured speed with the "
                f"drive's setpoint, and this rig file has no {' and no '.join(missing)}"
            )


def _alarms(tables: list[AlarmSection], channels: tuple[str, ...]) -> tuple[AlarmConfig, ...]:
    out: list[AlarmConfig] = []
    seen: set[str] = set()
    for i, t in enumerate(tables):
        path = f"alarms[{i}]"
        if t.quantity not in channels and t.quantity not in DERIVED_QUANTITIES:
            raise ConfigError(
                f"{key_value(path + '.quantity', t.quantity)}: must be a channel "
                f"({', '.join(channels)}) or a derived value ({', '.join(DERIVED_QUANTITIES)})"
            )
        if t.warning is None and t.critical is None:
            raise ConfigError(f"{path}: give a warning or a critical threshold (or both)")
        if t.warning is not None and t.critical is not None:
            wrong = t.critical < t.warning if t.direction == "above" else t.critical > t.warning
            if wrong:
                raise ConfigError(
                    f"{key_value(path + '.critical', t.critical)}: must be {t.direction} the "
                    f"warning level {value_text(t.warning)} (direction = {t.direction!r})"
                )
        name = t.name if t.name is not None else f"alarm{i}"
        if name in seen:
            raise ConfigError(f"{key_value(path + '.name', name)}: the name is used twice")
        seen.add(name)
        out.append(
            AlarmConfig(
                name=name,
                quantity=t.quantity,
                warning=t.warning,
                critical=t.critical,
                hysteresis=t.hysteresis,
                direction=t.direction,
                absolute=t.absolute,
            )
        )
    return tuple(out)


def simulated_rig(config: RigConfig) -> VirtualRig:
    """The simulated card's rig for ``config``: its true physics, and a drive that ramps as the
    rig file says the drive does."""
    drive = DriveParameters(
        accel_rpm_per_s=config.drive.accel_rpm_per_s,
        brake_rpm_per_s=config.drive.brake_rpm_per_s,
    )
    return VirtualRig(true_parameters=config.simulated.true_parameters, drive=drive)


# -- model parameter files (``hwm sim --params FILE``) -----------------------------------------


def load_model_file(path: Path, base: RigParameters | None = None) -> RigParameters:
    """A model parameter file: the keys of a rig file's ``[model]`` table at its top level
    (RigParameters field names, a ``[damper_law]`` table, ``configuration``, ``theta_d_deg``),
    applied to ``base`` (default: the paper's rig). Raises ConfigError naming the file."""
    try:
        data = parse_toml(read_text(path, "parameter file"), str(path))
        table: ModelSection = validated(ModelSection, data)
        return model_parameters(table, base or RigParameters(), "")
    except TextFileError as error:
        raise ConfigError(str(error)) from None
    except ConfigError as error:
        raise ConfigError(f"parameter file {path}: {error}") from None
