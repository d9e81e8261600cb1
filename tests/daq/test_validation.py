"""A configuration is checked before anything starts; every error names the field, value, limit."""

from __future__ import annotations

import dataclasses
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from daq import (
    USB_6251,
    AcquisitionConfig,
    AnalogInputChannel,
    AnalogOutput,
    DaqConfigurationError,
    DigitalOutput,
    SpeedInput,
    default_block_size,
    validate,
)
from tests.daq.conftest import RIG_CHANNELS, rig_config


def _with(channels: tuple[AnalogInputChannel, ...], **changes: object) -> AcquisitionConfig:
    return dataclasses.replace(rig_config(), channels=channels, **changes)  # type: ignore[arg-type]


def test_the_rig_configuration_is_valid_at_the_aggregate_limit() -> None:
    validate(rig_config(142_857.0), USB_6251)


def _message(config: AcquisitionConfig) -> str:
    with pytest.raises(DaqConfigurationError) as error:
        validate(config, USB_6251)
    return str(error.value)


# Each rule of the issue: the message names the channel or field, the value and the limit.


def test_rate_times_channels_over_the_aggregate_limit() -> None:
    assert _message(rig_config(150_000.0)) == (
        "sample_rate_hz: 150,000 S/s × 7 channels = 1,050,000 S/s is over the USB-6251's "
        "aggregate limit of 1,000,000 S/s (at most 142,857 S/s per channel)"
    )


def test_the_speed_monitor_counts_as_an_ai_channel() -> None:
    config = rig_config(142_857.0, speed=SpeedInput(kind="monitor", physical_channel="ai7"))
    with pytest.raises(DaqConfigurationError, match="× 8 channels"):
        validate(config, USB_6251)
    validate(dataclasses.replace(config, sample_rate_hz=125_000.0), USB_6251)


def test_one_channel_may_use_the_single_channel_rate() -> None:
    one = (AnalogInputChannel("x", "ai0"),)
    validate(_with(one, sample_rate_hz=1.25e6, speed_input=None), USB_6251)
    assert _message(_with(one, sample_rate_hz=1.3e6, speed_input=None)) == (
        "sample_rate_hz: 1,300,000 S/s on one channel is over the USB-6251's single-channel "
        "limit of 1,250,000 S/s"
    )


def test_a_range_the_card_lacks() -> None:
    channels = (AnalogInputChannel("lvdt_x", "ai0", "differential", 3.0),)
    assert _message(_with(channels)) == (
        "channel 'lvdt_x': range ±3 V is not one a USB-6251 has (its ranges are ±10, ±5, ±2, "
        "±1, ±0.5, ±0.2, ±0.1 V)"
    )


def test_a_channel_the_card_does_not_have() -> None:
    assert _message(_with((AnalogInputChannel("x", "ai16", "rse"),))) == (
        "channel 'x': physical channel ai16 does not exist on a USB-6251 (analog inputs are "
        "ai0–ai15)"
    )


def test_differential_on_the_upper_bank() -> None:
    assert _message(_with((AnalogInputChannel("lvdt_x", "ai9"),))) == (
        "channel 'lvdt_x': physical channel ai9 cannot be differential on a USB-6251 "
        "(differential pairs are ai0–ai7, their negative inputs ai8–ai15)"
    )


def test_two_channels_on_one_input() -> None:
    same = (AnalogInputChannel("a", "ai2", "rse"), AnalogInputChannel("b", "ai2", "rse"))
    assert _message(_with(same)) == (
        "channel 'b': input ai2 is already used by channel 'a'; an input can carry only one channel"
    )
    # A differential channel on ai0 also occupies ai8, whichever comes first.
    partner = (AnalogInputChannel("a", "ai0"), AnalogInputChannel("b", "ai8", "rse"))
    assert _message(_with(partner)) == (
        "channel 'b': input ai8 is already used by channel 'a' (differential on ai0, whose "
        "negative input is ai8); an input can carry only one channel"
    )
    reverse = (AnalogInputChannel("a", "ai8", "rse"), AnalogInputChannel("b", "ai0"))
    assert _message(_with(reverse)) == (
        "channel 'b': input ai8 (the negative input of differential ai0) is already used by "
        "channel 'a'; an input can carry only one channel"
    )
    # The rig's own wiring (7 differential pairs) leaves ai7/ai15 free for a speed monitor.
    validate(rig_config(speed=SpeedInput(kind="monitor", physical_channel="ai7")), USB_6251)
    assert (
        "'speed': input ai14 is already used by channel 'damper_2' (differential on ai6"
        in _message(
            rig_config(speed=SpeedInput(kind="monitor", physical_channel="ai14", terminal="rse"))
        )
    )


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        (
            {"speed_setpoint": AnalogOutput("ao2")},
            "speed_setpoint: output ao2 does not exist on a USB-6251 (analog outputs are ao0, ao1)",
        ),
        (
            {"drive_enable": DigitalOutput("port3/line0")},
            "drive_enable: line port3/line0 does not exist on a USB-6251 (digital lines are "
            "port0/line0–port2/line7)",
        ),
        (
            {"drive_enable": DigitalOutput("port0/line8")},
            "drive_enable: line port0/line8 does not exist on a USB-6251 (digital lines are "
            "port0/line0–port2/line7)",
        ),
        (
            {"speed_input": SpeedInput(counter="ctr2")},
            "speed_input 'speed': counter ctr2 does not exist on a USB-6251 (counters are ctr0, "
            "ctr1)",
        ),
        (
            {"speed_setpoint": AnalogOutput("ao0", max_volts=12.0)},
            "speed_setpoint: max_volts 12 V must be in (0, 10] V, the USB-6251's output range",
        ),
    ],
)
def test_an_output_line_or_counter_that_does_not_exist(
    changes: dict[str, object], expected: str
) -> None:
    assert _message(dataclasses.replace(rig_config(), **changes)) == expected  # type: ignore[arg-type]


def test_duplicate_names_and_bad_terminal() -> None:
    twice = (AnalogInputChannel("a", "ai0"), AnalogInputChannel("a", "ai1"))
    with pytest.raises(DaqConfigurationError, match="channel 'a': the name is used twice"):
        validate(_with(twice), USB_6251)
    bad = (AnalogInputChannel("a", "ai0", "pseudo"),)  # type: ignore[arg-type]
    with pytest.raises(DaqConfigurationError, match="terminal 'pseudo'"):
        validate(_with(bad), USB_6251)


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"speed_setpoint": AnalogOutput("ao0", volts_per_rpm=0.0)}, "volts_per_rpm 0.0"),
        ({"speed_input": SpeedInput(pulses_per_rev=0)}, "pulses_per_rev 0"),
        ({"speed_input": SpeedInput(min_frequency_hz=5, max_frequency_hz=1)}, "0 < min < max"),
        ({"speed_input": SpeedInput(kind="optical")}, "kind 'optical'"),  # type: ignore[arg-type]
        (
            {"speed_input": SpeedInput(kind="monitor", volts_per_rpm=0.0)},
            "speed_input 'speed': volts_per_rpm 0.0 must be > 0",
        ),
        ({"sample_rate_hz": 0.0}, "sample_rate_hz: 0.0 must be a positive"),
        ({"block_size": 0}, "block_size: 0 must be at least 1"),
        ({"samples_per_channel": 0}, "samples_per_channel: 0"),
        ({"channels": ()}, "at least one analog input"),
    ],
)
def test_each_field_is_checked(changes: dict[str, object], expected: str) -> None:
    config = dataclasses.replace(rig_config(), **changes)  # type: ignore[arg-type]
    with pytest.raises(DaqConfigurationError, match=re.escape(expected)):
        validate(config, USB_6251)


def test_a_rate_below_the_device_minimum() -> None:
    spec = dataclasses.replace(USB_6251, ai_min_rate_hz=10.0)
    with pytest.raises(DaqConfigurationError, match="below the USB-6251's minimum 10 S/s"):
        validate(rig_config(5.0), spec)


def test_configuration_properties() -> None:
    config = rig_config(2000.0, speed=SpeedInput(kind="monitor", name="monitor"))
    assert config.samples_per_block == default_block_size(2000.0) == 100  # 1/20 s
    assert config.channel_names == (*(c.name for c in RIG_CHANNELS), "monitor")
    assert config.analog_channels[-1] == AnalogInputChannel("monitor", "ai7", "differential", 10.0)
    assert not config.has_tach
    assert rig_config().has_tach and rig_config().analog_channels == RIG_CHANNELS
    assert rig_config(block_size=123).samples_per_block == 123


def test_the_default_block_is_a_twentieth_of_a_second_and_at_most_10_000_samples() -> None:
    assert default_block_size(10_000.0) == 500
    assert default_block_size(142_857.0) == 7143  # the USB-6251's aggregate over 7 channels
    assert default_block_size(1_000_000.0) == 10_000
    assert default_block_size(10.0) == 1


@settings(derandomize=True, database=None)
@given(st.floats(1.0, 1e6), st.integers(1, 16))
def test_the_aggregate_rule_is_exactly_the_limit(rate: float, n: int) -> None:
    channels = tuple(AnalogInputChannel(f"c{i}", f"ai{i}", "rse") for i in range(n))
    config = AcquisitionConfig(channels, rate, block_size=1)
    limit = USB_6251.ai_max_single_channel_rate_hz if n == 1 else 1e6
    if rate * n <= limit or (n == 1 and rate <= limit):
        validate(config, USB_6251)
    else:
        with pytest.raises(DaqConfigurationError):
            validate(config, USB_6251)


def test_a_rate_below_the_slowest_sample_clock_is_refused() -> None:
    # The spec's own minimum: 20 MHz timebase / 2^32 ≈ 0.0047 S/s.
    with pytest.raises(DaqConfigurationError, match=r"1e-09 S/s is below the USB-6251's minimum"):
        validate(rig_config(1e-9), USB_6251)
    validate(rig_config(0.01), USB_6251)


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"input_terminal": "PFI16"}, "input_terminal 'PFI16' is not a PFI line of a USB-6251"),
        ({"input_terminal": "ctr1"}, "(PFI0–PFI15)"),
        ({"filter_min_pulse_s": 0.0}, "filter_min_pulse_s 0 must be in (0, 0.00025] s"),
        # Half the period of the fastest tach (2 kHz): a longer filter would eat real pulses.
        ({"filter_min_pulse_s": 3e-4}, "half the period at max_frequency_hz 2000 Hz"),
        (
            {"filter_min_pulse_s": 3e-3, "max_frequency_hz": 10.0},
            "filter_min_pulse_s 0.003 must be in (0, 0.00256] s (the counter's longest filter",
        ),
    ],
)
def test_the_tach_terminal_and_filter_are_checked(
    changes: dict[str, object], expected: str
) -> None:
    speed = dataclasses.replace(SpeedInput(kind="tach"), **changes)  # type: ignore[arg-type]
    with pytest.raises(DaqConfigurationError) as error:
        validate(rig_config(speed=speed), USB_6251)
    assert expected in str(error.value)


def test_a_tach_on_a_pfi_line_with_a_short_filter_is_valid() -> None:
    speed = SpeedInput(kind="tach", input_terminal="PFI0", filter_min_pulse_s=6.425e-6)
    validate(rig_config(speed=speed), USB_6251)


@pytest.mark.parametrize(
    ("requested", "divisor"),
    [(3000.0, 6666), (10_000.0, 2000), (7000.0, 2857), (142_857.0, 140), (1e6, 20), (1.0, 20e6)],
)
def test_the_ai_clock_runs_at_the_timebase_over_a_whole_divisor_never_slower(
    requested: float, divisor: int
) -> None:
    coerced = USB_6251.coerced_ai_rate_hz(requested)
    assert coerced == 20e6 / divisor
    assert coerced >= requested and 20e6 / (divisor + 1) < requested
