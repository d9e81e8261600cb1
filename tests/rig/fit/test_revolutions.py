"""Per-revolution amplitudes and the holds and spin-up found from the measured speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.fit.revolutions import Revolutions, SegmentRules, find_segments, orbit_frame

RATE = 2000.0


def _speed_profile(points: tuple[tuple[float, float], ...], seconds: float) -> tuple:
    times = np.arange(round(seconds * RATE)) / RATE
    rpm = np.interp(times, [p[0] for p in points], [p[1] for p in points])
    return times, rpm * 2 * math.pi / 60


@pytest.mark.parametrize("ramp", [False, True])
def test_a_sinusoid_of_the_drum_angle_gives_its_amplitude_and_phase_every_revolution(
    ramp: bool,
) -> None:
    points = ((0.0, 300.0), (5.0, 900.0)) if ramp else ((0.0, 600.0), (5.0, 600.0))
    times, omega = _speed_profile(points, 5.0)
    revs = Revolutions(times, omega)
    signal = 3.0 + 2.0 * np.cos(revs.phase_rad - 0.4) + 0.5 * np.cos(3 * revs.phase_rad)
    amplitudes = revs.amplitudes(signal[None, :])[0]
    assert revs.count >= 20
    np.testing.assert_allclose(amplitudes, 2.0 * np.exp(-0.4j), atol=0.02 if ramp else 1e-9)


def test_a_lost_sample_spoils_only_its_own_revolution() -> None:
    times, omega = _speed_profile(((0.0, 600.0), (3.0, 600.0)), 3.0)
    revs = Revolutions(times, omega)
    signal = np.cos(revs.phase_rad)
    signal[int(revs.bounds[3]) + 5] = np.nan
    amplitudes = revs.amplitudes(signal[None, :])[0]
    assert np.isnan(amplitudes[3])
    assert np.all(np.isfinite(np.delete(amplitudes, 3)))


def test_the_orbit_frame_does_not_depend_on_where_the_drum_angle_started() -> None:
    phases = np.linspace(0, 2 * math.pi, 7)
    frames = []
    for start in phases:
        shift = np.exp(-1j * start)
        amplitudes = np.array([[1.0 * shift], [-1j * 0.8 * shift], [(3 - 2j) * shift]])
        frames.append(orbit_frame(amplitudes, 0, 1)[:, 0])
    for frame in frames:
        np.testing.assert_allclose(frame, frames[0], atol=1e-12)
    # A forward circular orbit: x real, y a quarter turn behind.
    np.testing.assert_allclose(frames[0][:2] / abs(frames[0][0]), [1.0, -0.8j], atol=1e-12)


def test_holds_skip_their_settling_and_too_short_stretches_are_named() -> None:
    points = ((0.0, 0.0), (4.0, 600.0), (10.0, 600.0), (11.0, 800.0), (13.5, 800.0))
    times, omega = _speed_profile(points, 13.5)
    segments, skipped = find_segments(Revolutions(times, omega), SegmentRules())
    holds = [s for s in segments if s.kind == "hold"]
    assert len(holds) == 1
    assert holds[0].speed_rpm == pytest.approx(600.0, rel=1e-3)
    assert holds[0].start_s == pytest.approx(6.0, abs=0.25)  # 2 s of settling
    assert holds[0].end_s == pytest.approx(10.0, abs=0.11)
    assert [round(s.speed_rpm) for s in skipped] == [800]
    assert "steady for" in skipped[0].reason
    spin_up = [s for s in segments if s.kind == "spin-up"]
    # The rising revolutions above 250 rpm: the ramp to 600 rpm and the one to 800 rpm.
    assert any(s.start_s < 4.0 for s in spin_up)
    assert any(10.0 <= s.start_s < 11.0 for s in spin_up)
    for s in spin_up:
        assert 250 <= s.speed_rpm < 800
        assert s.end_s <= 4.0 or s.start_s >= 10.0


def test_a_slow_hold_is_no_hold_and_says_why() -> None:
    times, omega = _speed_profile(((0.0, 90.0), (8.0, 90.0)), 8.0)
    segments, skipped = find_segments(Revolutions(times, omega), SegmentRules())
    assert segments == []
    assert "below the 200 rpm" in skipped[0].reason


def test_without_spin_up_only_holds_are_segments() -> None:
    times, omega = _speed_profile(((0.0, 0.0), (4.0, 600.0), (10.0, 600.0)), 10.0)
    segments, _ = find_segments(Revolutions(times, omega), SegmentRules(spin_up=False))
    assert [s.kind for s in segments] == ["hold"]
