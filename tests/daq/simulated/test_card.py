"""The simulated USB-6251: blocks like the real card's, physics from sim/, pacing, faults."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from daq import (
    USB_6251,
    AnalogInputChannel,
    Block,
    BlockSource,
    DaqConfigurationError,
    DaqError,
    DaqOverflowError,
    DaqTimeoutError,
    DeviceLostError,
    FaultPlan,
    ManualClock,
    SimulatedCard,
    SimulatedSensors,
    SpeedInput,
    VirtualRig,
    default_true_parameters,
)
from sim import RigParameters
from tests.daq.conftest import rig_config


def _card(**kwargs: object) -> SimulatedCard:
    config = kwargs.pop("config", None) or rig_config()
    kwargs.setdefault("clock", ManualClock())
    return SimulatedCard(config, **kwargs)  # type: ignore[arg-type]


def _spin(card: SimulatedCard, rpm: float = 600.0) -> None:
    card.outputs.set_speed_setpoint_rpm(rpm)
    card.outputs.set_drive_enable(True)


def _read(card: SimulatedCard, n: int) -> list[Block]:
    blocks = []
    for _ in range(n):
        block = card.read_block()
        assert block is not None
        blocks.append(block)
    return blocks


def test_it_is_a_block_source_with_contiguous_blocks_in_volts() -> None:
    card = _card()
    assert isinstance(card, BlockSource)
    assert card.simulated and "simulated NI USB-6251" in card.description
    card.start()
    blocks = _read(card, 5)
    card.stop()
    # 1/20 s blocks: 100 samples at 2 kS/s.
    assert [b.first_index for b in blocks] == [0, 100, 200, 300, 400]
    for block in blocks:
        assert block.channel_names == card.channel_names == rig_config().channel_names
        assert block.volts.shape == (8, 100) and block.volts.dtype == np.float64
        assert block.sample_rate_hz == 2000.0


def test_deterministic_for_a_seed_and_the_same_in_both_pacing_modes() -> None:
    def run(seed: int, realtime: bool) -> np.ndarray:
        card = _card(seed=seed, realtime=realtime)
        _spin(card)
        card.start()
        data = np.hstack([b.volts for b in _read(card, 4)])
        card.stop()
        return data

    first = run(1, True)
    assert np.array_equal(first, run(1, True))
    assert np.array_equal(first, run(1, False))
    assert not np.array_equal(first, run(2, True))


def test_samples_are_16_bit_codes_of_the_configured_range() -> None:
    card = _card()
    card.start()
    block = _read(card, 1)[0]
    card.stop()
    lsb = 5.0 / 32768
    codes = block.volts[:7] / lsb
    assert np.allclose(codes, np.rint(codes), atol=1e-6)


def test_the_virtual_rig_moves_as_the_model_and_its_sensors_say() -> None:
    card = _card(config=rig_config(1000.0), realtime=False)
    _spin(card, 600.0)
    card.start()
    blocks = _read(card, 120)  # 12 s: spin-up (4 s) then steady
    card.stop()
    steady = np.hstack([b.volts for b in blocks[-20:]])
    names = blocks[0].channel_names
    sensors = SimulatedSensors()
    x_mm = steady[names.index("lvdt_x")] * sensors.lvdt_m_per_v * 1e3
    y_mm = steady[names.index("lvdt_y")] * sensors.lvdt_m_per_v * 1e3
    # The paper's rig moves ±4–7 mm at 600 rpm.
    assert 3.0 < (x_mm.max() - x_mm.min()) / 2 < 8.0
    assert 3.0 < (y_mm.max() - y_mm.min()) / 2 < 8.0
    # Spring cells carry the static preload: their mean is the preload over the amplifier scale.
    truth = default_true_parameters()
    for name in ("spring_right", "spring_left"):
        mean_v = steady[names.index(name)].mean()
        expected = truth.spring_preload_n / sensors.spring_cell_n_per_v + sensors.spring_cell_zero_v
        assert mean_v == pytest.approx(expected, rel=0.03)
    # The tach reads 1 pulse per revolution at 600 rpm.
    assert np.median(steady[names.index("speed")]) == pytest.approx(10.0, rel=1e-3)


def test_true_parameters_differ_from_nominal_and_can_be_set() -> None:
    nominal = RigParameters()
    truth = default_true_parameters()
    assert truth.unbalance_radius_m != nominal.unbalance_radius_m
    assert truth.damper_law.c2 == pytest.approx(1.1 * nominal.damper_law.c2)

    def amplitude(parameters: RigParameters | None) -> float:
        card = _card(rig=VirtualRig(true_parameters=parameters), realtime=False)
        _spin(card, 800.0)
        card.start()
        x = np.hstack([b.volts[0] for b in _read(card, 80)][-10:])
        card.stop()
        return float(x.std())  # RMS in volts, noise included

    assert amplitude(nominal) != pytest.approx(amplitude(None), rel=0.01)
    # Without unbalance the tub stays put: only the LVDT's 2 mV noise is left.
    assert amplitude(dataclasses.replace(nominal, unbalance_mass_kg=0.0)) < 0.003


def test_the_drum_turns_only_while_enabled_and_follows_the_setpoint_ramp() -> None:
    monitor = SpeedInput(kind="monitor", name="monitor", physical_channel="ai7")
    card = _card(config=rig_config(1000.0, speed=monitor), realtime=False)
    card.start()
    card.outputs.set_speed_setpoint_rpm(600.0)
    idle = _read(card, 20)  # 1 s in 1/20 s blocks
    assert abs(idle[-1].channel("monitor")).max() < 0.01  # setpoint alone: no motion
    card.outputs.set_drive_enable(True)
    ramp = _read(card, 20)  # 1 s at the default 150 rpm/s
    assert ramp[-1].channel("monitor")[-1] == pytest.approx(1.5, abs=0.02)
    _read(card, 80)  # 4 s
    steady = card.read_block()
    assert steady is not None and steady.channel("monitor").mean() == pytest.approx(6.0, abs=0.01)
    card.outputs.set_drive_enable(False)
    _read(card, 60)  # 3 s, braking at 300 rpm/s
    stopped = card.read_block()
    assert stopped is not None and abs(stopped.channel("monitor")).max() < 0.01
    card.stop()


def test_tach_reads_zero_while_stopped_and_pulse_frequency_when_turning() -> None:
    config = rig_config(1000.0, speed=SpeedInput(kind="tach", pulses_per_rev=4))
    card = _card(config=config, realtime=False)
    card.start()
    assert not _read(card, 3)[-1].channel("speed").any()
    _spin(card, 300.0)
    blocks = _read(card, 80)  # 4 s in 1/20 s blocks
    card.stop()
    assert blocks[-1].channel("speed")[-1] == pytest.approx(20.0, rel=0.01)  # 5 rev/s × 4


def test_unwired_inputs_read_floating_noise_and_bad_wiring_is_refused() -> None:
    config = dataclasses.replace(
        rig_config(), channels=(AnalogInputChannel("spare", "ai9", "rse", 0.1),)
    )
    card = _card(config=config, realtime=False)
    card.start()
    block = _read(card, 1)[0]
    card.stop()
    assert abs(block.channel("spare")).max() < 0.01 and block.channel("spare").std() > 0
    with pytest.raises(DaqConfigurationError, match="ai4 is wired to 'damper_7'"):
        _card(rig=VirtualRig(wiring={"ai4": "damper_7"}))


def test_configuration_is_validated_before_anything_starts() -> None:
    with pytest.raises(DaqConfigurationError, match="aggregate limit"):
        _card(config=rig_config(200_000.0))


def test_realtime_pacing_waits_on_the_clock_until_the_last_sample() -> None:
    clock = ManualClock(100.0)
    card = _card(clock=clock)
    card.start()
    _read(card, 3)  # 3 blocks of 1/20 s: 300 samples at 2 kS/s
    assert clock.now() == pytest.approx(100.0 + 300 / 2000.0)
    card.stop()


def test_a_consumer_that_falls_behind_gets_an_overflow() -> None:
    clock = ManualClock()
    card = _card(clock=clock)
    card.start()
    _read(card, 2)
    clock.advance(card.buffer_size / 2000.0 + 1.0)  # the buffer (10 000 samples) wrapped
    with pytest.raises(DaqOverflowError, match="-200279") as error:
        card.read_block()
    assert error.value.first_lost_index == 200  # after two blocks of 100
    with pytest.raises(DaqOverflowError):  # the task stays in error, as DAQmx's does
        card.read_block()
    assert card.drain() == []
    card.stop()


def test_the_card_says_how_near_a_late_consumer_came_to_an_overflow() -> None:
    clock = ManualClock()
    card = _card(clock=clock)
    card.start()
    _read(card, 2)  # on time: 200 samples at 2 kS/s, none left unread
    assert card.unread_high_water == 0 and card.longest_read_gap_s == 0.0
    clock.advance(1.0)  # the consumer stalls for a second
    _read(card, 1)
    # 1.1 s acquired (2 200 samples), 200 read: 2 000 were waiting in the buffer.
    assert card.unread_high_water == 2000 < card.buffer_size
    assert card.longest_read_gap_s == pytest.approx(1.0)
    _read(card, 30)  # caught up: the marks keep the worst
    assert card.unread_high_water == 2000
    card.stop()


def test_a_read_that_cannot_complete_in_time_times_out() -> None:
    clock = ManualClock()
    card = _card(clock=clock)
    card.start()
    # A block is 0.05 s; a read that may wait only 0.02 s for it times out.
    with pytest.raises(DaqTimeoutError, match=r"no block within 0\.02 s"):
        card.read_block(timeout_s=0.02)
    assert clock.now() == pytest.approx(0.02)
    assert card.read_block(timeout_s=1.0) is not None  # the same block, later
    card.stop()


def test_finite_run_stops_on_exactly_the_count() -> None:
    card = _card(config=rig_config(samples_per_channel=1050), realtime=False)
    card.start()
    blocks = []
    while (block := card.read_block()) is not None:
        blocks.append(block)
    card.stop()
    assert [b.n_samples for b in blocks] == [100] * 10 + [50]
    assert blocks[-1].end_index == 1050


def test_drain_returns_what_was_acquired_but_not_read_then_stop_is_safe() -> None:
    clock = ManualClock()
    card = _card(clock=clock)
    _spin(card)
    card.start()
    _read(card, 2)
    clock.advance(0.27)  # 540 samples acquired since block 2 ended
    drained = card.drain()
    assert [(b.first_index, b.n_samples) for b in drained] == [
        (200, 100),
        (300, 100),
        (400, 100),
        (500, 100),
        (600, 100),
        (700, 40),
    ]
    # Asked again as the clock runs on: a drain takes what was acquired when it began, so a
    # caller draining until empty gets there.
    clock.advance(0.5)
    assert card.drain() == []
    card.stop()
    assert card.outputs.setpoint_v == 0.0 and not card.outputs.enabled
    card.stop()  # twice is fine


def test_stop_drains_by_itself_and_keeps_the_blocks_for_drain() -> None:
    clock = ManualClock()
    card = _card(clock=clock)
    card.start()
    _read(card, 1)
    clock.advance(0.1)  # two more blocks of 100 samples acquired
    card.stop()
    assert [b.first_index for b in card.drain()] == [100, 200]
    assert card.drain() == []
    with pytest.raises(RuntimeError, match="stopped"):
        card.read_block()


def test_no_drain_as_fast_as_possible_and_lifecycle_errors() -> None:
    card = _card(realtime=False)
    with pytest.raises(RuntimeError, match="configured"):
        card.read_block()
    card.start()
    with pytest.raises(RuntimeError, match="running"):
        card.start()
    _read(card, 1)
    assert card.drain() == []
    card.stop()


@pytest.mark.parametrize(
    ("faults", "error", "message"),
    [
        (FaultPlan(overflow_after_samples=350), DaqOverflowError, "injected"),
        (FaultPlan(device_lost_after_samples=350), DeviceLostError, "lost at sample 300"),
        (FaultPlan(stall_after_samples=350), DaqTimeoutError, "stalled at sample 300"),
    ],
)
def test_injected_faults_strike_after_the_given_samples(
    faults: FaultPlan, error: type[DaqError], message: str
) -> None:
    clock = ManualClock()
    card = _card(faults=faults, clock=clock)
    _spin(card)
    card.start()
    assert [b.end_index for b in _read(card, 3)] == [100, 200, 300]
    with pytest.raises(error, match=message):
        card.read_block(timeout_s=0.5)
    if error is DaqOverflowError:
        with pytest.raises(DaqOverflowError) as again:
            card.read_block()
        assert again.value.first_lost_index == 300
    if error is DeviceLostError:
        with pytest.raises(DeviceLostError):
            card.outputs.set_drive_enable(True)
    if error is DaqTimeoutError:
        assert clock.now() == pytest.approx(0.15 + 0.5)
    card.stop()  # safe after every fault
    assert card.outputs.setpoint_v == 0.0 and not card.outputs.enabled


def test_outputs_check_their_range_and_configuration() -> None:
    card = _card()
    with pytest.raises(DaqConfigurationError, match="1200 rpm is 12 V, outside 0–10 V"):
        card.outputs.set_speed_setpoint_rpm(1200.0)
    with pytest.raises(DaqConfigurationError, match="outside"):
        card.outputs.set_speed_setpoint_rpm(-1.0)
    bare = _card(config=dataclasses.replace(rig_config(), speed_setpoint=None, drive_enable=None))
    with pytest.raises(DaqConfigurationError, match="no AO speed setpoint"):
        bare.outputs.set_speed_setpoint_rpm(100.0)
    with pytest.raises(DaqConfigurationError, match="no DO enable line"):
        bare.outputs.set_drive_enable(True)
    bare.outputs.safe_state()


def test_the_aggregate_limit_configuration_runs() -> None:
    config = rig_config(142_857.0)
    card = _card(config=config, realtime=False)
    assert card.spec is USB_6251
    card.start()
    blocks = _read(card, 3)
    card.stop()
    assert [b.n_samples for b in blocks] == [7143] * 3  # 1/20 s, under the 10 000 cap
    assert math.isclose(blocks[-1].start_time_s, 2 * 7143 / 142_857.0)


def test_in_real_time_an_output_acts_at_the_moment_it_is_written() -> None:
    monitor = SpeedInput(kind="monitor", name="monitor", physical_channel="ai7")
    clock = ManualClock()
    card = _card(config=rig_config(1000.0, speed=monitor), clock=clock)
    card.start()
    card.outputs.set_speed_setpoint_rpm(600.0)
    _read(card, 4)  # 0.2 s in blocks of 50 samples
    clock.advance(0.025)
    card.outputs.set_drive_enable(True)  # at 0.225 s, in the middle of the next block
    block = card.read_block()
    assert block is not None
    speed = block.channel("monitor")
    assert abs(speed[:25]).max() < 0.01  # before the write, at rest
    # From 0.225 s on, ramping at 150 rpm/s: 0.01 V/rpm × 150 rpm/s × 0.024 s at the block end.
    assert speed[-1] == pytest.approx(0.01 * 150 * 0.024, abs=0.005)
    card.stop()


def test_outputs_are_closed_after_stop_but_safe_state_still_works() -> None:
    card = _card()
    card.start()
    card.stop()
    with pytest.raises(DaqError, match="outputs are closed"):
        card.outputs.set_drive_enable(True)
    card.outputs.safe_state()


@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(
    rate=st.sampled_from([500.0, 1000.0, 3000.0]),
    block=st.integers(1, 700),
    total=st.integers(1, 3000),
)
def test_blocks_are_contiguous_and_a_finite_run_is_exact(
    rate: float, block: int, total: int
) -> None:
    config = rig_config(rate, block_size=block, samples_per_channel=total)
    card = SimulatedCard(config, clock=ManualClock(), realtime=True)
    card.start()
    expected = 0
    while (got := card.read_block(timeout_s=10.0)) is not None:
        assert got.first_index == expected and 0 < got.n_samples <= block
        expected = got.end_index
    card.stop()
    assert expected == total


def test_at_rest_each_input_reads_its_zero_offset_plus_its_noise() -> None:
    sensors = SimulatedSensors()
    still = dataclasses.replace(default_true_parameters(), unbalance_mass_kg=0.0)
    card = _card(rig=VirtualRig(true_parameters=still, sensors=sensors), realtime=False)
    card.start()
    data = np.hstack([b.volts for b in _read(card, 20)])  # 4000 samples a channel
    card.stop()
    names = card.channel_names
    preload_v = still.spring_preload_n / sensors.spring_cell_n_per_v + sensors.spring_cell_zero_v
    expected = {
        "lvdt_x": (0.0, sensors.lvdt_noise_v),
        "lvdt_y": (0.0, sensors.lvdt_noise_v),
        "spring_right": (preload_v, sensors.load_cell_noise_v),
        "spring_left": (preload_v, sensors.load_cell_noise_v),
        "damper_0": (sensors.damper_cell_zero_v, sensors.load_cell_noise_v),
        "damper_1": (sensors.damper_cell_zero_v, sensors.load_cell_noise_v),
        "damper_2": (sensors.damper_cell_zero_v, sensors.load_cell_noise_v),
    }
    for name, (mean_v, noise_v) in expected.items():
        row = data[names.index(name)]
        # 4000 samples: the mean within 4 standard errors, the std within 5 %.
        assert row.mean() == pytest.approx(mean_v, abs=4 * noise_v / math.sqrt(row.size)), name
        assert row.std() == pytest.approx(noise_v, rel=0.05), name
    assert not data[names.index("speed")].any()  # the drum does not turn


def test_an_input_beyond_its_range_reads_the_end_code() -> None:
    # The spring cell's preload (≈ 1.6 V) on the ±1 V range: every sample is the top code.
    channels = (
        AnalogInputChannel("spring_right", "ai2", "differential", 1.0),
        AnalogInputChannel("lvdt_x", "ai0", "differential", 0.5),
    )
    card = _card(config=dataclasses.replace(rig_config(), channels=channels), realtime=False)
    _spin(card, 600.0)
    card.start()
    data = np.hstack([b.volts for b in _read(card, 60)][-10:])
    card.stop()
    assert np.all(data[0] == 1.0 - 1.0 / 32768)
    # The LVDT swings ±1 V at 600 rpm; on ±0.5 V it clips at both ends of the code range.
    assert data[1].max() == 0.5 - 0.5 / 32768 and data[1].min() == -0.5


def test_the_lvdt_clips_at_the_end_of_its_stroke() -> None:
    # A ±2 mm stroke (±0.4 V) against the ±5 mm orbit at 600 rpm; read on ±10 V, so the flat
    # tops are the transducer's, not the ADC's.
    sensors = SimulatedSensors(lvdt_stroke_m=0.002)
    channels = (AnalogInputChannel("lvdt_x", "ai0", "differential", 10.0),)
    config = dataclasses.replace(rig_config(), channels=channels)
    card = _card(config=config, rig=VirtualRig(sensors=sensors), realtime=False)
    _spin(card, 600.0)
    card.start()
    x = np.hstack([b.channel("lvdt_x") for b in _read(card, 60)][-10:])
    card.stop()
    noise = 5 * sensors.lvdt_noise_v
    assert 0.4 - noise < x.max() < 0.4 + noise and -0.4 - noise < x.min() < -0.4 + noise
    assert np.mean(np.abs(x) > 0.4 - noise) > 0.2  # flat tops: much of each turn at the stops
