"""Loopback outputs: on the simulated card its virtual rig carries the loopback wires (a pulse
output into the tach counter, an AO into an AI); on the real card, nidaqmx tasks."""

from __future__ import annotations

import dataclasses
from typing import Any
from unittest import mock

import nidaqmx.constants as c
import numpy as np
import pytest

from daq import DaqConfigurationError, ManualClock, SimulatedCard, SpeedInput, VirtualRig
from daq.ni_card import NidaqmxLoopback
from daq.simulated.virtual_rig import DEFAULT_WIRING
from tests.daq.conftest import rig_config
from tests.daq.fake_nidaqmx import FakeDriver, fake_driver

LOOPED = {**DEFAULT_WIRING, "ai7": "ao1", "ctr0": "ctr1"}


def _card(wiring: dict[str, str] = LOOPED, rate: float = 10_000.0) -> SimulatedCard:
    config = dataclasses.replace(
        rig_config(rate, speed=SpeedInput(kind="tach", counter="ctr0"), block_size=1000),
        channels=(
            *rig_config().channels,
            dataclasses.replace(rig_config().channels[0], name="spare", physical_channel="ai7"),
        ),
    )
    return SimulatedCard(config, rig=VirtualRig(wiring=wiring), clock=ManualClock(), realtime=False)


def _read(card: SimulatedCard, blocks: int) -> np.ndarray:
    return np.hstack([card.read_block().volts for _ in range(blocks)])  # type: ignore[union-attr]


@pytest.mark.parametrize(("frequency_hz", "expected_hz"), [(100.0, 100.0), (50.0, 50.0)])
def test_a_pulse_train_wired_into_the_tach_counter_reads_its_frequency(
    frequency_hz: float, expected_hz: float
) -> None:
    card = _card()
    loop = card.loopback()
    # 80 MHz over whole ticks: 100 Hz and 50 Hz are exact.
    assert loop.start_pulse_train("ctr1", frequency_hz) == expected_hz
    card.start()
    tach = _read(card, 3)[-1]
    settled = tach[int(2 * 10_000 / frequency_hz) :]  # after the first two pulses
    assert np.all(settled == expected_hz)
    loop.close()
    # Stopped: held, then 0 Hz once no pulse came for 1 / min_frequency (1 s).
    assert not _read(card, 12)[-1][-1000:].any()
    card.stop()


def test_the_generated_frequency_is_whole_ticks_of_the_counter_timebase() -> None:
    loop = _card().loopback()
    # 80 MHz / 123 Hz = 650 406.5 ticks: 650 407 ticks, 122.99991 Hz.
    assert loop.start_pulse_train("ctr1", 123.0) == pytest.approx(80e6 / 650_407, rel=1e-12)


def test_an_ao_wired_into_an_ai_reads_its_volts_and_nothing_unwired_does() -> None:
    card = _card()
    loop = card.loopback()
    loop.write_voltage("ao1", 2.5)
    loop.start_pulse_train("ctr1", 100.0)
    card.start()
    data = _read(card, 2)
    assert abs(data[7].mean() - 2.5) < 1e-3
    loop.close()
    assert abs(_read(card, 1)[7].mean()) < 1e-3  # back to 0 V
    card.stop()
    unwired = _card(wiring=dict(DEFAULT_WIRING))
    loop = unwired.loopback()
    loop.write_voltage("ao1", 2.5)
    loop.start_pulse_train("ctr1", 100.0)
    unwired.start()
    data = _read(unwired, 2)
    # ai7 is the speed monitor (0 V with the drive off) and ctr0 the drum's tach (not turning).
    assert abs(data[7].mean()) < 1e-3 and not data[-1].any()
    unwired.stop()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda loop: loop.start_pulse_train("ctr5", 100.0), "ctr5 is not a counter"),
        (lambda loop: loop.start_pulse_train("ctr1", 0.0), "out of range"),
        (lambda loop: loop.write_voltage("ao3", 1.0), "ao3 is not an analog output"),
        (lambda loop: loop.write_voltage("ao1", 10.5), "outside ±10 V"),
    ],
)
def test_the_simulated_loopback_refuses_what_the_card_cannot_do(call: Any, message: str) -> None:
    with pytest.raises(DaqConfigurationError, match=message):
        call(_card().loopback())


@pytest.fixture
def driver() -> Any:
    with fake_driver() as fake:
        yield fake


def test_the_real_loopback_uses_a_committed_pulse_task_and_an_ao_task(driver: FakeDriver) -> None:
    loop = NidaqmxLoopback("Dev1")
    driver.channels.clear()
    generated = loop.start_pulse_train("ctr1", 100.0)
    assert loop.start_pulse_train("ctr0", 123.0) == pytest.approx(80e6 / 650_407, rel=1e-12)
    co = driver.task("co")
    co.co_channels.add_co_pulse_chan_freq.assert_called_once_with(
        "Dev1/ctr1",
        units=c.FrequencyUnits.HZ,
        idle_state=c.Level.LOW,
        initial_delay=0.0,
        freq=100.0,
        duty_cycle=0.5,
    )
    co.timing.cfg_implicit_timing.assert_called_once_with(sample_mode=c.AcquisitionType.CONTINUOUS)
    names = [n for n, *_ in driver.manager.mock_calls if n.startswith("co.")]
    assert names == ["co.control", "co.start"]  # committed, then started
    assert generated == 100.0  # read back from the committed channel: 800 000 ticks of 80 MHz
    loop.write_voltage("ao1", 2.5)
    driver.task("ao").ao_channels.add_ao_voltage_chan.assert_called_once_with(
        "Dev1/ao1", min_val=-10.0, max_val=10.0, units=c.VoltageUnits.VOLTS
    )
    writes = driver.analog_writer.return_value.write_one_sample
    assert writes.call_args == mock.call(2.5)
    loop.close()
    assert writes.call_args == mock.call(0.0)  # back to 0 V before release
    driver.task("ao").close.assert_called_once_with()
    for _, task in driver.created:
        task.close.assert_called_once_with()
    co.stop.assert_called_once_with()
