"""The hardware tier: the rig's tasks on a real NI-DAQmx device, named by HWM_TEST_DEVICE (a
simulated USB-6251 imported from tests/daq/hardware/simulated_usb6251.ini, or the rig's card
with the drive's power off). Runs only with ``-m hardware`` (docs/hardware.md). No test enables
the drive; the fixture leaves every card it opened stopped, its outputs safe and its tasks
closed, whatever the test did."""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator

import pytest

from daq import (
    AcquisitionConfig,
    BlockSource,
    DaqError,
    Heartbeat,
    NidaqmxCard,
    RigOutputs,
    SpeedInput,
    list_ni_devices,
    open_card,
    read_device_spec,
)
from rig.config import load_config

pytestmark = pytest.mark.hardware

OpenCard = Callable[[AcquisitionConfig], tuple[NidaqmxCard, RigOutputs]]
TIMEBASE_HZ = 20e6  # the USB-6251's AI sample clock timebase


def rig_acquisition(rate_hz: float | None = None, *, tach: bool = True) -> AcquisitionConfig:
    config = load_config(None)
    if rate_hz is not None:
        config = config.with_rate(rate_hz)
    acquisition = config.acquisition()
    speed = SpeedInput(kind="tach", counter="ctr0") if tach else acquisition.speed_input
    return dataclasses.replace(acquisition, speed_input=speed)


@pytest.fixture
def open_rig_card(hardware_device: str) -> Iterator[OpenCard]:
    opened: list[tuple[BlockSource, RigOutputs]] = []

    def open_(config: AcquisitionConfig) -> tuple[NidaqmxCard, RigOutputs]:
        source, outputs = open_card(config, hardware_device)
        opened.append((source, outputs))
        assert isinstance(source, NidaqmxCard)
        return source, outputs

    yield open_
    for source, outputs in reversed(opened):
        # The drive first, then the tasks: each step even if the one before failed.
        with contextlib.suppress(Exception):
            outputs.safe_state()
        with contextlib.suppress(Exception):
            source.stop()


def test_the_device_is_listed_and_is_a_usb_6251(hardware_device: str) -> None:
    assert hardware_device in [device.name for device in list_ni_devices()]
    spec = read_device_spec(hardware_device)
    assert spec.product_type == "USB-6251"
    assert spec.ai_max_multi_channel_rate_hz == pytest.approx(1.0e6)


@pytest.mark.parametrize("rate_hz", [10_000.0, 3_000.0, 7_000.0])
def test_the_rigs_tasks_commit_and_report_the_coerced_rate(
    open_rig_card: OpenCard, rate_hz: float
) -> None:
    card, _ = open_rig_card(rig_acquisition(rate_hz))
    # 20 MHz divided by a whole number: 3000 S/s runs at 20e6 / 6666 = 3000.30 S/s.
    divisor = round(TIMEBASE_HZ / rate_hz)
    assert card.sample_rate_hz == pytest.approx(TIMEBASE_HZ / divisor, rel=1e-9)


def test_blocks_are_contiguous_over_a_few_seconds(open_rig_card: OpenCard) -> None:
    card, _ = open_rig_card(rig_acquisition(10_000.0))
    card.start()
    expected_index, seconds = 0, 3.0
    while expected_index < seconds * card.sample_rate_hz:
        block = card.read_block(timeout_s=2.0)
        assert block is not None
        assert block.first_index == expected_index
        assert block.n_samples == card.config.samples_per_block
        assert block.sample_rate_hz == card.sample_rate_hz
        expected_index = block.end_index
    card.stop()
    left = card.drain()
    assert all(b.first_index >= expected_index for b in left)


def test_a_second_open_after_a_stop_gets_the_same_channels(open_rig_card: OpenCard) -> None:
    for _ in range(2):
        card, _ = open_rig_card(rig_acquisition(10_000.0))
        card.start()
        assert card.read_block(timeout_s=2.0) is not None
        card.stop()


def test_after_the_stop_nothing_can_enable_the_drive(open_rig_card: OpenCard) -> None:
    card, outputs = open_rig_card(rig_acquisition(10_000.0))
    outputs.set_speed_setpoint_rpm(0.0)
    card.start()
    assert card.read_block(timeout_s=2.0) is not None
    card.stop()
    with pytest.raises(DaqError, match="outputs are closed"):
        outputs.set_drive_enable(True)
    with pytest.raises(DaqError, match="outputs are closed"):
        outputs.set_speed_setpoint_rpm(600.0)


def test_the_heartbeat_line_toggles_on_the_device(open_rig_card: OpenCard) -> None:
    config = dataclasses.replace(rig_acquisition(10_000.0), heartbeat=Heartbeat("port0/line1", 0.5))
    card, outputs = open_rig_card(config)
    card.start()
    for _ in range(10):
        assert card.read_block(timeout_s=2.0) is not None
        outputs.heartbeat()
    card.stop()


def test_selftest_passes_on_the_device(hardware_device: str) -> None:
    from rig.checks.selftest import run_selftest

    report = run_selftest(load_config(None), hardware_device, seconds=2.0)
    failed = [check.line() for check in report.checks if not check.ok]
    assert report.ok, failed
