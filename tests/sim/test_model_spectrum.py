"""The model's spectrum: lines at the spin's orders only, and where the 0.5× / 1.5× lines once seen
in a live run at 800 rpm came from, a phase step once a block (docs/model.md, "Streaming"; the
session's phase lock now turns its correction over a block: tests/rig/session/test_model.py)."""

from __future__ import annotations

import numpy as np

from sim import LiveModel, RigParameters

RATE_HZ = 2000.0
BLOCK_S = 0.05  # the session's 1/20 s blocks
RPM = 800.0  # 13.33 Hz: the block rate, 20 Hz, is 1.5× the spin, and 20 − 13.33 Hz is 0.5×


def _amplitude_at(x: np.ndarray, frequency_hz: float) -> float:
    """The amplitude of ``x``'s component at ``frequency_hz`` (Hann window, A for a sine of A)."""
    window = np.hanning(x.size)
    spectrum = np.abs(np.fft.rfft((x - x.mean()) * window)) * 2.0 / window.sum()
    frequencies = np.fft.rfftfreq(x.size, 1.0 / RATE_HZ)
    near = np.abs(frequencies - frequency_hz) <= 0.3
    return float(np.max(spectrum[near]))


def _run_in_blocks(shift_per_block_rad: float) -> np.ndarray:
    """12 s at 800 rpm in 1/20 s blocks, the drum turned by the shift after each block (as the
    live comparison's phase lock does); x over the last 8 s."""
    model = LiveModel(RigParameters())
    omega = RPM * np.pi / 30.0
    per_block = round(BLOCK_S * RATE_HZ)
    parts = []
    for b in range(round(12.0 / BLOCK_S)):
        times = (b * per_block + np.arange(1, per_block + 1)) / RATE_HZ
        parts.append(model.advance(times, np.full(per_block, omega)).x_m)
        model.shift_phase(shift_per_block_rad)
    return np.concatenate(parts)[-round(8.0 * RATE_HZ) :]


def test_the_model_in_blocks_has_no_line_at_half_or_one_and_a_half_times_the_spin() -> None:
    x = _run_in_blocks(0.0)
    spin = RPM / 60.0
    main = _amplitude_at(x, spin)
    assert main > 4e-3
    for order in (0.5, 1.5):
        assert _amplitude_at(x, order * spin) < 1e-5 * main


def test_a_phase_step_each_block_makes_the_lines_at_the_block_rate_and_its_alias() -> None:
    # 2 mrad a block, the size of the phase lock's corrections: a phase modulation at the
    # block rate, whose sidebands fall at |13.33 − 20| Hz = 0.5× (and 33.3 Hz = 2.5×), and a
    # response to each step repeating at 20 Hz = 1.5×.
    spin = RPM / 60.0
    steady = _run_in_blocks(0.0)
    stepped = _run_in_blocks(2e-3)
    assert _amplitude_at(stepped, 0.5 * spin) > 300 * _amplitude_at(steady, 0.5 * spin)
    assert _amplitude_at(stepped, 0.5 * spin) > 1e-3 * _amplitude_at(stepped, spin)
    assert _amplitude_at(stepped, 1.5 * spin) > 5 * _amplitude_at(steady, 1.5 * spin)
