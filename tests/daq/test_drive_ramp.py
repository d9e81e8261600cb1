"""One drive ramp: the simulated drive (``DriveModel``, timed commands) and the session's prior
(``DriveFollower``, a setpoint per sample) move the drum along the same ``DriveRamp``."""

from __future__ import annotations

import numpy as np
import pytest

from daq.drive import DriveFollower, DriveModel, DriveParameters, DriveRamp
from sim import rad_s_to_rpm


def test_the_ramp_accelerates_brakes_and_holds() -> None:
    ramp = DriveRamp(accel_rpm_per_s=100.0, brake_rpm_per_s=250.0)
    up = ramp.path(0.0, 300.0, np.array([-1.0, 0.0, 1.0, 2.9, 3.0, 10.0]))
    assert up.tolist() == [0.0, 0.0, 100.0, pytest.approx(290.0), 300.0, 300.0]
    down = ramp.path(300.0, 50.0, np.array([0.0, 0.4, 1.0, 5.0]))
    assert down.tolist() == [300.0, 200.0, 50.0, 50.0]
    assert ramp.path(80.0, 80.0, np.array([0.0, 3.0])).tolist() == [80.0, 80.0]


def test_the_simulated_drive_and_the_prior_agree_sample_for_sample() -> None:
    rate = 1000.0
    parameters = DriveParameters(accel_rpm_per_s=150.0, brake_rpm_per_s=300.0)
    drive = DriveModel(parameters, volts_per_rpm=0.01)
    follower = DriveFollower(rate, parameters.ramp)
    # Setpoints: 600 rpm from sample 0, 200 rpm from sample 5000, 0 (disabled) from 7000.
    setpoint = np.zeros(9000)
    setpoint[:5000], setpoint[5000:7000] = 600.0, 200.0
    drive.command(0.0, setpoint_v=6.0, enabled=True)
    drive.command(5.0, setpoint_v=2.0, enabled=True)
    drive.command(7.0, setpoint_v=2.0, enabled=False)
    times = np.arange(9000) / rate
    simulated = rad_s_to_rpm(drive.omega_at(times))
    expected = np.concatenate([follower.follow(setpoint[i : i + 500]) for i in range(0, 9000, 500)])
    assert np.max(np.abs(simulated - expected)) < 1e-6
    assert simulated[4000] == pytest.approx(600.0) and simulated[6999] == pytest.approx(200.0)


def test_drive_follower_ramps_at_its_limits() -> None:
    follower = DriveFollower(1000.0, DriveRamp(accel_rpm_per_s=100.0, brake_rpm_per_s=200.0))
    up = follower.follow(np.full(2000, 150.0))
    assert up[0] == 0.0 and np.isclose(up[1000], 100.0) and up[-1] == 150.0
    down = follower.follow(np.concatenate([np.full(100, 150.0), np.zeros(900)]))
    assert down[100] == 150.0 and np.isclose(down[600], 50.0) and down[-1] == 0.0


def test_a_drum_that_starts_turning_brakes_to_rest_with_the_enable_off() -> None:
    drive = DriveModel(DriveParameters(start_rpm=600.0, brake_rpm_per_s=300.0), 0.01)
    assert list(drive.rpm_at(np.array([0.0, 1.0, 2.0, 3.0]))) == [600.0, 300.0, 0.0, 0.0]
    assert DriveModel(DriveParameters(), 0.01).rpm_at(np.array([0.0]))[0] == 0.0  # default: rest
