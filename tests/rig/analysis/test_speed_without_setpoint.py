"""The LVDT speed estimate without the drive's setpoint (a TDMS file never has it): the same
revolutions as with it and as the simulated drum turned, the same figures at the hold; noise
alone gives no speed."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from nptdms import ChannelObject, GroupObject, TdmsWriter

from daq.drive import DriveFollower, DriveRamp
from recordings import open_recording
from rig.analysis.speed.orbit import OrbitSpeed
from rig.cli.main import main
from rig.session.context import SETPOINT_TRACE
from sim import RPM_PER_RAD_S


def _replay(args: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    assert main(["replay", *args, "--json"]) == 0
    result: dict[str, Any] = json.loads(capsys.readouterr().out)
    return result


EXAMPLES = Path(__file__).resolve().parents[3] / "examples" / "profiles"


def _record_and_copy(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], acquire: list[str], rig: str | None = None
) -> tuple[dict[str, Any], dict[str, Any], int]:
    """A simulated run recorded to HDF5 (with the setpoint trace) and the same samples as a
    LabVIEW file holds them (TDMS: no setpoint trace, no rig file) replayed with the run's rig
    file: (replay of the HDF5, replay of the TDMS, the drum's true whole turns)."""
    h5 = tmp_path / "run.h5"
    config = []
    if rig is not None:
        (tmp_path / "sim.toml").write_text(rig)
        config = ["--config", str(tmp_path / "sim.toml")]
    command = ["acquire", "--fast", "--out", str(h5), "--json", *config, *acquire]
    assert main(command) == 0
    capsys.readouterr()
    tdms, rig_file = tmp_path / "run.tdms", tmp_path / "rig.toml"
    with open_recording(h5) as rec:
        data = rec.read(0.0, rec.duration_s).data
        names, rate = rec.channel_names, rec.sample_rate_hz
        setpoint = rec.read_sim(0.0, rec.duration_s)[SETPOINT_TRACE]
        rig_file.write_text(rec.metadata.config_text)
    step = {"wf_increment": 1.0 / rate}
    with TdmsWriter(tdms) as writer:
        writer.write_segment(
            [GroupObject("Log", properties={})]
            + [ChannelObject("Log", n, data[k], properties=step) for k, n in enumerate(names)]
        )
    with_setpoint = _replay([str(h5)], capsys)
    maps = [a for n in names for a in ("--map", f"{n}={n}")]
    without = _replay([str(tdms), "--config", str(rig_file), *maps], capsys)
    assert "orbit" in without["speed_sources"]
    # The simulated drum follows the recorded setpoint at the drive's ramp limits: its true
    # turns, a reference independent of either estimate.
    ramp = tomllib_drive(rig_file)
    drum_rpm = DriveFollower(rate, DriveRamp(*ramp)).follow(np.asarray(setpoint, dtype=float))
    true_turns = math.floor(np.sum(drum_rpm) / rate / 60.0)  # whole revolutions
    return with_setpoint, without, true_turns


def test_the_orbit_alone_finds_the_revolutions_of_a_washing_spin_up(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The default profile: the tub held by its dampers at 90 rpm, then a ramp to 600 rpm."""
    with_setpoint, without, true_turns = _record_and_copy(tmp_path, capsys, ["--seconds", "14"])
    counts = (with_setpoint["revolutions"], without["revolutions"])
    assert counts[1] == pytest.approx(counts[0], rel=0.02, abs=1)
    for count in counts:
        assert count == pytest.approx(true_turns, rel=0.02, abs=1)

    # the steady figures at the last hold: unchanged within 0.1 %
    a, b = with_setpoint["summary"], without["summary"]
    assert a["steady"] and b["steady"]
    for key in (
        "speed_rpm",
        "amplitude_x_measured_mm",
        "amplitude_y_measured_mm",
        "amplitude_x_model_mm",
        "amplitude_y_model_mm",
        "energy_per_rev_measured_j",
        "energy_per_rev_model_j",
    ):
        assert b[key] == pytest.approx(a[key], rel=1e-3), key


# A rig whose drum carries another unbalance than the paper's (the live model keeps 0.62 kg).
def _rig_with_unbalance(kg: float) -> str:
    text = (Path(__file__).resolve().parents[3] / "rig" / "data" / "default_rig.toml").read_text()
    marker = "damper_law_factor = 1.1\nseed = 0\n"
    assert marker in text
    return text.replace(marker, f"{marker}[simulated.parameters]\nunbalance_mass_kg = {kg}\n")


@pytest.mark.parametrize(
    ("acquire", "unbalance_kg"),
    [
        (["--seconds", "14", "--profile", str(EXAMPLES / "run-up-in-steps.csv")], None),
        (["--seconds", "14", "--rpm", "600"], None),
        (["--seconds", "14", "--profile", "SPIN_DOWN"], None),
        (["--seconds", "14", "--rpm", "1000", "--seed", "7"], None),
        (["--seconds", "14", "--profile", "LOW_HOLD"], 0.3),
    ],
    ids=[
        "run-up-in-steps",
        "fast-ramp-to-600",
        "spin-down-to-150",
        "ramp-to-1000-other-noise",
        "hold-at-150-small-unbalance",
    ],
)
def test_the_orbit_alone_counts_the_revolutions_of_any_profile(
    acquire: list[str],
    unbalance_kg: float | None,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Without the setpoint trace: within 2 % of the recording's count with it, and of the
    drum's true turns (or a revolution), on ramps through the tub's natural frequencies, steps,
    spin-downs, low holds, another unbalance and another noise seed."""
    profiles = {
        "SPIN_DOWN": "time_s,rpm\n0,0\n4,600\n7,600\n12,150\n14,150\n",
        "LOW_HOLD": "time_s,rpm\n0,0\n2,150\n14,150\n",
    }
    args = []
    for arg in acquire:
        if arg in profiles:
            path = tmp_path / f"{arg.lower()}.csv"
            path.write_text(profiles[arg])
            arg = str(path)
        args.append(arg)
    rig = _rig_with_unbalance(unbalance_kg) if unbalance_kg is not None else None
    with_setpoint, without, true_turns = _record_and_copy(tmp_path, capsys, args, rig)
    # (the true count is of whole turns from the start, a revolution's rounding either way)
    assert with_setpoint["revolutions"] == pytest.approx(true_turns, rel=0.02, abs=1)
    assert without["revolutions"] == pytest.approx(true_turns, rel=0.02, abs=1)
    assert without["revolutions"] == pytest.approx(with_setpoint["revolutions"], rel=0.02)


def test_noise_alone_gives_no_speed_without_a_prior() -> None:
    """A tub at rest: its LVDTs' noise turns at random, which no parabola follows."""
    rate, n = 10_000.0, 500
    speed = OrbitSpeed(rate)
    noise = np.random.default_rng(3)
    sources = []
    for k in range(60):
        t = (k * n + np.arange(n)) / rate
        x, y = noise.normal(0.0, 5e-6, (2, n))
        sources.append(speed.update(t, x, y, np.zeros(n)).source)
    assert sources == ["setpoint"] * 60


def test_a_small_steady_orbit_is_timed_without_a_prior() -> None:
    """A held tub's 25 µm orbit at 90 rpm under 5 µm of noise per sample: 90 rpm, within 1 % on
    average, 5 % in any block."""
    rate, n = 10_000.0, 500
    speed = OrbitSpeed(rate)
    w = 90.0 / RPM_PER_RAD_S
    noise = np.random.default_rng(4)
    rpm = []
    for k in range(80):
        t = (k * n + np.arange(n)) / rate
        x = 25e-6 * np.cos(w * t) + noise.normal(0.0, 5e-6, n)
        y = 15e-6 * np.sin(w * t) + noise.normal(0.0, 5e-6, n)
        result = speed.update(t, x, y, np.zeros(n))
        rpm.append(result.rpm if result.source == "orbit" else 0.0)
    errors = np.abs(np.array(rpm[-40:]) - 90.0) / 90.0
    assert np.mean(errors) < 0.01 and np.max(errors) < 0.05


def test_a_ramp_is_followed_without_lag_or_a_prior() -> None:
    """An orbit whose speed rises at 100 rpm/s: the estimate at each block's end within 1 % of
    the true speed on average, 3 % in any block, from 1 s on (the mean over whole turns alone
    lags by half their time: 5 % at 300 rpm)."""
    rate, n = 10_000.0, 500
    speed = OrbitSpeed(rate)
    alpha = 100.0 / RPM_PER_RAD_S  # rad/s²
    w0 = 200.0 / RPM_PER_RAD_S
    errors = []
    for k in range(60):
        t = (k * n + np.arange(n)) / rate
        phase = w0 * t + 0.5 * alpha * t * t
        x, y = 4e-3 * np.cos(phase), 5e-3 * np.sin(phase)
        result = speed.update(t, x, y, np.zeros(n))
        true_rpm = (w0 + alpha * t[-1]) * RPM_PER_RAD_S
        if k >= 20:
            assert result.source == "orbit"
            errors.append(abs(result.rpm - true_rpm) / true_rpm)
    assert np.mean(errors) < 0.01 and max(errors) < 0.03


def tomllib_drive(rig_file: Path) -> tuple[float, float]:
    drive = tomllib.loads(rig_file.read_text())["drive"]
    return float(drive["accel_rpm_per_s"]), float(drive["brake_rpm_per_s"])
