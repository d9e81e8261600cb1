"""The heartbeat: a DO line toggled once per processed block feeds a missing-pulse relay in the
drive's enable circuit. The simulated rig models the relay, so the drive is seen to stop when
the pulses stop although the enable line is still high; the real card toggles its own DO task."""

from __future__ import annotations

import dataclasses
from typing import Any
from unittest import mock

import numpy as np
import pytest

from daq import (
    USB_6251,
    DaqConfigurationError,
    Heartbeat,
    ManualClock,
    NidaqmxCard,
    SimulatedCard,
    SpeedInput,
    validate,
)
from tests.daq.conftest import rig_config
from tests.daq.fake_nidaqmx import IDENTITY, FakeDriver, fake_driver

RATE = 2000.0
BLOCK = 200  # 0.1 s
MONITOR = SpeedInput(kind="monitor", physical_channel="ai7", volts_per_rpm=0.01)
BEAT = Heartbeat("port0/line1", 0.5)


def _card(heartbeat: Heartbeat | None = BEAT) -> SimulatedCard:
    config = dataclasses.replace(
        rig_config(RATE, speed=MONITOR, block_size=BLOCK), heartbeat=heartbeat
    )
    card = SimulatedCard(config, clock=ManualClock(), realtime=False)
    card.outputs.set_speed_setpoint_rpm(600.0)
    card.outputs.set_drive_enable(True)
    card.start()
    return card


def _run(card: SimulatedCard, seconds: float, *, beating: bool) -> np.ndarray:
    """The drive's speed monitor (rpm) over ``seconds``, beating once per block or not."""
    rpm = []
    for _ in range(round(seconds * RATE / BLOCK)):
        block = card.read_block()
        assert block is not None
        rpm.append(block.channel("speed") / 0.01)  # the drive's monitor: 10 mV/rpm
        if beating:
            card.outputs.heartbeat()
    return np.hstack(rpm)


def test_the_drive_runs_while_the_heartbeat_beats_and_stops_when_it_stops() -> None:
    card = _card()
    running = _run(card, 8.0, beating=True)
    assert card.signals.relay_closed
    assert abs(np.median(running[-2000:]) - 600.0) < 5.0  # at speed after the ramp
    # The program hangs (no more blocks processed), the card still acquires: the relay opens
    # 0.5 s after the last pulse and the drive brakes, although the enable line stays high.
    stopped = _run(card, 8.0, beating=False)
    assert card.outputs.enabled is True and not card.signals.relay_closed
    assert np.median(stopped[:BLOCK]) > 590.0  # within the relay's timeout: still driving
    assert abs(np.median(stopped[-2000:])) < 5.0  # stopped
    # Pulses again: the relay closes and the drive, still enabled, runs up once more.
    again = _run(card, 8.0, beating=True)
    assert card.signals.relay_closed and np.median(again[-2000:]) > 590.0
    card.stop()


def test_with_a_heartbeat_configured_the_drive_never_starts_without_pulses() -> None:
    card = _card()
    assert abs(np.median(_run(card, 5.0, beating=False))) < 5.0
    assert card.outputs.heartbeats == 0
    card.stop()


def test_without_a_heartbeat_the_enable_drives_directly_and_beats_do_nothing() -> None:
    card = _card(heartbeat=None)
    speed = _run(card, 8.0, beating=True)
    assert abs(np.median(speed[-2000:]) - 600.0) < 5.0 and card.outputs.heartbeats == 0
    card.stop()


@pytest.mark.parametrize(
    ("heartbeat", "message"),
    [
        (Heartbeat("port3/line0"), "heartbeat: line port3/line0 does not exist on a USB-6251"),
        (Heartbeat("port0/line0"), "heartbeat: line port0/line0 is the drive_enable line"),
        # Three 0.1 s blocks: a relay that opens sooner would stop the drive in normal running.
        (
            Heartbeat("port0/line1", 0.25),
            "relay_timeout_s 0.25 s must be at least three block "
            "periods (0.3 s at 200 samples per block and 2000 S/s)",
        ),
    ],
)
def test_a_heartbeat_the_card_or_the_relay_cannot_serve_is_refused(
    heartbeat: Heartbeat, message: str
) -> None:
    config = dataclasses.replace(rig_config(RATE, block_size=BLOCK), heartbeat=heartbeat)
    with pytest.raises(DaqConfigurationError) as error:
        validate(config, USB_6251)
    assert message in str(error.value)


@pytest.fixture
def driver() -> Any:
    with fake_driver() as fake:
        yield fake


def test_the_real_card_toggles_its_own_committed_do_line(driver: FakeDriver) -> None:
    config = dataclasses.replace(
        rig_config(RATE, block_size=BLOCK), heartbeat=Heartbeat("port0/line1", 0.5)
    )
    card = NidaqmxCard(config, "_NoSuchDev", USB_6251, identity=IDENTITY)
    (beat_task,) = [
        t
        for _, t in driver.created
        if t.do_channels.add_do_chan.call_args
        == mock.call("_NoSuchDev/port0/line1", line_grouping=mock.ANY)
    ]
    assert beat_task.control.call_count == 1  # committed with the others
    writes = driver.digital_writer.return_value.write_one_sample_one_line
    writes.reset_mock()
    for _ in range(4):
        card.outputs.heartbeat()
    assert [c.args for c in writes.call_args_list] == [(True,), (False,), (True,), (False,)]
    card.outputs.heartbeat()
    writes.reset_mock()
    card.stop()
    # The safe state: enable low, and the heartbeat low too (its pulses stop).
    assert [c.args for c in writes.call_args_list] == [(False,), (False,)]
    beat_task.close.assert_called_once_with()
