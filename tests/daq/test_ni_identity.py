"""Which NI device a run opens: the rig file's product checked against DAQmx's product type, a
pinned serial against the card's, and a device NI MAX simulates recorded as simulated. Every
nidaqmx object is an autospec of the real class (``nidaqmx.system.Device``, ``System``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from unittest import mock

import nidaqmx.system
import pytest

from daq import USB_6251, DaqConfigurationError, Heartbeat, NidaqmxCard, open_card
from daq.ni_driver import NiDeviceInfo, read_device_identity
from recordings import Recording
from tests.cli_support import run_cli
from tests.daq.conftest import rig_config
from tests.daq.fake_nidaqmx import (
    DEVICE,
    FakeDriver,
    daq_error,
    device_at_rest,
    fake_driver,
    make_device,
)


@contextmanager
def _device(**answers: Any) -> Iterator[tuple[FakeDriver, Any]]:
    """The fake driver with one device, DEVICE, answering ``answers`` (product_type, serial_num,
    is_simulated) on top of a USB-6251's."""
    product = answers.pop("product_type", "USB-6251")
    device = make_device(product_type=product)
    for name, value in answers.items():
        setattr(device, name, value)
    system = mock.create_autospec(nidaqmx.system.System, instance=True, spec_set=True)
    system.devices = mock.create_autospec(
        nidaqmx.system._collections.device_collection.DeviceCollection,
        instance=True,
        spec_set=True,
    )
    system.devices.device_names = [DEVICE]
    with (
        fake_driver() as driver,
        mock.patch.object(nidaqmx.system.System, "local", return_value=system),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=device),
    ):
        yield driver, device


def test_a_device_of_another_product_is_refused_naming_both() -> None:
    with _device(product_type="USB-6009") as (driver, _), pytest.raises(DaqConfigurationError) as e:
        open_card(rig_config(heartbeat=Heartbeat("port0/line1", 0.5)), DEVICE)
    assert str(e.value) == (
        f"device.product: {DEVICE} is a USB-6009, not the USB-6251 the rig file names"
    )
    assert "\n" not in str(e.value)
    assert driver.tasks == {}  # refused before any task was created


def test_a_pinned_serial_must_be_the_cards() -> None:
    pinned = dataclasses.replace(
        rig_config(heartbeat=Heartbeat("port0/line1", 0.5)), serial_number=0x1A2B3D
    )
    with _device() as (driver, _):
        with pytest.raises(DaqConfigurationError) as error:
            open_card(pinned, DEVICE)
        assert str(error.value) == (
            f"device.serial: {DEVICE} has serial 1A2B3C, not the pinned 1A2B3D"
        )
        assert driver.tasks == {}
        source, _ = open_card(dataclasses.replace(pinned, serial_number=0x1A2B3C), DEVICE)
        source.stop()


def test_a_device_that_cannot_tell_its_serial_is_refused_when_one_is_pinned() -> None:
    pinned = dataclasses.replace(
        rig_config(heartbeat=Heartbeat("port0/line1", 0.5)), serial_number=0x1A2B3C
    )
    with _device() as (_, device):
        # DAQmx answers a property the device does not support with an error.
        unsupported = daq_error(-200197, "Property not supported")
        type(device).serial_num = mock.PropertyMock(side_effect=unsupported)
        assert read_device_identity(DEVICE).serial_number is None
        with pytest.raises(DaqConfigurationError, match="has serial unknown, not the pinned"):
            open_card(pinned, DEVICE)


def test_a_device_ni_max_simulates_is_a_simulated_source_with_its_serial() -> None:
    with _device(is_simulated=True) as _:
        source, _ = open_card(rig_config(heartbeat=Heartbeat("port0/line1", 0.5)), DEVICE)
        try:
            assert isinstance(source, NidaqmxCard)
            assert source.simulated is True
            assert source.description.startswith(
                f"NI USB-6251 {DEVICE}, serial 1A2B3C, DAQmx-simulated (nidaqmx"
            )
        finally:
            source.stop()


def test_a_real_device_is_not_simulated_and_says_its_serial() -> None:
    with _device() as _:
        source, _ = open_card(rig_config(heartbeat=Heartbeat("port0/line1", 0.5)), DEVICE)
        try:
            assert source.simulated is False
            assert f"USB-6251 {DEVICE}, serial 1A2B3C (nidaqmx" in source.description
        finally:
            source.stop()


def test_the_identity_of_a_device_the_driver_does_not_list_is_refused() -> None:
    with _device() as _, pytest.raises(DaqConfigurationError, match="no NI device named 'Dev9'"):
        read_device_identity("Dev9")


def test_a_card_made_without_an_identity_reads_it_from_the_driver() -> None:
    with _device(is_simulated=True) as _:
        card = NidaqmxCard(rig_config(heartbeat=Heartbeat("port0/line1", 0.5)), DEVICE, USB_6251)
        try:
            assert card.identity == NiDeviceInfo(DEVICE, "USB-6251", 0x1A2B3C, True)
            assert card.simulated
        finally:
            card.stop()


def test_hwm_acquire_refuses_a_device_of_another_product_in_one_line_with_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "run.h5"
    with _device(product_type="PCIe-6321") as (driver, _):
        code, stdout, stderr = run_cli(
            capsys, "acquire", "--device", DEVICE, "--seconds", "1", "--out", str(out)
        )
    assert code == 2 and stdout == ""
    assert stderr.strip().splitlines() == [
        f"hwm acquire: error: device.product: {DEVICE} is a PCIe-6321, not the USB-6251 the rig "
        "file names"
    ]
    assert driver.tasks == {} and not out.exists()


def test_a_recording_from_a_device_ni_max_simulates_is_marked_simulated_with_its_serial(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "run.h5"
    with device_at_rest(monkeypatch, is_simulated=True):
        code, _, stderr = run_cli(
            capsys, "acquire", "--device", DEVICE, "--seconds", "0.5", "--out", str(out)
        )
    assert code == 0, stderr
    with Recording.open(out) as recording:
        assert recording.metadata.simulated is True
        assert recording.metadata.source.startswith(
            f"NI USB-6251 {DEVICE}, serial 1A2B3C, DAQmx-simulated (nidaqmx"
        )
