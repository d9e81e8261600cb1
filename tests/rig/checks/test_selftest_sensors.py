"""`hwm selftest` on each sensor with the drum at rest: a railed, a flat and a floating input put
on a channel by ``[simulated.wiring]``, and a load cell off its static load, each fail by the
channel's name with what was seen and what was expected; the healthy card passes."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rig.calibration.history import Calibration
from rig.checks.selftest_sensors import AtRest, drum_at_rest, judge, rest_load_tolerance_n
from rig.cli.main import main
from rig.config import default_config_path, load_config
from tests.cli_support import run_cli_json

FAST = ["--seconds", "1"]


def _rig(folder: Path, wiring: dict[str, str], *, old: str = "", new: str = "") -> str:
    text = default_config_path().read_text().replace(old, new, 1) if old else None
    text = text if text is not None else default_config_path().read_text()
    table = "".join(f'{name} = "{fault}"\n' for name, fault in wiring.items())
    path = folder / "rig.toml"
    path.write_text(text + (f"\n[simulated.wiring]\n{table}" if wiring else ""))
    return str(path)


def _failed(capsys: pytest.CaptureFixture[str], rig: str) -> list[dict[str, Any]]:
    code, report = run_cli_json(
        capsys, "selftest", "--device", "sim", "--config", rig, *FAST, "--json"
    )
    failed = [c for c in report["checks"] if c["status"] == "fail"]
    assert code == (1 if failed else 0)
    return failed


@pytest.mark.parametrize(
    ("channel", "fault", "says"),
    [
        ("lvdt_x", "railed", r"railed: 100% of its samples at \+5 V, the end of its ±5 V range"),
        ("spring_right", "railed", r"railed: 100% of its samples at \+5 V"),
        ("lvdt_y", "flat", r"flat: 0\.00 mV rms of noise, a live sensor shows at least 0\.31 mV"),
        ("damper_l2", "flat", r"flat: 0\.00 mV rms of noise"),
        # 0.2 V rms of pickup, read back within a few %.
        ("damper_l1", "floating", r"floating: noise (19\d|20\d) mV rms, spread \d+ mV, its mean"),
        ("spring_left", "floating", r"floating: noise (19\d|20\d) mV rms, spread \d+ mV, its mean"),
    ],
)
def test_each_wiring_fault_fails_its_channel_by_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, channel: str, fault: str, says: str
) -> None:
    failed = _failed(capsys, _rig(tmp_path, {channel: fault}))
    assert [c["name"] for c in failed] == [f"sensor {channel}"]
    assert re.match(says, failed[0]["message"]), failed[0]["message"]


def test_three_faults_at_once_fail_three_channels_and_the_text_names_them(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    rig = _rig(tmp_path, {"lvdt_x": "railed", "spring_right": "flat", "damper_l1": "floating"})
    assert main(["selftest", "--device", "sim", "--config", rig, *FAST]) == 1
    captured = capsys.readouterr()
    failed = [line for line in captured.out.splitlines() if line.startswith("FAIL")]
    assert [line.split(":")[0] for line in failed] == [
        "FAIL sensor lvdt_x",
        "FAIL sensor spring_right",
        "FAIL sensor damper_l1",
    ]
    # What was seen, and what was expected.
    assert failed[0].startswith(
        "FAIL sensor lvdt_x: +4.9998 V, noise 0.00 mV, spread 0.00 mV, drift 0.00 mV "
    )
    assert "(limit: noise 0.31–50 mV, spread and drift ≤ 50 mV, inside ±5 V)" in failed[0]
    assert "; 161.8 ± 91 N)" in failed[1]
    assert "3 check(s) FAILED" in captured.err


def test_a_spring_cell_far_from_its_static_load_fails_by_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # spring_left read with a tenth of its sensitivity: 16 N where the tub hangs 162 N on it.
    old = 'spring = "left"\nscale = 100.0'
    rig = _rig(tmp_path, {}, old=old, new='spring = "left"\nscale = 10.0')
    (failed,) = _failed(capsys, rig)
    assert failed["name"] == "sensor spring_left"
    assert failed["value"].startswith("+1.63")
    assert " = 16.3 N, noise " in failed["value"]
    assert failed["message"].startswith("static load 16.3 N, expected 161.8 ± 91 N")


def test_the_healthy_simulated_card_passes_every_sensor(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert _failed(capsys, _rig(tmp_path, {})) == []


def test_the_static_load_and_its_tolerance_come_from_the_model() -> None:
    model = load_config(None).model
    # The paper's rig: 32.5 kg on two springs at 10°, three dampers at 33° with C2 = 59.243 N.
    preload = 32.5 * 9.81 / (2 * math.cos(math.radians(10.0)))
    assert model.spring_preload_n == pytest.approx(preload, rel=1e-3)
    assert preload == pytest.approx(161.8, abs=0.1)
    held = 3 * 59.243 * math.cos(math.radians(33.0))
    tolerance = rest_load_tolerance_n(model, "spring_cell")
    assert tolerance == pytest.approx(0.1 * preload + held / 2, rel=1e-3)
    assert rest_load_tolerance_n(model, "damper_cell") == pytest.approx(1.1 * 59.243)


def test_what_an_input_shows_at_rest() -> None:
    rng = np.random.default_rng(1)
    healthy = AtRest.of(1.0 + rng.normal(0, 3e-3, 10_000), 5.0)
    assert healthy.noise_v == pytest.approx(3e-3, rel=0.05)
    assert healthy.drift_v < 1e-3 and healthy.railed_fraction == 0.0
    ramp = AtRest.of(np.linspace(0.0, 0.5, 10_000), 5.0)  # a drift is no noise
    assert ramp.noise_v < 1e-6 and ramp.drift_v == pytest.approx(0.45, rel=0.01)
    end = 5.0 - 10.0 / 65536  # the converter's top code on ±5 V
    railed = AtRest.of(np.full(100, end), 5.0)
    assert (railed.railed_fraction, railed.railed_at_v, railed.noise_v) == (1.0, 5.0, 0.0)
    low = AtRest.of(np.full(100, -5.0), 5.0)
    assert (low.railed_fraction, low.railed_at_v) == (1.0, -5.0)


def test_a_window_of_fewer_samples_than_tenths_or_none_is_judged_without_error() -> None:
    three = AtRest.of(np.array([1.0, 1.2, 1.1]), 5.0)  # three slices of one sample each
    assert three.drift_v == pytest.approx(0.2) and three.mean_v == pytest.approx(1.1)
    empty = AtRest.of(np.zeros(0), 5.0)
    assert (empty.noise_v, empty.drift_v, empty.railed_fraction) == (0.0, 0.0, 0.0)
    config = load_config(None)
    verdict = judge("lvdt_x", np.zeros(0), 5.0, config, Calibration.datasheet(config))
    assert not verdict.ok and verdict.message == "no samples read from it"


def _running_down(monkeypatch: pytest.MonkeyPatch, rpm: float) -> None:
    """The simulated drum still turning at ``rpm`` when the self-test starts (braking from there
    at the bundled rig file's 300 rpm/s, the enable held off)."""
    import rig.checks.selftest_run as selftest_run

    real = selftest_run.simulated_rig

    def turning(config: Any) -> Any:
        rig = real(config)
        return dataclasses.replace(rig, drive=dataclasses.replace(rig.drive, start_rpm=rpm))

    monkeypatch.setattr(selftest_run, "simulated_rig", turning)


@pytest.mark.parametrize("rpm", [60.0, 800.0])
def test_a_drum_still_running_down_fails_the_rest_check_and_no_sensor_is_judged(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, rpm: float
) -> None:
    _running_down(monkeypatch, rpm)
    code, report = run_cli_json(capsys, "selftest", "--device", "sim", *FAST, "--json")
    assert code == 1
    checks = {c["name"]: c for c in report["checks"]}
    rest = checks["drum at rest"]
    assert rest["status"] == "fail", rest
    assert rest["message"].startswith("the drum still turns or the tub swings: wait")
    # Which inputs showed it, each against its own noise: at 60 rpm the damper cells at least.
    swinging = re.findall(r"(\w+) spreads \d+ mV \((\d+)× its noise\)", rest["value"])
    assert len(swinging) >= 2 and all(int(ratio) > 4 for _, ratio in swinging)
    if rpm == 60.0:
        assert {"damper_r1", "damper_l1", "damper_l2"} <= {name for name, _ in swinging}
    sensors = [c for name, c in checks.items() if name.startswith("sensor ")]
    assert len(sensors) == 7
    assert all(c["status"] == "skipped" for c in sensors)
    assert {c["value"] for c in sensors} == {"skipped (drum not at rest)"}
    assert checks["recorder"]["status"] == "ok"  # the rest of the test goes on


SPEED_INPUTS = {
    "tach": '[speed_input]\nkind = "tach"\ncounter = "ctr0"\npulses_per_rev = 1.0\n',
    "monitor": '[speed_input]\nkind = "monitor"\nphysical_channel = "ai7"\nvolts_per_rpm = 0.01\n',
}


@pytest.mark.parametrize("kind", ["tach", "monitor"])
def test_with_a_speed_input_the_rest_check_asks_it(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    kind: str,
) -> None:
    path = tmp_path / "rig.toml"
    path.write_text(default_config_path().read_text() + "\n" + SPEED_INPUTS[kind])
    argv = ["selftest", "--device", "sim", "--config", str(path), *FAST, "--json"]
    code, report = run_cli_json(capsys, *argv)
    rest = next(c for c in report["checks"] if c["name"] == "drum at rest")
    assert code == 0 and rest["status"] == "ok", rest
    assert rest["value"] == {"tach": "speed: up to 0 Hz (0 rpm)", "monitor": "speed: 0.0 rpm"}[kind]
    _running_down(monkeypatch, 300.0)
    code, report = run_cli_json(capsys, *argv)
    rest = next(c for c in report["checks"] if c["name"] == "drum at rest")
    assert code == 1 and rest["status"] == "fail"
    assert rest["message"] == "the drum still turns: wait until it stops, then test again"
    if kind == "tach":  # 300 rpm at the start (5 Hz), braking: read between pulses, below 5 Hz
        hz = float(re.match(r"speed: up to ([\d.]+) Hz", rest["value"]).group(1))  # type: ignore[union-attr]
        assert 1.0 < hz < 5.0
    else:  # the window's mean: 300 rpm braking to rest at 300 rpm/s over the first second
        rpm = float(re.match(r"speed: ([\d.]+) rpm", rest["value"]).group(1))  # type: ignore[union-attr]
        assert rpm == pytest.approx(150.0, rel=0.05)


def test_the_rest_check_from_the_sensors_themselves() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(10_000) / 10_000.0
    quiet = {f"in{i}": (rng.normal(1.0, 2e-3, t.size), 5.0) for i in range(5)}
    assert drum_at_rest(quiet).ok
    # Two inputs swinging at 5 Hz (a tub still moving): the drum is not at rest, both named.
    swing = 0.1 * np.sin(2 * np.pi * 5.0 * t)
    moving = {**quiet, "in0": (quiet["in0"][0] + swing, 5.0), "in3": (quiet["in3"][0] + swing, 5.0)}
    verdict = drum_at_rest(moving)
    assert not verdict.ok and not verdict.cannot_tell
    assert verdict.value.startswith("in0 spreads 71 mV (35× its noise); in3 spreads 71 mV")
    # One input with mains hum on it (an open lead) is that input's trouble, not the drum: its
    # sample-to-sample noise stays under the floating limit, its spread does not.
    hum = quiet["in1"][0] + 0.3 * np.sin(2 * np.pi * 50.0 * t)
    one = {**quiet, "in1": (hum, 5.0)}
    assert drum_at_rest(one).ok
    seen = AtRest.of(hum, 5.0)
    assert seen.noise_v < 0.05 < seen.spread_v
    config = load_config(None)
    verdict = judge("lvdt_x", hum, 5.0, config, Calibration.datasheet(config))
    assert not verdict.ok and verdict.message.startswith("floating: noise ")
    # Dead or railed inputs tell nothing: with fewer than two live ones the check cannot tell.
    dead = {
        "a": (np.full(t.size, 1.0), 5.0),
        "b": (np.full(t.size, 5.0), 5.0),
        **dict([*quiet.items()][:1]),
    }
    verdict = drum_at_rest(dead)
    assert verdict.cannot_tell and "too few live sensors" in verdict.message


def test_with_one_live_sensor_left_the_rest_check_is_skipped_and_the_sensors_still_judged(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    dead = ["lvdt_x", "lvdt_y", "spring_right", "spring_left", "damper_r1", "damper_l1"]
    rig = _rig(tmp_path, {name: ("flat" if i % 2 else "railed") for i, name in enumerate(dead)})
    code, report = run_cli_json(
        capsys, "selftest", "--device", "sim", "--config", rig, *FAST, "--json"
    )
    checks = {c["name"]: c for c in report["checks"]}
    rest = checks["drum at rest"]
    assert code == 1 and rest["status"] == "skipped", rest
    assert rest["value"] == "skipped (too few live sensors)"
    assert rest["message"].startswith("too few live sensors to tell whether the drum is at rest")
    failed = [name for name, c in checks.items() if c["status"] == "fail"]
    assert failed == [f"sensor {name}" for name in dead]
    assert checks["sensor damper_l2"]["status"] == "ok"
