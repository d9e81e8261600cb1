"""The drum speed: from the orbit (whole turns timed), the tach and the speed monitor on known
signals; the LVDT estimate on a simulated spin-up against the simulated drive's true speed.

On the spin-up, the simulated card's drive speed is read from its analog speed monitor (ai7),
wired on the card but not given to the session, which must estimate the speed from the LVDTs'
orbit."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from daq import Block, ManualClock, SpeedInput, open_card
from rig.analysis.speed.estimate import MonitorSpeed, TachSpeed
from rig.analysis.speed.orbit import OrbitSpeed, orbit_phase_offset
from rig.analysis.speed.order import OrderSpeed
from rig.config import load_config, simulated_rig
from rig.config.profiles import for_run_length
from rig.session import Session
from sim import RPM_PER_RAD_S


class MonitorTap:
    """A card whose speed-monitor row is kept aside (the truth) as blocks are read."""

    def __init__(self, card: Any, row_name: str, volts_per_rpm: float) -> None:
        self.card = card
        self.row = card.channel_names.index(row_name)
        self.volts_per_rpm = volts_per_rpm
        self.truth: list[np.ndarray] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.card, name)

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        block: Block | None = self.card.read_block(timeout_s)
        if block is not None:
            self.truth.append(block.volts[self.row] / self.volts_per_rpm)
        return block


@pytest.mark.parametrize("slow_first_block", [False, True], ids=["fast", "real-time-slow-start"])
def test_orbit_speed_tracks_the_true_drum_speed_through_a_spin_up(slow_first_block: bool) -> None:
    """As fast as possible; and in real time (on a manual clock) with a first block that takes
    0.4 s to process, as the model's first call does on a real machine: the drive then starts
    late, and the estimate must know it."""
    config = load_config()
    clock = ManualClock()
    monitor = SpeedInput(kind="monitor", name="speed_monitor", physical_channel="ai7")
    seconds = 6.0
    samples = round(seconds * config.sample_rate_hz)
    card, outputs = open_card(
        dataclasses.replace(config, speed_input=monitor).acquisition("sim", samples),
        "sim",
        clock=clock,
        realtime=slow_first_block,
        rig=simulated_rig(config),
    )
    tap = MonitorTap(card, "speed_monitor", monitor.volts_per_rpm)
    # `hwm acquire --rpm 600 --seconds 6`: the profile asks 250 rpm/s, the drive does 150.
    session = Session(
        config,
        tap,
        outputs,
        profile=for_run_length(600.0, seconds),
        samples_expected=samples,
        now=clock.now,
    )
    estimates: list[tuple[np.ndarray, str]] = []
    process = session._process

    def keep(block: Block) -> None:
        if slow_first_block and block.first_index == 0:
            clock.advance(0.4)
        process(block)
        speed = session.speed.last
        assert speed is not None
        estimates.append((speed.omega_rad_s * RPM_PER_RAD_S, speed.source))

    session._process = keep  # type: ignore[method-assign]
    result = session.run()
    assert result.ok
    truth = np.concatenate(tap.truth)
    estimate = np.concatenate([e for e, _ in estimates])
    sources = np.concatenate([np.full(e.size, s) for e, s in estimates])
    spinning = truth > 200.0
    error = np.abs(estimate - truth) / np.maximum(truth, 1.0)
    assert np.max(error[spinning]) < 0.05  # was 115 %: the setpoint ran ahead of the drum
    # the orbit does the measuring, not the prior: most of the ramp above 300 rpm and the hold
    ramp = (truth > 300.0) & (truth < 590.0)
    assert np.mean(sources[ramp] == "orbit") > 0.6
    at_speed = int(np.flatnonzero(truth > 599.0)[0])  # 4.0 s, or 4.4 s after the slow start
    assert np.all(sources[at_speed + 3000 :] == "orbit")
    # once the estimate's windows (3 turns, its centre's 1 s) have left the ramp: exact but for
    # the monitor's own noise (±0.4 rpm)
    hold = slice(at_speed + 5000, None)
    assert truth[hold].size >= 5000
    assert np.max(error[hold]) < 0.005 and np.mean(error[hold]) < 0.001


def test_an_orbit_far_from_the_drives_speed_is_rejected_unless_it_persists() -> None:
    rate = 10_000.0
    speed = OrbitSpeed(rate)
    w = 600.0 / RPM_PER_RAD_S

    def feed(blocks: range, prior_rpm: float) -> list[str]:
        sources = []
        for k in blocks:
            t = (k * 1000 + np.arange(1000)) / rate
            x, y = 4e-3 * np.cos(w * t), 5e-3 * np.sin(w * t)
            prior = np.full(1000, prior_rpm / RPM_PER_RAD_S)
            sources.append(speed.update(t, x, y, prior, prior=True).source)
        return sources

    # the drive should be at 400 rpm: an orbit at 600 rpm is not believed at first...
    first = feed(range(10), 400.0)
    assert first[-1] == "setpoint" and speed.rejected > 0 and speed.disagreement is None
    # ...but one that stays at 600 rpm for a second is the drum's speed
    later = feed(range(10, 30), 400.0)
    assert later[-1] == "orbit" and speed.disagreement is not None
    assert speed.disagreement == pytest.approx((600.0, 400.0))
    # 1.7 % off the drive's speed in steady spin: within tolerance, measured exactly once
    # converged (the offset from the prior follows with a 1.5 s time constant)
    feed(range(30, 360), 590.0)
    assert speed.disagreement is None
    t = (360_000 + np.arange(1000)) / rate
    result = speed.update(
        t,
        4e-3 * np.cos(w * t),
        5e-3 * np.sin(w * t),
        np.full(1000, 590 / RPM_PER_RAD_S),
        prior=True,
    )
    assert result.source == "orbit" and abs(result.rpm - 600.0) < 1e-6


def test_a_drive_off_its_setpoint_is_measured_and_reported() -> None:
    """A drive whose setpoint scale is 25 % off turns the drum at 480 rpm when asked for 600:
    beyond the estimate's tolerance of the prior, but steady, so the orbit is believed (and
    said to be) rather than the model run at a speed the drum does not have."""
    config = load_config()
    seconds = 9.0
    samples = round(seconds * config.sample_rate_hz)
    rig = simulated_rig(config)
    rig = dataclasses.replace(rig, drive=dataclasses.replace(rig.drive, volts_per_rpm=0.0125))
    card, outputs = open_card(
        config.acquisition("sim", samples), "sim", clock=ManualClock(), realtime=False, rig=rig
    )
    session = Session(
        config, card, outputs, profile=for_run_length(600.0, seconds), samples_expected=samples
    )
    result = session.run()
    assert result.ok
    notes = [e for e in result.events if e.kind == "speed"]
    assert len(notes) == 1 and "turns at 480 rpm (LVDT orbit), not the 600 rpm" in notes[0].message
    assert session.snapshot().speed_source == "orbit"
    assert session.snapshot().speed_rpm == pytest.approx(480.0, rel=1e-3)
    assert result.summary is not None and result.summary.speed_rpm == pytest.approx(480, rel=2e-3)


RATE = 10_000.0


def _orbit(rpm: float, blocks: int, amplitude: tuple[float, float] = (4.5e-3, 5.4e-3)) -> list:
    w = rpm * 2 * math.pi / 60
    out = []
    for b in range(blocks):
        t = (b * 1000 + np.arange(1000)) / RATE
        # An ellipse with a second harmonic: its angle does not advance uniformly.
        x = amplitude[0] * np.cos(w * t + 3) + 3e-4 * np.cos(2 * w * t) + 1e-3
        y = amplitude[1] * np.sin(w * t + 2.7) - 2e-3
        out.append((t, x, y))
    return out


@pytest.mark.parametrize("rpm", [300.0, 600.0, 800.0, 1200.0])
def test_orbit_speed_times_whole_turns(rpm: float) -> None:
    estimator = OrbitSpeed(RATE)
    for t, x, y in _orbit(rpm, 25):
        estimate = estimator.update(t, x, y, np.zeros(t.size))
    assert estimate.source == "orbit" and estimate.measured
    assert estimate.rpm == pytest.approx(rpm, rel=5e-4)


@pytest.mark.parametrize("rate", [RATE, 142_857.0], ids=["10k", "full-rate"])
def test_with_a_prior_the_orbit_s_kept_samples_time_whole_turns(rate: float) -> None:
    """The angle taken at the ~1 kHz samples only: an elliptic orbit with a second harmonic at
    1200 rpm (the angle advances unevenly, 7° between kept samples) in blocks of 50 ms, the
    prior 3 % off: the estimate converges to the orbit's own speed within 0.05 % (its
    departure from the prior followed with a 1.5 s time constant: 8 s)."""
    w = 1200.0 / RPM_PER_RAD_S
    n = round(rate / 20)
    estimator = OrbitSpeed(rate)
    for b in range(160):
        t = (b * n + np.arange(n)) / rate
        x = 4.5e-3 * np.cos(w * t + 3) + 3e-4 * np.cos(2 * w * t) + 1e-3
        y = 5.4e-3 * np.sin(w * t + 2.7) - 2e-3
        estimate = estimator.update(t, x, y, np.full(n, 1.03 * w), prior=True)
    assert estimate.source == "orbit"
    assert estimate.rpm == pytest.approx(1200.0, rel=5e-4)


def test_a_stuck_tub_falls_back_to_the_setpoint() -> None:
    estimator = OrbitSpeed(RATE, min_orbit_m=3e-4)
    rng = np.random.default_rng(0)
    for b in range(20):
        t = (b * 1000 + np.arange(1000)) / RATE
        noise = 1e-5 * rng.standard_normal((2, 1000))
        estimate = estimator.update(t, noise[0], noise[1], np.full(1000, 9.42))
    assert estimate.source == "setpoint" and not estimate.measured
    assert estimate.rpm == pytest.approx(90.0, rel=1e-3)


def test_tach_and_monitor() -> None:
    assert TachSpeed(2.0).update(np.array([20.0])).rpm == pytest.approx(600.0)
    assert TachSpeed(1.0).update(np.array([-1.0])).rpm == 0.0
    assert MonitorSpeed(0.01).update(np.array([6.0])).rpm == pytest.approx(600.0)


def test_orbit_phase_offset_sign() -> None:
    t = np.arange(1000) / RATE
    w = 2 * math.pi * 10
    lead, radius = orbit_phase_offset(
        np.cos(w * t + 0.3), np.sin(w * t + 0.3), np.cos(w * t), np.sin(w * t)
    )
    assert lead == pytest.approx(0.3, abs=1e-6) and radius == pytest.approx(1.0, rel=1e-3)


# The order estimate (no prior): synthetic channels whose drum angle is known exactly.
ORDER_RATE = 10_000.0
ORDER_BLOCK = 500


def _drum(rpm_points: tuple[tuple[float, float], ...], seconds: float, rate: float) -> np.ndarray:
    """The drum angle (rad) at every sample of a piecewise-linear speed profile."""
    t = np.arange(round(seconds * rate)) / rate
    times, rpm = zip(*rpm_points, strict=True)
    omega = np.interp(t, times, rpm) / RPM_PER_RAD_S
    return np.asarray(np.cumsum(omega) / rate, dtype=np.float64)


def _channels(
    phase: np.ndarray, rate: float, seed: int, *, orbit_m: float = 4e-3, ringing_hz: float = 0.0
) -> np.ndarray:
    """LVDT x, y (m) and two damper cells (N) driven by the drum angle, the orbit's size growing
    with the speed as the unbalance force does, with the tub's free vibration at its natural
    frequencies (0.5 Hz in x, 2.9 Hz in y) decaying after each start, the cells' friction
    square wave and the simulated card's noise (10 µm, 0.15 N a sample)."""
    t = np.arange(phase.size) / rate
    omega = np.gradient(phase, 1.0 / rate)
    size = np.minimum(omega / (600.0 / RPM_PER_RAD_S), 1.0) ** 2
    free = np.exp(-t)
    x = orbit_m * size * np.cos(phase) + 3e-4 * free * np.sin(2 * math.pi * 0.5 * t)
    y = 1.2 * orbit_m * size * np.sin(phase - 0.4) + 2e-4 * free * np.sin(2 * math.pi * 2.9 * t)
    force = 30.0 * np.minimum(size * 30.0, 1.0)
    cells = [force * np.sign(np.cos(phase + lag)) for lag in (0.3, 2.0)]
    if ringing_hz:
        cells[0] = 5.0 * np.sin(2 * math.pi * ringing_hz * t)
    rows = np.vstack([x, y, *cells])
    noise = np.random.default_rng(seed).standard_normal(rows.shape)
    return rows + noise * np.array([[1e-5], [1e-5], [0.15], [0.15]])


def _run_order(rows: np.ndarray, rate: float, block: int) -> tuple[np.ndarray, list[str]]:
    estimator = OrderSpeed(rate)
    omega, sources = [], []
    for start in range(0, rows.shape[1] - block + 1, block):
        t = (start + np.arange(block)) / rate
        estimate = estimator.update(t, rows[:, start : start + block])
        omega.append(estimate.omega_rad_s)
        sources.append(estimate.source)
    return np.concatenate(omega), sources


@pytest.mark.parametrize(
    "profile",
    [
        ((0.0, 0.0), (2.0, 90.0), (5.0, 90.0), (8.0, 600.0), (12.0, 600.0)),
        ((0.0, 0.0), (1.0, 150.0), (6.0, 150.0), (7.0, 300.0), (12.0, 300.0)),
        ((0.0, 0.0), (4.0, 600.0), (6.0, 600.0), (9.0, 150.0), (16.0, 150.0)),
        (
            (0.0, 0.0),
            (3.0, 400.0),
            (6.0, 400.0),
            (8.0, 0.0),
            (10.0, 0.0),
            (13.0, 500.0),
            (18.0, 500.0),
        ),
    ],
    ids=[
        "spin-up-from-a-held-tub",
        "holds-at-low-speed",
        "spin-down-through-resonance",
        "stopped-and-started-again",
    ],
)
def test_the_order_estimate_counts_the_drum_s_turns(
    profile: tuple[tuple[float, float], ...],
) -> None:
    """The turns the estimate integrates against the drum's own, within 2 % (about a turn of 40
    to 80: the first turn from rest, before there are two turns to measure, is not counted),
    through ramps, holds and the tub's free vibration; the speed at the end of the last hold
    within 1 % (a turn missed at a change of ramp is handed back at up to a tenth of the speed
    for a few seconds)."""
    phase = _drum(profile, profile[-1][0], ORDER_RATE)
    omega, sources = _run_order(_channels(phase, ORDER_RATE, 11), ORDER_RATE, ORDER_BLOCK)
    turns = float(np.sum(omega)) / ORDER_RATE / (2 * math.pi)
    true_turns = float(phase[omega.size - 1]) / (2 * math.pi)
    assert turns == pytest.approx(true_turns, rel=0.02)
    assert sources[-1] == "orbit"
    assert omega[-1] * RPM_PER_RAD_S == pytest.approx(profile[-1][1], rel=0.01)


def test_the_order_estimate_is_the_same_at_the_card_s_full_rate() -> None:
    """At 142 857 S/s (blocks of 7143, not a whole number of the 571-sample means) and at
    10 kS/s the same drum gives the same turns within 0.2 %."""
    profile = ((0.0, 0.0), (2.0, 90.0), (4.0, 90.0), (7.0, 500.0), (8.0, 500.0))
    counts = []
    for rate, block in ((ORDER_RATE, ORDER_BLOCK), (142_857.0, 7143)):
        phase = _drum(profile, 8.0, rate)
        omega, _ = _run_order(_channels(phase, rate, 5), rate, block)
        counts.append(float(np.sum(omega[: 150 * block])) / rate / (2 * math.pi))  # 7.5 s
    assert counts[1] == pytest.approx(counts[0], rel=2e-3)


def test_noise_and_a_cell_ringing_alone_give_no_order_speed() -> None:
    """A tub at rest: the LVDTs' noise, and one load cell ringing at 20 Hz (a damper's
    stick-slip) that the orbit does not share."""
    phase = np.zeros(round(6.0 * ORDER_RATE))
    rows = _channels(phase, ORDER_RATE, 2, ringing_hz=20.0)
    omega, sources = _run_order(rows, ORDER_RATE, ORDER_BLOCK)
    assert set(sources) == {"setpoint"} and not np.any(omega)


def test_a_drum_that_stops_reads_zero_again() -> None:
    """Up to 400 rpm, then braked to rest at 6.5 s: the estimate follows it down and reads 0
    (the fallback) within a second of the stop; the turns on the way within 2 %."""
    profile = ((0.0, 0.0), (3.0, 400.0), (5.0, 400.0), (6.5, 0.0), (10.0, 0.0))
    phase = _drum(profile, 10.0, ORDER_RATE)
    omega, sources = _run_order(_channels(phase, ORDER_RATE, 8), ORDER_RATE, ORDER_BLOCK)
    stopped = round(7.5 * ORDER_RATE / ORDER_BLOCK)
    assert set(sources[stopped:]) == {"setpoint"} and not np.any(omega[stopped * ORDER_BLOCK :])
    turns = float(np.sum(omega)) / ORDER_RATE / (2 * math.pi)
    assert turns == pytest.approx(float(phase[-1]) / (2 * math.pi), rel=0.02)
