"""The drift figures of one revolution and the sequential test on them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.analysis.drift import Cusum, describe, figure_names, revolution_figures


def test_the_cusum_decides_on_a_shift_and_dates_it() -> None:
    # σ = 1 %, looking for 6 %: allowance 3 per revolution; h = 20. A shift of −10 % adds 7 a
    # revolution: after 3 revolutions the sum is 21 > 20.
    test = Cusum("damper_r1.force", bias_pct=0.0, sigma_pct=1.0, shift_pct=6.0, h=20.0)
    for _ in range(50):
        assert test.update(0.5) is None  # within the allowance: never
    decisions = [test.update(-10.0) for _ in range(3)]
    assert decisions[:2] == [None, None]
    decision = decisions[2]
    assert decision is not None
    assert decision.shift_pct == pytest.approx(-10.0)
    assert decision.since_revolution == 50
    assert decision.decided_revolution == 52
    assert test.update(-10.0) is None  # once


def test_the_cusum_measures_from_the_fits_bias_in_its_scatter() -> None:
    # A figure the fit found 2 % high: 2 % is its normal; 2 % − 3 % = −1 % is no change of 6 %.
    test = Cusum("energy", bias_pct=2.0, sigma_pct=0.5, shift_pct=6.0, h=20.0)
    assert all(test.update(v) is None for v in [2.0, -1.0, 4.9] * 100)
    with pytest.raises(ValueError, match="scatter"):
        Cusum("orbit", 0.0, 0.0, 6.0, 20.0)


def test_messages_name_the_channel_and_the_figure() -> None:
    assert describe("damper_r1.force", -14.2) == "damper_r1: force 14 % below"
    assert describe("energy", 6.04) == "energy per revolution 6.0 % above"
    assert describe("orbit", -2.0) == "orbit 2.0 % below"
    assert describe("damper_r1.phase", -100 * math.radians(3.0)) == (
        "damper_r1: force phase 3.0° behind"
    )
    assert describe("damper_l1+damper_l2.phase", 100 * math.radians(2.5)) == (
        "damper_l1 and damper_l2 (one axis): force phase 2.5° ahead of"
    )


def test_one_revolutions_figures_against_a_known_answer() -> None:
    n = 400
    phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    model = np.vstack([100.0 * np.cos(phase), 80.0 * np.cos(phase + 1.0)])
    forces = np.vstack([0.9 * 100.0 * np.cos(phase) + 5.0, 80.0 * np.cos(phase + 1.0 + 0.05)])
    orbit_model = np.vstack([4e-3 * np.cos(phase), 5e-3 * np.sin(phase)])
    orbit = 1.02 * orbit_model
    figures = revolution_figures(phase, forces, model, orbit, orbit_model, (11.0, 10.0))
    names = figure_names(["a", "b"])
    assert names == ("a.force", "b.force", "a.phase", "b.phase", "energy", "orbit")
    got = dict(zip(names, figures, strict=True))
    assert got["a.force"] == pytest.approx(-10.0, abs=1e-9)  # the mean (5 N) is no harmonic
    assert got["a.phase"] == pytest.approx(0.0, abs=1e-9)
    assert got["b.force"] == pytest.approx(0.0, abs=1e-9)
    assert got["b.phase"] == pytest.approx(5.0, abs=1e-9)  # 0.05 rad ahead: 100 × rad
    assert got["energy"] == pytest.approx(10.0)
    assert got["orbit"] == pytest.approx(2.0)


def test_the_cells_on_one_axis_have_one_phase() -> None:
    n = 200
    phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    model = np.vstack([np.cos(phase), 2 * np.cos(phase)])
    forces = np.vstack([np.cos(phase + 0.02), 2 * np.cos(phase + 0.05)])
    orbit = np.vstack([np.cos(phase), np.sin(phase)])
    figures = revolution_figures(phase, forces, model, orbit, orbit, None, [[0, 1]])
    names = ("a.force", "b.force", "a+b.phase", "energy", "orbit")
    assert figure_names(["a", "b"], [(0.5, 0.8), (0.5, 0.8)]) == names
    # The group's phase: of the sum of its forces, 1·e^{0.02i} + 2·e^{0.05i} against 3.
    expected = np.angle(np.exp(0.02j) + 2 * np.exp(0.05j))
    assert figures[2] == pytest.approx(100 * expected, rel=1e-9)
