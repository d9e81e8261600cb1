"""The per-revolution comparison of measured and model on known signals, and its summary."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from rig.analysis.comparison import Comparison, _PendingRevolution
from rig.analysis.holds import find_holds, steady_stretches
from rig.analysis.revolution import ForceChannel, RevolutionFigures
from rig.analysis.revolution_log import RevolutionLog
from rig.analysis.run_up import run_up
from rig.analysis.summary import summarise
from sim import half_peak_to_peak

RATE = 10_000.0


def test_revolution_figures_on_known_signals() -> None:
    rpm = 600.0
    w = rpm * 2 * math.pi / 60
    forces = [ForceChannel("damper", "damper", (math.sin(0.5), math.cos(0.5)))]
    comparison = Comparison(RATE, forces, steady_window_s=1.0)
    for b in range(30):
        t = (b * 1000 + np.arange(1000)) / RATE
        phase = w * t
        # Measured: 5 mm lagging 170° in x, 6 mm lagging 160° in y; model 4 mm and 5 mm, 175°.
        x = 5e-3 * np.cos(phase - math.radians(170))
        y = 6e-3 * np.sin(phase - math.radians(160))
        xs = 4e-3 * np.cos(phase - math.radians(175))
        ys = 5e-3 * np.sin(phase - math.radians(175))
        f = 80.0 * np.sin(phase)
        comparison.update(
            b * 1000,
            phase,
            np.full(1000, w),
            x,
            y,
            xs,
            ys,
            np.zeros(1000),
            f[None, :],
            0.9 * f[None, :],
        )
    rev = comparison.revolutions[-1]
    assert rev.speed_rpm == pytest.approx(600.0)
    assert rev.duration_s == pytest.approx(0.1, abs=2e-4)
    assert rev.amplitude_x_measured_mm == pytest.approx(5.0, rel=2e-3)
    assert rev.amplitude_y_model_mm == pytest.approx(5.0, rel=2e-3)
    assert rev.error_x_pct == pytest.approx(-20.0, abs=0.5)
    assert rev.phase_lag_x_measured_deg == pytest.approx(170.0, abs=0.5)
    assert rev.phase_lag_y_measured_deg == pytest.approx(160.0, abs=0.5)
    assert rev.phase_lag_x_model_deg == pytest.approx(175.0, abs=0.5)
    assert rev.forces[0].amplitude_measured_n == pytest.approx(80.0, rel=2e-3)
    assert rev.forces[0].error_pct == pytest.approx(-10.0, abs=0.3)
    assert rev.energy_per_rev_model_j == 0.0
    summary = comparison.running_summary()
    assert summary is not None and summary.steady and 9 <= summary.revolutions <= 11
    assert summary.amplitude_y_measured_mm == pytest.approx(6.0, rel=2e-3)
    final = comparison.final_summary()
    assert final is not None and final.error_y_pct == pytest.approx(-16.7, abs=0.3)
    assert "amplitude x (mm)" in final.table()
    assert summarise([], 1.0) is None


def test_measured_energy_from_damper_force_and_piston_motion() -> None:
    """A damper of constant friction F moving ±A along its axis dissipates 4·F·A a turn."""
    w = 2 * math.pi * 10
    axis = (0.0, 1.0)
    comparison = Comparison(RATE, [ForceChannel("d", "damper", axis)])
    amplitude, friction = 5e-3, 60.0
    for b in range(12):
        t = (b * 1000 + np.arange(1000)) / RATE
        y = amplitude * np.sin(w * t)
        force = friction * np.sign(np.cos(w * t))  # opposes the motion: tension when extending
        comparison.update(
            b * 1000,
            w * t,
            np.full(1000, w),
            np.zeros(1000),
            y,
            np.zeros(1000),
            y,
            np.zeros(1000),
            force[None, :],
            force[None, :],
        )
    rev = comparison.revolutions[-1]
    assert rev.energy_per_rev_measured_j == pytest.approx(4 * friction * amplitude, rel=0.01)


def test_a_stopped_drum_gives_no_revolutions() -> None:
    comparison = Comparison(RATE)
    for b in range(40):
        z = np.zeros(1000)
        comparison.update(
            b * 1000, z + 0.1, z, z, z, z, z, z, np.zeros((0, 1000)), np.zeros((0, 1000))
        )
    assert len(comparison.revolutions) == 0 and comparison.skipped_revolutions >= 1
    assert comparison.final_summary() is None


def test_final_summary_prefers_the_hold_at_speed_to_one_slow_turn() -> None:
    """A short run: one slow distribution turn (0.67 s) and a short hold at 600 rpm (0.5 s).
    The comparison reported is the hold, not the slow turn that lasted longer."""
    slow, fast = 90 * 2 * math.pi / 60, 600 * 2 * math.pi / 60
    t = np.arange(int(1.3 * RATE)) / RATE
    switch = 2 * math.pi / slow + 0.02  # just over one slow turn
    omega = np.where(t < switch, slow, fast)
    phase = np.concatenate([[0.0], np.cumsum(omega[:-1]) / RATE])
    x = 5e-3 * np.cos(phase - math.radians(170))
    y = 6e-3 * np.sin(phase - math.radians(160))
    comparison = Comparison(RATE, steady_window_s=2.0)
    for start in range(0, t.size, 1000):
        part = slice(start, start + 1000)
        n = x[part].size
        comparison.update(
            start,
            phase[part],
            omega[part],
            x[part],
            y[part],
            x[part],
            y[part],
            np.zeros(n),
            np.zeros((0, n)),
            np.zeros((0, n)),
        )
    final = comparison.final_summary()
    assert final is not None
    assert final.speed_rpm == pytest.approx(600.0, rel=0.01) and final.revolutions >= 4
    assert not final.steady  # shorter than the 2 s window, and it says so


def _moving_average(values: np.ndarray, width: int) -> np.ndarray:
    """Causal moving average over ``width`` samples (fewer at the very start)."""
    csum = np.concatenate([[0.0], np.cumsum(values)])
    i = np.arange(values.size)
    low = np.maximum(0, i - width + 1)
    return (csum[i + 1] - csum[low]) / (i + 1 - low)


def _lag_deg(values: np.ndarray, phase: np.ndarray, quarter: float) -> float:
    """How far the once-per-revolution component lags cos(φ − quarter): −arg Σ (v − v̄)·e^(−iφ)."""
    component = np.sum((values - values.mean()) * np.exp(-1j * phase))
    return math.degrees(-float(np.angle(component)) - quarter) % 360.0


def test_figures_of_blocks_of_any_size_equal_a_revolution_by_revolution_reference() -> None:
    """A run-up from 300 to 900 rpm and a hold, with noise, fed in blocks of random sizes: every
    revolution's figures equal those computed one revolution at a time from the whole signal
    (cut where ⌊φ/2π⌋ steps, as the module doc defines a revolution)."""
    rng = np.random.default_rng(11)
    n = int(6.0 * RATE)
    t = np.arange(n) / RATE
    rpm = np.minimum(300.0 + 200.0 * t, 900.0)
    omega = rpm * 2 * math.pi / 60
    phase = 0.3 + np.concatenate([[0.0], np.cumsum(omega[:-1]) / RATE])
    x = 5e-3 * np.cos(phase - 2.9) + 2e-4 + 3e-5 * rng.standard_normal(n)
    y = 6e-3 * np.sin(phase - 2.7) - 1e-4 + 3e-5 * rng.standard_normal(n)
    xs = 4.5e-3 * np.cos(phase - 3.0)
    ys = 5.5e-3 * np.sin(phase - 3.0)
    model_energy = 0.8 * t**1.2
    axes = [(math.sin(0.5), math.cos(0.5)), (-math.sin(0.6), math.cos(0.6))]
    forces = [
        ForceChannel("spring", "spring"),
        ForceChannel("d1", "damper", axes[0]),
        ForceChannel("d2", "damper", axes[1]),
    ]
    measured_forces = np.vstack(
        [
            160.0 + 20.0 * np.sin(phase),
            70.0 * np.tanh(np.cos(phase - 0.4) * 5) + rng.standard_normal(n),
            60.0 * np.tanh(np.cos(phase + 0.3) * 5) + rng.standard_normal(n),
        ]
    )
    model_forces = 0.9 * measured_forces
    comparison = Comparison(RATE, forces)
    at = 0
    while at < n:
        size = int(rng.integers(1, 3000))
        part = slice(at, at + size)
        comparison.update(
            at,
            phase[part],
            omega[part],
            x[part],
            y[part],
            xs[part],
            ys[part],
            model_energy[part],
            measured_forces[:, part],
            model_forces[:, part],
        )
        at += size

    k = np.floor(phase / (2 * math.pi))
    cuts = [0, *(np.flatnonzero(np.diff(k)) + 1).tolist()]
    expected = list(itertools.pairwise(cuts))
    revs = list(comparison.revolutions)
    assert [(r.start_index, r.end_index) for r in revs] == expected
    smooth = [_moving_average(v, 10) for v in (x, y, *measured_forces)]
    pistons = [a[0] * x + a[1] * y for a in axes]
    increments = sum(
        0.5 * (f[1:] + f[:-1]) * np.diff(u)
        for f, u in zip(measured_forces[1:], pistons, strict=True)
    )
    energy = np.concatenate([[0.0], np.cumsum(increments)])
    for rev, (a, b) in zip(revs, expected, strict=True):
        span = slice(a, b)
        p = phase[span]
        assert rev.number == int(k[a])
        assert rev.speed_rpm == pytest.approx(np.mean(rpm[span]), rel=1e-9)
        assert rev.amplitude_x_measured_mm == pytest.approx(
            half_peak_to_peak(smooth[0][span]) * 1e3, rel=1e-9
        )
        assert rev.amplitude_y_model_mm == pytest.approx(
            half_peak_to_peak(ys[span]) * 1e3, rel=1e-9
        )
        assert rev.phase_lag_x_measured_deg == pytest.approx(_lag_deg(x[span], p, 0.0), abs=1e-7)
        assert rev.phase_lag_y_measured_deg == pytest.approx(
            _lag_deg(y[span], p, math.pi / 2), abs=1e-7
        )
        assert rev.phase_lag_x_model_deg == pytest.approx(_lag_deg(xs[span], p, 0.0), abs=1e-7)
        assert rev.phase_lag_y_model_deg == pytest.approx(
            _lag_deg(ys[span], p, math.pi / 2), abs=1e-7
        )
        zm = (x[span] - x[span].mean()) + 1j * (y[span] - y[span].mean())
        zs = (xs[span] - xs[span].mean()) + 1j * (ys[span] - ys[span].mean())
        assert rev.orbit_phase_deg == pytest.approx(
            math.degrees(np.angle(np.vdot(zs, zm))), abs=1e-7
        )
        radius = math.sqrt(np.mean(np.abs(zs) ** 2))
        assert rev.orbit_error_pct == pytest.approx(
            math.sqrt(np.mean(np.abs(zm - zs) ** 2)) / radius * 100, rel=1e-9
        )
        scale = (b - a) / (b - a - 1)
        assert rev.energy_per_rev_measured_j == pytest.approx(
            (energy[b - 1] - energy[a]) * scale, rel=1e-9
        )
        assert rev.energy_per_rev_model_j == pytest.approx(
            (model_energy[b - 1] - model_energy[a]) * scale, rel=1e-9
        )
        for i, figures in enumerate(rev.forces):
            assert figures.amplitude_measured_n == pytest.approx(
                half_peak_to_peak(smooth[2 + i][span]), rel=1e-9
            )
            assert figures.amplitude_model_n == pytest.approx(
                half_peak_to_peak(model_forces[i, span]), rel=1e-9
            )
            assert figures.mean_measured_n == pytest.approx(
                np.mean(measured_forces[i, span]), rel=1e-9
            )
            assert figures.mean_model_n == pytest.approx(np.mean(model_forces[i, span]), rel=1e-9)
    last = revs[-1]
    p = phase[last.start_index : last.end_index]
    grid = p[0] + np.arange(64) * (2 * math.pi / 64)
    assert comparison.last_orbit is not None
    measured_orbit, _ = comparison.last_orbit
    np.testing.assert_allclose(
        measured_orbit[0], np.interp(grid, p, x[last.start_index : last.end_index])
    )


def test_the_log_gives_a_column_from_any_revolution_on_across_its_chunks() -> None:
    log = RevolutionLog([ForceChannel("cell", "spring")])
    rows = np.zeros((2500, log.width))
    rows[:, 0] = np.arange(2500)
    rows[:, 5] = 100.0 + np.arange(2500)  # speed_rpm
    log.extend_rows(rows[:1000])
    log.extend_rows(rows[1000:])
    assert len(log) == 2500 and log[1500].speed_rpm == 1600.0 and log[-1].number == 2499
    for since in (0, 1, 1023, 1024, 1025, 2047, 2048, 2499, 2500):
        np.testing.assert_array_equal(
            log.column("speed_rpm", since), 100.0 + np.arange(since, 2500)
        )
    np.testing.assert_array_equal(log.column("number"), np.arange(2500))
    for since in (0, 1, 1023, 1024, 1025, 2047, 2048, 2049, 2499, 2500):
        np.testing.assert_array_equal(log.rows_since(since), rows[since:])


def _steady_run(comparison: Comparison, rpm: float, seconds: float) -> None:
    w = rpm * 2 * math.pi / 60
    n = int(seconds * RATE)
    for start in range(0, n, 1000):
        t = (start + np.arange(1000)) / RATE
        x = 5e-3 * np.cos(w * t)
        comparison.update(
            start,
            w * t,
            np.full(1000, w),
            x,
            x,
            x,
            x,
            np.zeros(1000),
            np.zeros((0, 1000)),
            np.zeros((0, 1000)),
        )


def test_the_running_summary_takes_every_revolution_of_a_long_window() -> None:
    """3000 rpm: a 2 s window holds 100 revolutions of 20 ms."""
    comparison = Comparison(RATE, steady_window_s=2.0)
    _steady_run(comparison, 3000.0, 3.0)
    revs = list(comparison.revolutions)
    window_start = revs[-1].end_time_s - 2.0 - 1e-9
    expected = [r for r in revs if r.end_time_s - r.duration_s >= window_start]
    summary = comparison.running_summary()
    assert summary is not None and summary.steady
    assert summary.revolutions == len(expected) == 100
    assert summary.start_time_s == pytest.approx(expected[0].end_time_s - expected[0].duration_s)


def test_holds_and_the_run_up_of_the_log_equal_those_of_its_revolutions_as_a_list() -> None:
    comparison = Comparison(RATE, steady_window_s=1.0)
    _steady_run(comparison, 600.0, 2.5)
    assert len(comparison.revolutions) > 20
    as_list = list(comparison.revolutions)
    assert find_holds(comparison.revolutions, 1.0) == find_holds(as_list, 1.0)
    assert len(find_holds(as_list, 1.0)) == 1
    assert run_up(comparison.revolutions) == run_up(as_list)

    def numbers(stretches: list[list[RevolutionFigures]]) -> list[list[int]]:
        return [[r.number for r in stretch] for stretch in stretches]

    assert numbers(steady_stretches(comparison.revolutions)) == numbers(steady_stretches(as_list))


def test_the_last_orbit_is_of_the_latest_revolution_whose_phase_only_increases() -> None:
    w = 600.0 * 2 * math.pi / 60  # 0.1 s a revolution
    n = 5500
    t = np.arange(n) / RATE
    phase = w * t
    phase[4150] = phase[4149]  # a stalled step in the revolution from 0.4 to 0.5 s
    x = 5e-3 * np.cos(phase) + t  # each revolution's orbit sits elsewhere
    zeros = np.zeros((0, n))
    comparison = Comparison(RATE)
    comparison.update(0, phase, np.full(n, w), x, x, x, x, np.zeros(n), zeros, zeros)
    assert [r.start_index for r in comparison.revolutions][-2:] == [3000, 4000]
    assert comparison.last_orbit is not None
    measured, _ = comparison.last_orbit
    # The orbit of the revolution from 0.3 to 0.4 s: its first grid point is its first sample.
    assert measured[0, 0] == pytest.approx(x[3000])


def test_the_pending_revolution_keeps_its_columns_in_order_across_growth_and_cuts() -> None:
    """Blocks appended in place (the buffer growing many times over) and cut at revolution
    boundaries anywhere in a block: the held columns are always the ones since the last cut."""
    rng = np.random.default_rng(8)
    pending = _PendingRevolution(3)
    reference = np.zeros((3, 0))
    counter = 0
    for _ in range(400):
        n = int(rng.integers(0, 700))
        values = np.vstack([np.arange(counter, counter + n) * (r + 1.0) for r in range(3)])
        counter += n
        pending.extend(n)[...] = values
        reference = np.hstack([reference, values])
        if n and rng.random() < 0.5:
            cut = int(rng.integers(0, reference.shape[1] + 1))
            pending.keep_from(cut)
            reference = reference[:, cut:]
        np.testing.assert_array_equal(pending.columns(), reference)
        assert pending.held == reference.shape[1]
