"""Check a configuration against a card's limits before anything starts.

Every problem is a DaqConfigurationError naming the channel or field, the value and the limit, so
the operator can fix the rig file without reading the DAQmx manual.
"""

from __future__ import annotations

import math

from daq.config import AcquisitionConfig, AnalogInputChannel
from daq.device_spec import DeviceSpec
from daq.errors import DaqConfigurationError

_TERMINALS = ("differential", "rse", "nrse")


def _fmt_rate(hz: float) -> str:
    return f"{hz:,.0f} S/s"


def _check_channel(channel: AnalogInputChannel, spec: DeviceSpec, owners: dict[str, str]) -> None:
    where = f"channel {channel.name!r}"
    card = spec.product_type
    if channel.physical_channel not in spec.ai_physical_channels:
        raise DaqConfigurationError(
            f"{where}: physical channel {channel.physical_channel} does not exist on a {card} "
            f"(analog inputs are {spec.ai_physical_channels[0]}–{spec.ai_physical_channels[-1]})"
        )
    if channel.terminal not in _TERMINALS:
        raise DaqConfigurationError(
            f"{where}: terminal {channel.terminal!r} is not one of {', '.join(_TERMINALS)}"
        )
    if channel.range_v not in spec.ai_voltage_ranges_v:
        ranges = ", ".join(f"±{r:g}" for r in spec.ai_voltage_ranges_v)
        raise DaqConfigurationError(
            f"{where}: range ±{channel.range_v:g} V is not one a {card} has (its ranges are "
            f"{ranges} V)"
        )
    # The inputs the channel occupies, each with how to name it (and its owner) in a message.
    physical = channel.physical_channel
    used = {physical: (physical, f"channel {channel.name!r}")}
    if channel.terminal == "differential":
        partner = spec.differential_partner(physical)
        if partner is None:
            first = spec.ai_physical_channels[0]
            last = spec.ai_physical_channels[spec.n_differential - 1]
            raise DaqConfigurationError(
                f"{where}: physical channel {physical} cannot be differential on a {card} "
                f"(differential pairs are {first}–{last}, their negative inputs "
                f"{spec.ai_physical_channels[spec.n_differential]}–{spec.ai_physical_channels[-1]})"
            )
        used[partner] = (
            f"{partner} (the negative input of differential {physical})",
            f"channel {channel.name!r} (differential on {physical}, whose negative input is "
            f"{partner})",
        )
    for input_name, (what, _) in used.items():
        if input_name in owners:
            raise DaqConfigurationError(
                f"{where}: input {what} is already used by {owners[input_name]}; an input can "
                "carry only one channel"
            )
    for input_name, (_, owner) in used.items():
        owners[input_name] = owner


MAX_COUNTER_FILTER_S = 2.56e-3
"""The M Series counters' longest digital filter (minimum pulse width)."""


def refuse_unguarded_drive(config: AcquisitionConfig, device: str) -> None:
    """A real card that switches a drive needs the heartbeat relay: a USB-6251 keeps its last
    outputs (enable high, the setpoint) when the program dies or loses it, and only the relay
    then stops the drum. Refused unless the rig file states the opposite explicitly."""
    enable = config.drive_enable
    if enable is None or config.heartbeat is not None or enable.run_without_heartbeat:
        return
    raise DaqConfigurationError(
        f"{device}: drive_enable ({enable.line}) without a [heartbeat]: if this program dies "
        "the card keeps the drive enabled at its last setpoint and nothing stops the drum; wire "
        "the missing-pulse relay and add [heartbeat] (docs/hardware.md), or state "
        "drive_enable.run_without_heartbeat = true in the rig file"
    )


def validate(config: AcquisitionConfig, spec: DeviceSpec) -> None:
    """Raise DaqConfigurationError for the first thing ``spec``'s card cannot do."""
    card = spec.product_type
    analog = config.analog_channels
    if not analog:
        raise DaqConfigurationError("channels: a run needs at least one analog input channel")
    names = config.channel_names
    for name in names:
        if names.count(name) > 1:
            raise DaqConfigurationError(f"channel {name!r}: the name is used twice")
    if not (math.isfinite(config.sample_rate_hz) and config.sample_rate_hz > 0):
        raise DaqConfigurationError(
            f"sample_rate_hz: {config.sample_rate_hz} must be a positive, finite rate"
        )
    if config.sample_rate_hz < spec.ai_min_rate_hz:
        raise DaqConfigurationError(
            f"sample_rate_hz: {config.sample_rate_hz:g} S/s is below the {card}'s minimum "
            f"{spec.ai_min_rate_hz:g} S/s"
        )
    owners: dict[str, str] = {}
    for channel in analog:
        _check_channel(channel, spec, owners)

    n = len(analog)
    if n == 1 and config.sample_rate_hz > spec.ai_max_single_channel_rate_hz:
        raise DaqConfigurationError(
            f"sample_rate_hz: {_fmt_rate(config.sample_rate_hz)} on one channel is over the "
            f"{card}'s single-channel limit of {_fmt_rate(spec.ai_max_single_channel_rate_hz)}"
        )
    aggregate = config.sample_rate_hz * n
    if n > 1 and aggregate > spec.ai_max_multi_channel_rate_hz:
        raise DaqConfigurationError(
            f"sample_rate_hz: {_fmt_rate(config.sample_rate_hz)} × {n} channels = "
            f"{_fmt_rate(aggregate)} is over the {card}'s aggregate limit of "
            f"{_fmt_rate(spec.ai_max_multi_channel_rate_hz)} (at most "
            f"{_fmt_rate(math.floor(spec.ai_max_multi_channel_rate_hz / n))} per channel)"
        )

    block = config.samples_per_block
    if block < 1:
        raise DaqConfigurationError(f"block_size: {block} must be at least 1 sample")
    if config.samples_per_channel is not None and config.samples_per_channel < 1:
        raise DaqConfigurationError(
            f"samples_per_channel: {config.samples_per_channel} must be at least 1 (or None to "
            "run until stopped)"
        )

    speed = config.speed_input
    if speed is not None and speed.kind not in ("tach", "monitor"):
        raise DaqConfigurationError(f"speed_input: kind {speed.kind!r} is not 'tach' or 'monitor'")
    if speed is not None and speed.kind == "tach":
        if speed.counter not in spec.counters:
            raise DaqConfigurationError(
                f"speed_input {speed.name!r}: counter {speed.counter} does not exist on a {card} "
                f"(counters are {', '.join(spec.counters)})"
            )
        if not speed.pulses_per_rev > 0:
            raise DaqConfigurationError(
                f"speed_input {speed.name!r}: pulses_per_rev {speed.pulses_per_rev} must be > 0"
            )
        if not 0 < speed.min_frequency_hz < speed.max_frequency_hz:
            raise DaqConfigurationError(
                f"speed_input {speed.name!r}: frequency span {speed.min_frequency_hz:g}–"
                f"{speed.max_frequency_hz:g} Hz must satisfy 0 < min < max"
            )
        pfis = tuple(f"PFI{i}" for i in range(spec.pfi_lines))
        if speed.input_terminal is not None and speed.input_terminal not in pfis:
            raise DaqConfigurationError(
                f"speed_input {speed.name!r}: input_terminal {speed.input_terminal!r} is not a "
                f"PFI line of a {card} (PFI0–PFI{spec.pfi_lines - 1})"
            )
        pulse = speed.filter_min_pulse_s
        # The filter must pass the fastest real pulse train: half its period is its pulse.
        longest = min(MAX_COUNTER_FILTER_S, 0.5 / speed.max_frequency_hz)
        if pulse is not None and not (math.isfinite(pulse) and 0 < pulse <= longest):
            raise DaqConfigurationError(
                f"speed_input {speed.name!r}: filter_min_pulse_s {pulse:g} must be in (0, "
                f"{longest:g}] s (the counter's longest filter, and half the period at "
                f"max_frequency_hz {speed.max_frequency_hz:g} Hz)"
            )

    if speed is not None and speed.kind == "monitor" and not speed.volts_per_rpm > 0:
        raise DaqConfigurationError(
            f"speed_input {speed.name!r}: volts_per_rpm {speed.volts_per_rpm} must be > 0 (the "
            "drive's speed-monitor scale)"
        )

    setpoint = config.speed_setpoint
    if setpoint is not None:
        if setpoint.physical_channel not in spec.ao_physical_channels:
            raise DaqConfigurationError(
                f"speed_setpoint: output {setpoint.physical_channel} does not exist on a {card} "
                f"(analog outputs are {', '.join(spec.ao_physical_channels)})"
            )
        if not setpoint.volts_per_rpm > 0:
            raise DaqConfigurationError(
                f"speed_setpoint: volts_per_rpm {setpoint.volts_per_rpm} must be > 0"
            )
        if not 0 < setpoint.max_volts <= spec.ao_max_volts:
            raise DaqConfigurationError(
                f"speed_setpoint: max_volts {setpoint.max_volts:g} V must be in (0, "
                f"{spec.ao_max_volts:g}] V, the {card}'s output range"
            )
    enable = config.drive_enable
    if enable is not None and enable.line not in spec.do_lines:
        raise DaqConfigurationError(
            f"drive_enable: line {enable.line} does not exist on a {card} (digital lines are "
            f"{spec.do_lines[0]}–{spec.do_lines[-1]})"
        )
    beat = config.heartbeat
    if beat is not None:
        if beat.line not in spec.do_lines:
            raise DaqConfigurationError(
                f"heartbeat: line {beat.line} does not exist on a {card} (digital lines are "
                f"{spec.do_lines[0]}–{spec.do_lines[-1]})"
            )
        if enable is not None and beat.line == enable.line:
            raise DaqConfigurationError(
                f"heartbeat: line {beat.line} is the drive_enable line; it needs its own"
            )
        # Toggled once per block: the relay must outlast a few block periods, or it would
        # open in normal running.
        shortest = 3 * config.samples_per_block / config.sample_rate_hz
        if not (math.isfinite(beat.relay_timeout_s) and beat.relay_timeout_s >= shortest):
            raise DaqConfigurationError(
                f"heartbeat: relay_timeout_s {beat.relay_timeout_s:g} s must be at least three "
                f"block periods ({shortest:g} s at {config.samples_per_block} samples per "
                f"block and {config.sample_rate_hz:g} S/s)"
            )
