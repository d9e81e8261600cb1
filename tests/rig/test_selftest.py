"""`hwm selftest`: every check on the simulated card (its virtual rig wired for the loopback),
both outputs, a failing check, usage errors, and a real device without a driver."""

from __future__ import annotations

import pytest

from daq.loopback import SimulatedLoopback
from rig.cli import main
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
        (["--device", "sim", "--seconds", "0"], "--seconds 0: must be between 0.1 and 600"),
        (["--device", "sim", "--config", "/nonexistent/rig.toml"], "no such rig file"),
    ],
)
def test_usage_errors_are_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    assert main(["selftest", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and message in captured.err and "Traceback" not in captured.err
    with pytest.raises(SystemExit) as exit_:
        main(["selftest"])  # --device is required
    assert exit_.value.code == 2
