"""The simulated card's parts: ADC quantisation, transducers, drive, buffer rule, device limits."""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from daq import (
    USB_6251,
    DriveModel,
    DriveParameters,
    SimulatedSensors,
    buffer_size_for,
    daqmx_default_buffer_size,
    quantise,
    spec_from_device,
)
from sim import RAD_S_PER_RPM as RPM_TO_RAD_S
from tests.daq.fake_nidaqmx import make_device


@settings(derandomize=True, database=None)
@given(st.floats(-12.0, 12.0), st.sampled_from(USB_6251.ai_voltage_ranges_v))
def test_quantise_is_within_half_an_lsb_inside_the_range_and_clips_outside(
    volts: float, range_v: float
) -> None:
    lsb = range_v / 32768
    value = quantise(np.array([volts]), range_v)[0]
    assert abs(round(value / lsb) * lsb - value) < 1e-12 * range_v  # on the code grid
    if -range_v <= volts <= range_v - lsb:
        assert abs(value - volts) <= lsb / 2 + 1e-15
    elif volts > range_v:
        assert value == pytest.approx(range_v - lsb)
    elif volts < -range_v:
        assert value == -range_v


def test_quantise_per_row_ranges_in_place() -> None:
    data = np.array([[0.3, 20.0], [0.3, -20.0]])
    out = quantise(data, np.array([[10.0], [0.5]]))
    assert out is data
    assert data[0, 1] == pytest.approx(10.0 - 10.0 / 32768)
    assert data[1, 1] == -0.5
    assert abs(data[1, 0] - 0.3) <= 0.5 / 32768 / 2


def test_lvdt_clips_at_its_stroke_and_load_cells_at_the_amplifier() -> None:
    s = SimulatedSensors()
    assert list(s.lvdt_volts(np.array([0.01, 0.03, -0.03]))) == pytest.approx([2.0, 5.0, -5.0])
    assert s.spring_cell_volts(np.array([162.0]))[0] == pytest.approx(1.62 + s.spring_cell_zero_v)
    assert s.damper_cell_volts(np.array([50.0]))[0] == pytest.approx(1.0 + s.damper_cell_zero_v)
    assert s.damper_cell_volts(np.array([1e4]))[0] == s.amplifier_limit_v


def test_drive_ramps_to_the_setpoint_and_turns_only_while_enabled() -> None:
    drive = DriveModel(DriveParameters(accel_rpm_per_s=100.0, brake_rpm_per_s=200.0), 0.01)
    times = np.array([0.0, 1.0, 5.0, 7.0, 10.0])
    drive.command(0.0, setpoint_v=6.0, enabled=False)
    assert not drive.omega_at(times).any()  # a setpoint without enable does not turn the drum
    drive.command(0.0, setpoint_v=6.0, enabled=True)
    rpm = drive.omega_at(times) / RPM_TO_RAD_S
    assert list(rpm) == pytest.approx([0.0, 100.0, 500.0, 600.0, 600.0])
    drive.command(10.0, setpoint_v=6.0, enabled=False)
    rpm = drive.omega_at(np.array([10.0, 11.0, 13.0, 20.0])) / RPM_TO_RAD_S
    assert list(rpm) == pytest.approx([600.0, 400.0, 0.0, 0.0])
    assert drive.setpoint_v == 6.0 and not drive.enabled


def test_drive_clamps_to_its_maximum_and_uses_its_own_scale() -> None:
    drive = DriveModel(DriveParameters(volts_per_rpm=0.005, max_rpm=1000.0), 0.01)
    drive.command(0.0, setpoint_v=10.0, enabled=True)  # 2000 rpm on its scale, clamped
    assert drive.omega_at(np.array([100.0]))[0] == pytest.approx(1000.0 * RPM_TO_RAD_S)


def test_buffer_holds_seconds_of_samples_in_whole_blocks_and_at_least_the_daqmx_default() -> None:
    assert daqmx_default_buffer_size(50) == 1_000
    assert daqmx_default_buffer_size(5_000) == 10_000
    assert daqmx_default_buffer_size(142_857) == 100_000
    assert daqmx_default_buffer_size(1.25e6) == 1_000_000
    # Four seconds at the rig's 10 kS/s, in 500-sample blocks.
    assert buffer_size_for(10_000, 500) == 40_000
    # 4 s of 142 857 S/s is 571 428 samples: up to the next whole 10 000-sample block.
    assert buffer_size_for(142_857, 10_000) == 580_000
    assert buffer_size_for(142_857, 14_286) == 40 * 14_286
    # Slow rates: the DAQmx default (1 000) wins, rounded up to whole 7-sample blocks.
    assert buffer_size_for(10, 7) == 1_001
    assert buffer_size_for(1_000, 300) == 10_200  # the default 10 000, in 34 whole blocks


def test_limits_are_read_from_the_real_device_when_it_can_tell() -> None:
    spec = spec_from_device(make_device())
    assert spec.source == "device"
    assert (
        spec.ai_max_multi_channel_rate_hz == 1.0e6 and spec.ai_max_single_channel_rate_hz == 1.25e6
    )
    assert spec.ao_max_volts == 10.0 and spec.counter_bits == 32
    assert spec.ai_min_rate_hz == pytest.approx(0.00466, rel=1e-3)
    assert spec.ai_voltage_ranges_v == (10.0, 5.0, 0.1)  # the unipolar 0–5 V pair is not ±
    assert spec.ai_physical_channels == USB_6251.ai_physical_channels
    assert spec.n_differential == 8
    assert spec.do_lines == tuple(f"port0/line{i}" for i in range(8))
    assert spec.counters == ("ctr0", "ctr1") and spec.ao_physical_channels == ("ao0", "ao1")


def test_a_field_the_device_cannot_tell_keeps_the_spec_value() -> None:
    import nidaqmx.errors

    device = make_device(ai_max_multi_chan_rate=2.0e6)
    type(device).ai_max_multi_chan_rate = mock.PropertyMock(
        side_effect=nidaqmx.errors.DaqError("property not supported", -200197)
    )
    spec = spec_from_device(device)
    assert spec.source == "device+spec"
    assert spec.ai_max_multi_channel_rate_hz == USB_6251.ai_max_multi_channel_rate_hz
    assert spec.ai_voltage_ranges_v == (10.0, 5.0, 0.1)


def test_an_implausible_answer_keeps_the_spec_value() -> None:
    """A driver that answers with nothing (no channels, a 0 S/s limit, no ranges) must not give
    a card that validates nothing or everything."""
    device = make_device(
        ai_max_multi_chan_rate=0.0,
        ai_max_single_chan_rate=float("nan"),
        ai_voltage_rngs=[0.0, 5.0],
        ao_voltage_rngs=[],
        ci_max_size=0,
        ai_channels=[],
        do_lines=[],
    )
    spec = spec_from_device(device)
    assert spec.source == "device+spec" and spec.product_type == "USB-6251"
    for field in (
        "ai_max_multi_channel_rate_hz",
        "ai_max_single_channel_rate_hz",
        "ai_voltage_ranges_v",
        "ao_max_volts",
        "counter_bits",
        "ai_physical_channels",
        "n_differential",
        "do_lines",
    ):
        assert getattr(spec, field) == getattr(USB_6251, field), field
    assert spec.counters == ("ctr0", "ctr1")


def test_a_different_card_reports_its_own_limits() -> None:
    # A USB-6009-like answer: 8 inputs (4 differential), 48 kS/s, ±10 … ±1 V ranges, 0–5 V AO.
    device = make_device(
        product_type="USB-6009",
        ai_channels=[f"Dev2/ai{i}" for i in range(8)],
        ai_max_single_chan_rate=48_000.0,
        ai_max_multi_chan_rate=48_000.0,
        ai_voltage_rngs=[-20.0, 20.0, -10.0, 10.0, -1.0, 1.0],
        ao_voltage_rngs=[0.0, 5.0],
        ci_max_size=32,
    )
    spec = spec_from_device(device)
    assert (spec.product_type, spec.n_differential, spec.ao_max_volts) == ("USB-6009", 4, 5.0)
    assert spec.ai_voltage_ranges_v == (20.0, 10.0, 1.0)
    assert spec.differential_partner("ai3") == "ai7" and spec.differential_partner("ai4") is None


def test_differential_partner() -> None:
    assert USB_6251.differential_partner("ai3") == "ai11"
    assert USB_6251.differential_partner("ai12") is None
    assert math.isclose(USB_6251.ai_max_multi_channel_rate_hz / 7, 142_857.14, rel_tol=1e-6)


def test_drive_commands_act_from_their_own_time_even_inside_an_evaluated_span() -> None:
    drive = DriveModel(DriveParameters(accel_rpm_per_s=100.0), 0.01)
    drive.command(1.0, setpoint_v=10.0, enabled=True)
    drive.command(2.0, setpoint_v=10.0, enabled=False)  # brake at 300 rpm/s from 100 rpm
    rpm = drive.omega_at(np.array([0.5, 1.0, 1.5, 2.0, 2.2, 3.0])) / RPM_TO_RAD_S
    assert list(rpm) == pytest.approx([0.0, 0.0, 50.0, 100.0, 40.0, 0.0])
    # Pieces before the asked times are forgotten; the answer for later times is unchanged.
    assert drive.omega_at(np.array([2.1]))[0] / RPM_TO_RAD_S == pytest.approx(70.0)


def test_tach_decoder_measures_the_period_between_count_rises() -> None:
    from daq.tach import TachDecoder

    decoder = TachDecoder(1000.0, min_frequency_hz=1.0)
    counts = np.repeat(np.arange(10, dtype=np.uint32), 100)  # a rise every 100 samples: 10 Hz
    hz = decoder.frequency(counts, 0, np.empty(1000))
    assert not hz[:200].any()  # the first rise has no period before it
    assert np.all(hz[200:] == 10.0)
    # No more pulses: held, then 0 Hz once no rise came for 1 / min_frequency (1000 samples).
    hz = decoder.frequency(np.full(1500, 9, dtype=np.uint32), 1000, np.empty(1500))
    assert np.all(hz[:900] == 10.0) and not hz[901:].any()
    # Restarting: a new first rise, then a period again; two pulses in one sample count double.
    counts = np.array([9] * 10 + [10] * 10 + [12] * 10, dtype=np.uint32)
    hz = decoder.frequency(counts, 2500, np.empty(30))
    assert list(hz[[0, 10, 20]]) == [0.0, 0.0, 200.0]


def test_tach_decoder_survives_the_32_bit_rollover() -> None:
    from daq.tach import TachDecoder

    decoder = TachDecoder(1000.0, min_frequency_hz=1.0)
    start = np.array([2**32 - 4] + [2**32 - 3] * 4, dtype=np.uint32)
    decoder.frequency(start, 0, np.empty(5))  # the first rise, at sample 1
    counts = np.array([2**32 - 2, 2**32 - 1, 0, 1], dtype=np.uint32)
    assert list(decoder.frequency(counts, 5, np.empty(4))) == [250.0, 1000.0, 1000.0, 1000.0]


def test_tach_decoder_takes_the_first_latched_count_as_its_baseline() -> None:
    from daq.tach import TachDecoder

    # 37 edges came before the first AI clock edge (the drum turning while the tasks start):
    # not a rise at sample 0, so the first real period is measured from the first real rise.
    decoder = TachDecoder(1000.0, min_frequency_hz=1.0)
    counts = np.array([37] * 50 + [38] * 100 + [39] * 100, dtype=np.uint32)
    hz = decoder.frequency(counts, 0, np.empty(250))
    assert not hz[:150].any()
    assert np.all(hz[150:] == 10.0)
