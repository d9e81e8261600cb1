"""`hwm selftest`: every check on the simulated card (its virtual rig wired for the loopback),
both outputs, a failing check, usage errors, and a real device without a driver."""

from __future__ import annotations

from unittest import mock

import pytest

from daq.simulated.loopback import SimulatedLoopback
from rig.cli.main import main
from tests.cli_support import run_cli_json

FAST = ["--seconds", "1"]
ALL_CHECKS = [
    "versions",
    "device self-test",
    "product and limits",
    "channels committed",
    "acquisition",
    "recorder",
    "tach loopback",
    "AO loopback",
    "overflow",
    "drive disabled",
]


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, object]]:
    """`hwm selftest ARGV --json`: (exit code, its report)."""
    code, report = run_cli_json(capsys, "selftest", *argv, "--json")
    return code, report


def test_every_check_runs_and_passes_on_the_simulated_card(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, report = _json(capsys, "--device", "sim", "--loopback", *FAST)
    assert code == 0 and report["ok"] is True and report["device"] == "sim"
    checks = report["checks"]
    assert isinstance(checks, list)
    assert [c["name"] for c in checks] == ALL_CHECKS
    assert all(set(c) == {"name", "ok", "value", "limit", "message"} for c in checks)
    by_name = {c["name"]: c for c in checks}
    # The bundled rig: 10 kS/s, so 1 s is 10 000 samples in 500-sample blocks, 20 blocks.
    assert by_name["acquisition"]["value"].startswith("10000 samples in 20 blocks, clock 10000 S/s")
    # ctr1 at the rate / 100 = 100 Hz, read back on the tach counter; AO1 2.5 V on ai7.
    assert by_name["tach loopback"]["value"] == "100 Hz read for 100 Hz generated on ctr1"
    ao = by_name["AO loopback"]["value"]
    assert ao.endswith(" V read on ai7 for 2.5 V on ao1")
    assert abs(float(ao.split()[0]) - 2.5) <= 0.01
    assert "-200279" in by_name["overflow"]["message"]
    assert by_name["drive disabled"]["value"] == "enable held low"


def test_the_text_output_is_one_line_per_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["selftest", "--device", "sim", *FAST]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    names = [n for n in ALL_CHECKS if "loopback" not in n and n != "overflow"]
    assert len(lines) == len(names)
    for line, name in zip(lines, names, strict=True):
        assert line.startswith(f"ok   {name}: ")
    assert "selftest on sim: all checks passed" in captured.err


def test_a_tach_that_reads_off_by_more_than_the_tolerance_fails_the_test(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real = SimulatedLoopback.start_pulse_train

    def off_by_half_a_percent(self: SimulatedLoopback, counter: str, frequency_hz: float) -> float:
        # The counter generates 0.5 % fast but reports the frequency asked: the reading shows it.
        real(self, counter, frequency_hz * 1.005)
        return frequency_hz

    monkeypatch.setattr(SimulatedLoopback, "start_pulse_train", off_by_half_a_percent)
    code = main(["selftest", "--device", "sim", "--loopback", *FAST])
    captured = capsys.readouterr()
    assert code == 1
    failed = [line for line in captured.out.splitlines() if line.startswith("FAIL")]
    assert len(failed) == 1 and failed[0].startswith("FAIL tach loopback: ")
    assert "off by 0.5" in failed[0]
    assert "a check FAILED" in captured.err
    code, report = _json(capsys, "--device", "sim", "--loopback", *FAST)
    assert code == 1 and report["ok"] is False


def test_a_spare_input_the_rig_file_uses_is_a_failed_wiring_check(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, report = _json(capsys, "--device", "sim", "--loopback", "--spare-input", "ai8", *FAST)
    assert code == 1 and report["ok"] is False
    checks = report["checks"]
    assert isinstance(checks, list)
    wiring = next(c for c in checks if c["name"] == "loopback wiring")
    # ai8 is the negative input of the differential lvdt_x on ai0.
    assert wiring["ok"] is False and "ai8 is one the rig file uses" in wiring["message"]
    assert checks[-1]["name"] == "drive disabled" and checks[-1]["ok"] is True


def test_a_real_device_without_a_driver_fails_at_the_first_check(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, report = _json(capsys, "--device", "Dev1")
    assert code == 1 and report["ok"] is False and report["device"] == "Dev1"
    checks = report["checks"]
    assert isinstance(checks, list)
    assert [c["name"] for c in checks] == ["versions", "drive disabled"]
    assert checks[0]["ok"] is False and "NI-DAQmx driver" in checks[0]["message"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--device", "sim", "--seconds", "0"], "argument --seconds: 0: must be >= 0.1 s"),
        (["--device", "sim", "--seconds", "1e308"], "argument --seconds: 1e308: must be <= 600 s"),
        (["--device", "sim", "--config", "/nonexistent/rig.toml"], "no such rig file"),
    ],
)
def test_usage_errors_are_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    try:
        code = main(["selftest", *argv])
    except SystemExit as exit_:  # argparse's own refusal of an option's value
        code = int(exit_.code or 0)
    assert code == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err and "Traceback" not in captured.err
    with pytest.raises(SystemExit) as exit_:
        main(["selftest"])  # --device is required
    assert exit_.value.code == 2


def test_on_a_real_device_every_check_goes_through_the_nidaqmx_backend(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Dev1 through the fake driver (autospecced nidaqmx): the driver's every-N event fires
    before each read, as it would while the card acquires."""
    import nidaqmx.system
    import nidaqmx.types
    import numpy as np

    from daq import USB_6251, NidaqmxCard
    from tests.daq.fake_nidaqmx import fake_driver, make_device

    real_read = NidaqmxCard.read_block

    def read_after_the_event(self: NidaqmxCard, timeout_s: float = 1.0) -> object:
        if not self._queue:
            self._on_samples(None, 1, self.config.samples_per_block, None)
        return real_read(self, timeout_s)

    monkeypatch.setattr(NidaqmxCard, "read_block", read_after_the_event)
    system = mock.create_autospec(nidaqmx.system.System, instance=True, spec_set=True)
    system.driver_version = nidaqmx.types.DriverVersion(2024, 1, 0)
    system.devices = mock.create_autospec(
        nidaqmx.system._collections.device_collection.DeviceCollection,
        instance=True,
        spec_set=True,
    )
    system.devices.device_names = ["Dev1"]
    device = make_device(
        do_lines=[f"Dev1/port{p}/line{i}" for p in range(3) for i in range(8)],
        ai_voltage_rngs=[v for r in USB_6251.ai_voltage_ranges_v for v in (-r, r)],
    )
    with (
        fake_driver() as driver,
        mock.patch.object(nidaqmx.system.System, "local", return_value=system),
        mock.patch.object(nidaqmx.system, "Device", autospec=True, return_value=device),
    ):
        counter = iter(range(10**6))

        def fill(data: np.ndarray, number_of_samples_per_channel: int, timeout: float) -> int:
            data[...] = float(next(counter))  # each block its own value: order is checked
            return number_of_samples_per_channel

        driver.ai_reader.return_value.read_many_sample.side_effect = fill
        code, report = _json(capsys, "--device", "Dev1", "--seconds", "0.5")
    assert code == 0, [c for c in report["checks"] if not c["ok"]]  # type: ignore[union-attr]
    checks = {c["name"]: c for c in report["checks"]}  # type: ignore[union-attr]
    assert list(checks) == [n for n in ALL_CHECKS if "loopback" not in n and n != "overflow"]
    assert checks["versions"]["value"].endswith("NI-DAQmx 2024.1.0")
    device.self_test_device.assert_called_once_with()
    assert checks["product and limits"]["value"] == "USB-6251, limits from device"
    assert checks["acquisition"]["value"].startswith("5000 samples in 10 blocks, clock 10000 S/s")
    assert checks["recorder"]["ok"] is True
    # Every task the check opened was released, and the drive was never enabled.
    for _, task in driver.created:
        task.close.assert_called_once_with()
    enables = driver.digital_writer.return_value.write_one_sample_one_line.call_args_list
    assert enables and all(c == mock.call(False) for c in enables)


def test_a_device_short_of_the_usb_6251_is_named_for_what_it_lacks() -> None:
    import dataclasses

    from daq import USB_6251
    from rig.checks.selftest import limits_shortfall

    assert limits_shortfall(USB_6251, USB_6251) == []
    lesser = dataclasses.replace(
        USB_6251,
        product_type="USB-6211",
        ai_max_multi_channel_rate_hz=250e3,
        ai_voltage_ranges_v=(10.0, 5.0, 1.0, 0.2),
        counters=("ctr0",),
    )
    assert limits_shortfall(lesser, USB_6251) == [
        "product USB-6211, expected USB-6251",
        "aggregate AI rate 250000 < 1e+06",
        "input ranges missing: 2.0, 0.5, 0.1",
        "counters missing: ctr1",
    ]
