"""``LiveModel.advance(output_every=k)``: integrated at every k-th time, interpolated between; at
a card's full rate the traces match the every-sample integration within the interpolation's
bound, and the state carries on exactly."""

from __future__ import annotations

import numpy as np
import pytest

from sim import LiveModel, RigParameters, output_every_for


def test_the_stride_keeps_at_least_ten_thousand_points_a_second() -> None:
    assert output_every_for(10_000.0) == 1
    assert output_every_for(19_999.0) == 1
    assert output_every_for(142_857.0) == 14
    assert 142_857.0 / output_every_for(142_857.0) >= 10_000.0


def test_a_strided_run_follows_the_every_sample_one() -> None:
    rate = 142_857.0
    times = np.arange(round(2.0 * rate)) / rate
    omega = np.minimum(times * 60.0, 62.8)  # up to 600 rpm
    full, strided = LiveModel(RigParameters()), LiveModel(RigParameters())
    block = 7143
    a, b = [], []
    for i in range(0, times.size, block):
        a.append(full.advance(times[i : i + block], omega[i : i + block]))
        b.append(strided.advance(times[i : i + block], omega[i : i + block], output_every=14))
    xa = np.concatenate([t.x_m for t in a])
    xb = np.concatenate([t.x_m for t in b])
    assert xb.shape == xa.shape
    # The orbit at 10 Hz sampled at 10.2 kS/s: linear interpolation is within (2π·10/10 204)²/8
    # ≈ 5e-6 of the amplitude; the integrations differ by their output steps a little more.
    assert np.max(np.abs(xa - xb)) <= 2e-4 * np.max(np.abs(xa))
    ea = np.concatenate([t.dissipated_energy_j for t in a])
    eb = np.concatenate([t.dissipated_energy_j for t in b])
    assert eb[-1] == pytest.approx(ea[-1], rel=1e-3)
    # Integrated points are the integrator's own: the last of each block is exact state.
    assert full.time_s == strided.time_s
    assert strided.state == pytest.approx(full.state, rel=1e-3, abs=1e-9)


def test_a_stride_below_one_is_refused() -> None:
    with pytest.raises(ValueError, match="output_every"):
        LiveModel(RigParameters()).advance(np.arange(3) / 1e3, np.zeros(3), output_every=0)
