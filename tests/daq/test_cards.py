"""open_card hides which card the session has; `hwm devices`; nidaqmx stays in one lazy module."""

from __future__ import annotations

import dataclasses
import json
import pathlib
import re
import subprocess
import sys

import pytest

from daq import (
    DaqConfigurationError,
    DeviceLostError,
    DriverMissingError,
    FaultPlan,
    ManualClock,
    SimulatedCard,
    VirtualRig,
    list_devices,
    open_card,
)
from rig.cli.main import main
from sim import RigParameters
from tests.conftest import DriverGuard
from tests.daq.conftest import rig_config

DAQ = pathlib.Path(__file__).resolve().parents[2] / "daq"


def test_open_card_gives_the_simulated_card_and_its_outputs() -> None:
    truth = RigParameters(unbalance_radius_m=0.3)
    source, outputs = open_card(
        rig_config(),
        "sim",
        clock=ManualClock(),
        realtime=False,
        seed=3,
        true_parameters=truth,
        faults=FaultPlan(device_lost_after_samples=150),  # in the second 100-sample block
    )
    assert isinstance(source, SimulatedCard) and outputs is source.outputs
    assert source.rig.parameters() is truth and source.seed == 3 and not source.realtime
    source.start()
    assert source.read_block() is not None
    with pytest.raises(DeviceLostError):
        source.read_block()
    source.stop()


def test_open_card_uses_the_configured_device_and_rig() -> None:
    rig = VirtualRig(wiring={"ai0": "lvdt_y"})
    source, _ = open_card(dataclasses.replace(rig_config(), device="sim"), rig=rig)
    assert isinstance(source, SimulatedCard) and source.rig is rig


def test_open_card_validates_first() -> None:
    with pytest.raises(DaqConfigurationError, match="aggregate"):
        open_card(rig_config(150_000.0), "sim")


def test_open_card_on_a_real_device_without_the_driver() -> None:
    with pytest.raises(DriverMissingError, match="simulated card"):
        open_card(rig_config(), "Dev1")


def test_list_devices_says_why_there_are_no_ni_devices() -> None:
    listing = list_devices()
    assert listing.ni_devices == ()
    assert listing.driver_message is not None and "NI-DAQmx" in listing.driver_message
    assert listing.simulated[0] == "sim" and listing.simulated[1].product_type == "USB-6251"


def test_hwm_devices(capsys: pytest.CaptureFixture[str], missing_driver: DriverGuard) -> None:
    assert main(["devices"]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0] == "NI devices: none"
    assert lines[1] == "  The NI-DAQmx driver is not installed. Get it from"
    assert "`python -m nidaqmx installdriver`" in text and "ni.com" in text
    assert all(len(line) <= 100 for line in lines)
    assert "  sim: simulated NI USB-6251 on the virtual rig (--device sim)" in lines
    assert (
        "    AI        16 single-ended / 8 differential (ai0–ai7, negatives ai8–ai15), 16-bit"
        in lines
    )
    assert "    ranges    ±10, ±5, ±2, ±1, ±0.5, ±0.2, ±0.1 V" in lines
    assert (
        "    rate      1.25 MS/s on one channel, 1.00 MS/s aggregate (142,857 S/s each on 7 "
        "channels)" in lines
    )
    assert "    counters  ctr0, ctr1 (32-bit)" in lines
    assert main(["devices", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ni_devices"] == [] and "installdriver" in report["driver_message"]
    assert report["driver_message"].startswith("the NI-DAQmx driver is not installed")
    assert report["simulated"]["ai_max_multi_channel_rate_hz"] == 1e6
    assert report["simulated"]["ai_voltage_ranges_v"][0] == 10.0
    assert missing_driver.attempts  # the real package asked for the driver and found none


def test_nidaqmx_is_imported_in_one_module_only_and_lazily() -> None:
    importers = sorted(
        path.name
        for path in DAQ.glob("*.py")
        if re.search(r"^\s*(import|from)\s+nidaqmx", path.read_text(), re.MULTILINE)
    )
    assert importers == ["ni_card.py"]
    top_level = re.findall(r"^(?:import|from) nidaqmx", (DAQ / "ni_card.py").read_text(), re.M)
    assert top_level == []
    probe = (
        "import sys, daq, rig.cli.main; from daq import open_card, list_devices; "
        "rig.cli.main.build_parser(); print('nidaqmx' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=DAQ.parent
    )
    assert out.stdout.strip() == "False"


def test_hwm_devices_lists_ni_devices_when_the_driver_has_some(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from unittest import mock

    from daq import USB_6251, DaqError, NiDeviceInfo

    found = [
        NiDeviceInfo("Dev1", "USB-6251", 0x1A2B, False),
        NiDeviceInfo("Sim2", "PCIe-6251", None, True),
    ]
    reported = dataclasses.replace(USB_6251, ai_max_multi_channel_rate_hz=0.9e6, source="device")

    def limits(name: str) -> object:
        if name == "Sim2":
            raise DaqError("reading the limits of Sim2: property not supported")
        return reported

    with (
        mock.patch("daq.cards.list_ni_devices", return_value=found),
        mock.patch("daq.cards.read_device_spec", side_effect=limits),
    ):
        assert main(["devices"]) == 0
        text = capsys.readouterr().out
        lines = text.splitlines()
        assert lines[:2] == ["NI devices:", "  Dev1: USB-6251, serial 1A2B (--device Dev1)"]
        dev1 = lines[
            2 : lines.index("  Sim2: PCIe-6251 (NI-DAQmx simulated device) (--device Sim2)")
        ]
        assert (
            "    rate      1.25 MS/s on one channel, 0.90 MS/s aggregate (128,571 S/s each on 7 "
            "channels)" in dev1
        )
        assert dev1[-1] == "    from      the device itself"
        assert "    limits    the driver did not report them; the USB-6251 spec is assumed" in lines
        assert "none" not in lines[0]
        assert main(["devices", "--json"]) == 0
        report = json.loads(capsys.readouterr().out)
        assert report["driver_message"] is None
        first, second = report["ni_devices"]
        assert {k: first[k] for k in ("name", "product_type", "serial_number", "is_simulated")} == {
            "name": "Dev1",
            "product_type": "USB-6251",
            "serial_number": 0x1A2B,
            "is_simulated": False,
        }
        assert first["limits"]["ai_max_multi_channel_rate_hz"] == 0.9e6
        assert first["limits"]["source"] == "device"
        assert second["limits"] is None and second["is_simulated"] is True


def test_hwm_devices_when_the_driver_reports_none(capsys: pytest.CaptureFixture[str]) -> None:
    from unittest import mock

    with mock.patch("daq.cards.list_ni_devices", return_value=[]):
        assert main(["devices"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == [
        "NI devices: none",
        "  The NI-DAQmx driver is installed but reports no devices",
    ]
