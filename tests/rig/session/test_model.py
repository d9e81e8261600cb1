"""The model stage's phase correction: spread over the next block as a speed, the model's drum
angle continuous, so the phase-locked model has no lines at the block rate's sidebands (a step
of the drum angle once a block put them at 0.5× and 2.5× the spin at 800 rpm); and how that
correction is applied, on hand-made blocks with a scripted lock."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from daq import Block
from rig.analysis.speed.estimate import SpeedEstimate
from rig.config.profiles import ramp_hold
from rig.session.context import BlockContext
from rig.session.model import MAX_CORRECTION_FRACTION, ModelStage
from tests.rig.session_helpers import config_with, sim_session

BLOCK_RATE_HZ = 20.0  # the session's 1/20 s blocks
# A line stands out of the spectrum's floor near it: Hann leakage of the 1× line and the
# model's own noise, 1e-6–5e-6 of the 1× line 0.2–1.5× of the spin away from it.
LINE_LIMIT = 1e-5


def _amplitude_at(x: np.ndarray, rate_hz: float, frequency_hz: float) -> float:
    """The amplitude of ``x``'s component at ``frequency_hz`` (Hann window, A for a sine of A)."""
    window = np.hanning(x.size)
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * window)) * 2.0 / window.sum()
    frequencies = np.fft.rfftfreq(x.size, 1.0 / rate_hz)
    return float(np.max(spectrum[np.abs(frequencies - frequency_hz) <= 0.3]))


def _locked_model_x(rpm: float) -> tuple[np.ndarray, float]:
    """The session's model x over the last 8 s of a 10 s hold at ``rpm`` on the simulated card
    (the bundled rig, phase-locked all the way), and the sample rate."""
    config = config_with()
    ramp_s = rpm / 150.0
    session, _, _ = sim_session(
        config, ramp_s + 10.0, None, profile=ramp_hold(rpm, ramp_s=ramp_s, hold_s=10.0)
    )
    stage = session.model_stage
    process = stage.process
    parts: list[np.ndarray] = []
    times: list[np.ndarray] = []

    def keep(block: BlockContext) -> Any:
        reports = process(block)
        assert block.trace is not None
        parts.append(block.trace.x_m.copy())
        times.append(block.trace.times_s.copy())
        return reports

    stage.process = keep  # type: ignore[method-assign]
    session.run()
    assert stage.phase_lock.last_error_rad == pytest.approx(0.0, abs=math.radians(0.5))
    t = np.concatenate(times)
    return np.concatenate(parts)[t > t[-1] - 8.0], config.sample_rate_hz


@pytest.mark.parametrize(
    ("rpm", "orders"),
    [
        # 13.33 Hz: the block rate, 20 Hz, is 1.5× the spin, its sidebands 0.5× and 2.5×; a
        # step once a block gave 0.5× at 8.0e-5 of the 1× line (2.2e-6 spread), 2.5× at 3.3e-6
        # (1.3e-7), 1.5× at 2.8e-6 (2.2e-6).
        (800.0, (0.5, 1.5, 2.5)),
        # 16.67 Hz: the sidebands at 3.33 Hz = 0.2× and 36.67 Hz = 2.2×: a step once a block
        # gave 5.5e-4 and 5.5e-6 (2.6e-7 and 1.2e-7 spread). At 600 rpm (10 Hz) they fall on
        # 1× and 3×, the spin's own orders, so no speed between shows them better than these.
        (1000.0, (abs(BLOCK_RATE_HZ - 1000.0 / 60.0) / (1000.0 / 60.0), 2.2)),
    ],
)
def test_the_phase_locked_model_has_no_line_at_the_block_rates_sidebands(
    rpm: float, orders: tuple[float, ...]
) -> None:
    x, rate = _locked_model_x(rpm)
    spin = rpm / 60.0
    main = _amplitude_at(x, rate, spin)
    assert main > 3e-3
    for order in orders:
        ratio = _amplitude_at(x, rate, order * spin) / main
        assert ratio < LINE_LIMIT, f"{order:.2f}× the spin: {ratio:.1e} of the 1× line"


class _ScriptedLock:
    """Stands in for the phase lock: asks for the next of ``angles`` after each block, then
    for nothing."""

    def __init__(self, angles: list[float]) -> None:
        self.angles = list(angles)
        self.last_error_rad = math.nan

    def update(self, *args: Any) -> float:
        return self.angles.pop(0) if self.angles else 0.0


OMEGA = 600.0 * 2 * math.pi / 60.0
RATE = 10_000.0


def _block(config: Any, first: int, n: int, omega: float = OMEGA) -> BlockContext:
    """A block context after calibrate and speed: the tub's sensors at zero, the drum at
    ``omega``."""
    names = tuple(c.name for c in config.channels)
    volts = np.zeros((len(names), n))
    ctx = BlockContext(Block(first, RATE, names, volts), 0.0, np.zeros(n), np.zeros(n), True)
    ctx.si = volts.copy()
    ctx.units = volts.copy()
    ctx.speed = SpeedEstimate(np.full(n, omega), "setpoint", False)
    return ctx


def _run(angles: list[float], lengths: list[int]) -> tuple[np.ndarray, np.ndarray]:
    config = config_with()
    stage = ModelStage(config, RATE)
    stage.phase_lock = _ScriptedLock(angles)  # type: ignore[assignment]
    first = 0
    times, phases = [], []
    for n in lengths:
        ctx = _block(config, first, n)
        stage.process(ctx)
        assert ctx.trace is not None
        times.append(ctx.trace.times_s)
        phases.append(ctx.trace.phase_rad)
        first += n
    return np.concatenate(times), np.concatenate(phases)


def test_the_correction_is_turned_over_the_next_block_with_the_drum_angle_continuous() -> None:
    # blocks of another length among them
    angles = [0.02, -0.01, 0.03, 0.0, 0.015, 0.0]
    lengths = [500, 500, 200, 800, 500, 500]
    t, phase = _run(angles, lengths)
    ends = np.cumsum(lengths) - 1
    # the first block runs at the block's speed: nothing was asked before it
    assert phase[ends[0]] == pytest.approx(OMEGA * t[ends[0]], abs=1e-9)
    # after each block the drum has turned every angle asked before it, to the half sample
    # the change of speed is spread over at the block's start
    for k in range(1, len(lengths)):
        turned = phase[ends[k]] - OMEGA * t[ends[k]]
        assert turned == pytest.approx(sum(angles[:k]), abs=0.03 / RATE * OMEGA)
    # no step anywhere: each sample's increment is the block's speed plus the correction's
    # (at most 0.03 rad over 200 samples, 15e-5 rad a sample, against a step of 0.02 rad)
    steps = np.diff(phase) - OMEGA * np.diff(t)
    assert np.max(np.abs(steps)) < 2e-4
    # the lock idle after the fourth block: the fifth at the block's speed again (after the
    # interval from the fourth's last sample, over which the speed goes back)
    idle = slice(ends[3] + 1, ends[4])
    assert np.max(np.abs(steps[idle])) < 1e-12


def test_a_large_correction_is_held_to_a_fraction_of_the_speed_and_not_carried_on() -> None:
    t, phase = _run([2.0, 0.0], [500, 500, 500])
    ends = np.array([499, 999, 1499])
    turned = phase[ends] - OMEGA * t[ends]
    # over the second block at most 20 % faster than the drum (the last half sample of it at
    # the start of the third); nothing more after it
    held = MAX_CORRECTION_FRACTION * OMEGA * 0.05
    assert turned[1] == pytest.approx(held, rel=2e-3)
    assert turned[2] == pytest.approx(held, rel=1e-9)
    assert np.all(np.diff(phase) > 0.0)
