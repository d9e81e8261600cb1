"""The simulated rig wearing during a run: the schedule, the per-damper law, the card's truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from daq import VirtualRig
from daq.simulated.virtual_rig import RigSignals
from daq.simulated.wear import WearChange, WearSchedule
from sim import LiveModel, RigParameters


def test_a_change_acts_from_its_time_at_once_or_linearly() -> None:
    sudden = WearChange(factor=0.8, from_s=10.0)
    gradual = WearChange(factor=0.8, from_s=10.0, over_s=4.0)
    assert [sudden.factor_at(t) for t in (9.99, 10.0, 50.0)] == [1.0, 0.8, 0.8]
    assert gradual.factor_at(9.0) == 1.0
    assert gradual.factor_at(12.0) == pytest.approx(0.9)
    assert gradual.factor_at(14.0) == 0.8


def test_the_schedule_wears_one_damper_or_the_springs() -> None:
    base = RigParameters()
    wear = WearSchedule(
        (WearChange(0.85, 5.0, damper=1), WearChange(0.9, 8.0), WearChange(0.5, 100.0, damper=0))
    )
    assert wear.parameters_at(base, 4.0) is base
    at_6 = wear.parameters_at(base, 6.0)
    assert [d.law_scale for d in at_6.dampers] == [1.0, 0.85, 1.0]
    assert at_6.spring_stiffness_n_m == base.spring_stiffness_n_m
    at_9 = wear.parameters_at(base, 9.0)
    assert at_9.spring_stiffness_n_m == pytest.approx(0.9 * base.spring_stiffness_n_m)


def _motion(params: RigParameters) -> np.ndarray:
    times = np.arange(1, 20_001) * 1e-4
    omega = np.full(times.size, 600.0 * 2 * np.pi / 60)
    trace = LiveModel(params, initial_omega_rad_s=float(omega[0])).advance(times, omega)
    return np.vstack((trace.x_m, trace.y_m, trace.damper_forces_n))


def test_dampers_on_one_axis_act_with_the_sum_of_their_factors() -> None:
    # 1R2L: the two left dampers share an axis. Factors 0.5 and 1.0 move the tub exactly as
    # 0.75 and 0.75 do, and as the whole law scaled by 0.75 on the left would; each cell reads
    # its own factor times the law.
    base = RigParameters()
    r, left = base.dampers[0], base.dampers[1]
    uneven = dataclasses.replace(
        base,
        dampers=(
            r,
            dataclasses.replace(left, law_scale=0.5),
            dataclasses.replace(left, law_scale=1.0),
        ),
    )
    even = dataclasses.replace(
        base,
        dampers=(r, *[dataclasses.replace(left, law_scale=0.75)] * 2),
    )
    a, b = _motion(uneven), _motion(even)
    np.testing.assert_allclose(a[:2], b[:2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a[3], 0.5 / 0.75 * b[3], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a[4], 1.0 / 0.75 * b[4], rtol=1e-9, atol=1e-9)
    # All dampers at one factor is the law itself scaled (an independent path: DamperLaw.scaled).
    scaled_all = dataclasses.replace(
        base, dampers=tuple(dataclasses.replace(d, law_scale=0.8) for d in base.dampers)
    )
    c, d = (
        _motion(scaled_all),
        _motion(dataclasses.replace(base, damper_law=base.damper_law.scaled(0.8))),
    )
    np.testing.assert_allclose(c[:2], d[:2], rtol=0, atol=1e-11)  # m
    np.testing.assert_allclose(c[2:], d[2:], rtol=0, atol=1e-6)  # N


def _signals(wear: WearSchedule) -> RigSignals:
    rig = VirtualRig(true_parameters=RigParameters(), wear=wear)
    inputs = ("ai0", "ai1", "ai2", "ai3", "ai4", "ai5", "ai6")
    signals = RigSignals(rig, inputs, None, sample_rate_hz=10_000.0, setpoint_volts_per_rpm=0.01)
    signals.command(0.0, 6.0, True)  # 600 rpm
    return signals


def test_the_cards_damper_cell_reads_the_worn_law_from_its_time_on() -> None:
    worn = _signals(WearSchedule((WearChange(0.85, 8.0, damper=0, name="damper_r1"),)))
    plain = _signals(WearSchedule())
    block = 500
    for first in range(0, 80_000, block):  # up to 8.0 s: the same rig
        a, b = np.empty((7, block)), np.empty((7, block))
        worn.produce(first, a)
        plain.produce(first, b)
        np.testing.assert_array_equal(a, b)
    a, b = np.empty((7, block)), np.empty((7, block))
    worn.produce(80_000, a)
    plain.produce(80_000, b)
    # One sample after the change the piston's velocity has hardly moved: the cell reads 0.85
    # of the force; the left cells read their own law.
    assert a[4, 0] / b[4, 0] == pytest.approx(0.85, rel=0.01)
    assert a[5, 0] / b[5, 0] == pytest.approx(1.0, rel=0.01)
    assert worn.model.params.dampers[0].law_scale == 0.85
