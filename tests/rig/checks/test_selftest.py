"""`hwm selftest`: every check on the simulated card (its virtual rig wired for the loopback),
both outputs, a failing check, usage errors, a real device without a driver, and the real
device through autospecced nidaqmx (a DAQmx-simulated one, another product, an enable line
read back high). The sensors' checks at rest are tests/rig/checks/test_selftest_sensors.py."""

from __future__ import annotations

from pathlib import Path
from typing import Any
from unittest import mock

import nidaqmx
import nidaqmx.system
import nidaqmx.types
import pytest

from daq import USB_6251
from daq.simulated.loopback import SimulatedLoopback
from rig.cli.main import main
from rig.config import default_config_path
from tests.cli_support import run_cli_json
from tests.daq.fake_nidaqmx import DEVICE, device_at_rest

FAST = ["--seconds", "1"]
SENSORS = [
    f"sensor {name}"
    for name in (
        "lvdt_x",
        "lvdt_y",
        "spring_right",
        "spring_left",
        "damper_r1",
        "damper_l1",
        "damper_l2",
    )
]
LOOPBACK = ["tach loopback", "setpoint loopback", "enable loopback", "heartbeat loopback"]
ALL_CHECKS = [
    "versions",
    "device",
    "device self-test",
    "product and limits",
    "channels committed",
    "acquisition",
    "drum at rest",
    *SENSORS,
    "recorder",
    *LOOPBACK,
    "overflow",
    "drive disabled",
]
WITHOUT_LOOPBACK = [n for n in ALL_CHECKS if n not in LOOPBACK and n != "overflow"]
# What the simulated card cannot answer, or could only answer about itself.
SIM_SKIPPED = ["versions", "device", "device self-test", "product and limits"]


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, Any]:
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
    assert all(set(c) == {"name", "ok", "status", "value", "limit", "message"} for c in checks)
    by_name = {c["name"]: c for c in checks}
    # What the simulated card cannot run, or would only compare with itself, is skipped,
    # never passed.
    assert [c["name"] for c in checks if c["status"] == "skipped"] == SIM_SKIPPED
    for name in SIM_SKIPPED:
        assert by_name[name]["ok"] is None and by_name[name]["value"] == "skipped (simulated card)"
    assert by_name["device"]["message"].endswith("its recordings say SIMULATED")
    assert by_name["drum at rest"]["value"] == "0 of 7 inputs spreading beyond their noise"
    # The bundled rig file's heartbeat (P0.1) read back on P0.3: low after the safe state, then
    # the level after each of four toggles.
    assert by_name["heartbeat loopback"]["value"] == "01010 on port0/line3 from port0/line1"
    ran = [c for c in checks if c["status"] != "skipped"]
    assert all(c["ok"] is True and c["status"] == "ok" for c in ran)
    # The bundled rig: 10 kS/s, so 1 s is 10 000 samples in 500-sample blocks, 20 blocks.
    assert by_name["acquisition"]["value"].startswith("10000 samples in 20 blocks, clock 10000 S/s")
    # ctr1 at the rate / 100 = 100 Hz, read back on the tach counter; the setpoint output AO0
    # 2.5 V on ai7; the enable read back low on port0/line2.
    assert by_name["tach loopback"]["value"] == "100 Hz read for 100 Hz generated on ctr1"
    ao = by_name["setpoint loopback"]["value"]
    assert ao.endswith(" V read on ai7 for 2.5 V on ao0")
    assert abs(float(ao.split()[0]) - 2.5) <= 0.01
    assert by_name["enable loopback"]["value"] == "low on port0/line2 from port0/line0"
    assert "-200279" in by_name["overflow"]["message"]
    # Three cards opened (acquisition, loopback, overflow), each one's enable read back low.
    assert by_name["drive disabled"]["value"] == "enable read back low on 3 of 3 card(s)"


def test_a_rig_file_without_a_heartbeat_skips_its_loopback(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    rig = _rig_file(tmp_path, heartbeat=False)
    code, report = _json(capsys, "--device", "sim", "--loopback", "--config", rig, *FAST)
    assert code == 0
    beat = next(c for c in report["checks"] if c["name"] == "heartbeat loopback")  # type: ignore[union-attr]
    assert beat["status"] == "skipped" and beat["ok"] is None
    assert beat["value"] == "skipped (the rig file has no [heartbeat])"


def test_a_heartbeat_that_does_not_reach_its_line_fails_its_loopback(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from daq import SimulatedOutputs

    monkeypatch.setattr(SimulatedOutputs, "heartbeat", lambda self: None)  # a dead line
    code, report = _json(capsys, "--device", "sim", "--loopback", *FAST)
    assert code == 1
    failed = [c for c in report["checks"] if c["status"] == "fail"]  # type: ignore[union-attr]
    assert [c["name"] for c in failed] == ["heartbeat loopback"]
    assert failed[0]["value"] == "00000 on port0/line3 from port0/line1"
    assert failed[0]["message"] == "the heartbeat does not reach its line"


def _rig_file(folder: Path, *, heartbeat: bool = True, extra: str = "") -> str:
    text = default_config_path().read_text()
    if not heartbeat:
        without = text.replace('[heartbeat]\nline = "port0/line1"\n', "")
        assert without != text
        text = without.replace("relay_timeout_s = 0.5 ", "# relay_timeout_s = 0.5 ")
    path = folder / "rig.toml"
    path.write_text(text + extra)
    return str(path)


def test_the_text_output_is_one_line_per_check(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["selftest", "--device", "sim", *FAST]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert len(lines) == len(WITHOUT_LOOPBACK)
    for line, name in zip(lines, WITHOUT_LOOPBACK, strict=True):
        if name in SIM_SKIPPED:
            assert line.startswith(f"skip {name}: skipped (simulated card): ")
        else:
            assert line.startswith(f"ok   {name}: ")
    assert captured.err == (
        "selftest on sim: every check that ran passed; 4 skipped (not passed: they could not "
        "run here)\n"
    )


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
    # The checks after it still ran.
    assert [line.split(":")[0] for line in captured.out.splitlines()[-5:]] == [
        "ok   setpoint loopback",
        "ok   enable loopback",
        "ok   heartbeat loopback",
        "ok   overflow",
        "ok   drive disabled",
    ]
    assert "1 check(s) FAILED" in captured.err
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
    code, report = _json(capsys, "--device", DEVICE)
    assert code == 1 and report["ok"] is False and report["device"] == DEVICE
    checks = report["checks"]
    assert isinstance(checks, list)
    assert [c["name"] for c in checks] == ["versions", "drive disabled"]
    assert checks[1]["value"] == "no card" and checks[1]["ok"] is True
    assert checks[0]["ok"] is False and "NI-DAQmx driver" in checks[0]["message"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--device", "sim", "--seconds", "0"], "argument --seconds: 0: must be >= 0.1 s"),
        (["--device", "sim", "--seconds", "1e308"], "argument --seconds: 1e308: must be <= 600 s"),
        (["--device", "sim", "--config", "/nonexistent/rig.toml"], "no such rig file"),
        (
            ["--device", "sim", "--config", "WIRING"],
            "simulated.wiring.lvdt_x = 'shorted': must be one of 'railed', 'flat', 'floating'",
        ),
    ],
)
def test_usage_errors_are_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str, tmp_path: Path
) -> None:
    wiring = _rig_file(tmp_path, extra='\n[simulated.wiring]\nlvdt_x = "shorted"\n')
    argv = [wiring if a == "WIRING" else a for a in argv]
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
    with device_at_rest(monkeypatch) as (driver, device):
        code, report = _json(capsys, "--device", DEVICE, "--seconds", "0.5")
    assert code == 0, [c for c in report["checks"] if not c["ok"]]
    checks = {c["name"]: c for c in report["checks"]}
    assert list(checks) == WITHOUT_LOOPBACK
    assert all(c["status"] == "ok" for c in checks.values())  # nothing skipped on real hardware
    assert checks["versions"]["value"].endswith("NI-DAQmx 2024.1.0")
    assert checks["device"]["value"] == f"USB-6251 {DEVICE}, serial 1A2B3C"
    device.self_test_device.assert_called_once_with()
    assert checks["product and limits"]["value"] == "USB-6251, limits from device"
    assert checks["acquisition"]["value"].startswith("5000 samples in 10 blocks, clock 10000 S/s")
    assert checks["sensor spring_left"]["value"].startswith("+1.62")
    assert checks["recorder"]["ok"] is True
    # Every task the check opened was released, and the drive was never enabled: the enable
    # line was read back from its DO task before the last safe state.
    for _, task in driver.created:
        task.close.assert_called_once_with()
    enables = driver.digital_writer.return_value.write_one_sample_one_line.call_args_list
    assert enables and all(c == mock.call(False) for c in enables)
    driver.task("do").read.assert_called_once_with()
    assert checks["drive disabled"]["value"] == "enable read back low on 1 of 1 card(s)"


def test_an_enable_line_the_card_drives_high_fails_the_drive_check(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The NI outputs read the enable back from the card: a line driven high (whatever the
    self-test wrote) fails the check."""
    with device_at_rest(monkeypatch):
        real_task = nidaqmx.Task.side_effect

        def enable_stuck_high(*args: Any, **kwargs: Any) -> Any:
            task = real_task(*args, **kwargs)
            task.read.return_value = True
            return task

        nidaqmx.Task.side_effect = enable_stuck_high
        code, report = _json(capsys, "--device", DEVICE, "--seconds", "0.5")
    assert code == 1
    failed = [c for c in report["checks"] if c["status"] == "fail"]
    assert [c["name"] for c in failed] == ["drive disabled"]
    assert failed[0]["value"] == "0 enable request(s) refused, read back high 1 time(s)"


def test_a_device_ni_max_simulates_skips_what_it_cannot_answer(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    with device_at_rest(monkeypatch, is_simulated=True) as (_, device):
        code, report = _json(capsys, "--device", DEVICE, "--seconds", "0.5")
    assert code == 0 and report["ok"] is True
    checks = {c["name"]: c for c in report["checks"]}
    assert checks["device"]["value"] == f"USB-6251 {DEVICE}, serial 1A2B3C, DAQmx-simulated"
    assert "recorded as SIMULATED" in checks["device"]["message"]
    skipped = [name for name, c in checks.items() if c["status"] == "skipped"]
    assert skipped == ["device self-test", "drum at rest", *SENSORS]
    assert all(checks[n]["value"] == "skipped (DAQmx-simulated device)" for n in skipped)
    device.self_test_device.assert_not_called()


def test_a_device_of_another_product_fails_the_device_check_naming_both(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    with device_at_rest(monkeypatch, product_type="USB-6009") as (driver, _):
        code, report = _json(capsys, "--device", DEVICE, "--seconds", "0.5")
    assert code == 1
    assert [c["name"] for c in report["checks"]] == ["versions", "device", "drive disabled"]
    device = report["checks"][1]
    assert device["ok"] is False and device["value"] == f"USB-6009 {DEVICE}, serial 1A2B3C"
    assert device["message"] == (
        f"device.product: {DEVICE} is a USB-6009, not the USB-6251 the rig file names"
    )
    assert driver.created == []  # no task was made on the wrong card


def test_a_device_short_of_the_usb_6251_is_named_for_what_it_lacks() -> None:
    import dataclasses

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


def test_a_faulty_sensor_fails_its_check_and_the_loopback_still_runs(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    rig = _rig_file(tmp_path, extra='\n[simulated.wiring]\nspring_left = "flat"\n')
    code, report = _json(capsys, "--device", "sim", "--loopback", "--config", rig, *FAST)
    assert code == 1
    checks = report["checks"]
    assert [c["name"] for c in checks] == ALL_CHECKS
    assert [c["name"] for c in checks if c["status"] == "fail"] == ["sensor spring_left"]
    assert all(c["status"] == "ok" for c in checks if c["name"] in [*LOOPBACK, "overflow"])
