"""The exact-stick kernel's events (sim/kernel_stick.py): where in a step a mode ends (a slipping
piston's velocity reaching 0, a stuck group's holding force reaching its capacity), located on
the step's cubic Hermite interpolant, and the outputs interpolated on a step. A step comes as
one array of 4 states' rows: its start, the rates there, its end and the rates there."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from sim.kernel_cache import kernel_function
from sim.kernel_layout import (
    EVENT_BRACKET_SAMPLES,
    EVENT_ROOT_ITERATIONS,
    STATE_SIZE,
)
from sim.kernel_stick_forces import capacity, rates_at_phase, slip_force

FloatArray = npt.NDArray[np.float64]


@kernel_function(nogil=True, error_model="numpy", inline="always")
def hermite(theta: float) -> tuple[float, float, float, float]:
    t2 = theta * theta
    t3 = t2 * theta
    return 2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + theta, -2.0 * t3 + 3.0 * t2, t3 - t2


@kernel_function(nogil=True, error_model="numpy", inline="always")
def velocity_along(
    theta: float,
    h: float,
    step: FloatArray,
    ex: float,
    ey: float,
) -> float:
    """A piston's velocity on the step's cubic Hermite interpolant at ``theta`` ∈ [0, 1]."""
    start, k_start, end, k_end = step[0], step[1], step[2], step[3]
    h00, h10, h01, h11 = hermite(theta)
    vx = h00 * start[2] + h10 * h * k_start[2] + h01 * end[2] + h11 * h * k_end[2]
    vy = h00 * start[3] + h10 * h * k_start[3] + h01 * end[3] + h11 * h * k_end[3]
    return vx * ex + vy * ey


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def velocity_zero(
    h: float,
    step: FloatArray,
    ex: float,
    ey: float,
    mode: float,
) -> float:
    """The fraction of the step at which mode·v first reaches 0 (it is ≥ 0 at the start and < 0
    at the end), to 1e-15 of the step, on the side where it is < 0. The interpolant is sampled
    first so that a piston that set off from rest at the step's start is not found at its start
    again; in the sample interval where it changes sign, regula falsi (Illinois variant: a few
    evaluations of the cubic where bisection took 46)."""
    low = 0.0
    high = 1.0
    f_low = mode * velocity_along(0.0, h, step, ex, ey)
    f_high = -1.0
    for i in range(1, EVENT_BRACKET_SAMPLES + 1):
        theta = i / EVENT_BRACKET_SAMPLES
        value = mode * velocity_along(theta, h, step, ex, ey)
        if value < 0.0:
            high = theta
            f_high = value
            break
        low = theta
        f_low = value
    side = 0  # which end the last iterate replaced: -1 low, +1 high
    for _ in range(EVENT_ROOT_ITERATIONS):
        if high - low <= 1e-15:
            break
        theta = (low * f_high - high * f_low) / (f_high - f_low)
        if not low < theta < high:
            theta = 0.5 * (low + high)
        value = mode * velocity_along(theta, h, step, ex, ey)
        if value < 0.0:
            high = theta
            f_high = value
            if side == 1:
                f_low *= 0.5
            side = 1
        else:
            low = theta
            f_low = value
            if side == -1:
                f_high *= 0.5
            side = -1
    return high


@kernel_function(nogil=True, error_model="numpy", inline="always")
def hermite_state(
    theta: float,
    h: float,
    step: FloatArray,
    probe: FloatArray,
) -> tuple[float, float, float, float]:
    """The positions and velocities at ``theta`` ∈ [0, 1] of a step on its cubic Hermite
    interpolant (positions from positions and velocities, velocities from velocities and
    accelerations) into ``probe``; returns the interpolant's weights there."""
    start, k_start, end, k_end = step[0], step[1], step[2], step[3]
    h00, h10, h01, h11 = hermite(theta)
    for n in range(2):
        probe[n] = h00 * start[n] + h10 * h * start[n + 2] + h01 * end[n] + h11 * h * end[n + 2]
        probe[n + 2] = (
            h00 * start[n + 2]
            + h10 * h * k_start[n + 2]
            + h01 * end[n + 2]
            + h11 * h * k_end[n + 2]
        )
    return h00, h10, h01, h11


@kernel_function(nogil=True, error_model="numpy", inline="always")
def margin_at(
    theta: float,
    g: int,
    side: float,
    h: float,
    step: FloatArray,
    w0: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    probe: FloatArray,
    rates: FloatArray,
    forces: FloatArray,
) -> float:
    """Group ``g``'s capacity minus its holding force (on ``side``) at the step's interpolated
    state at ``theta``."""
    hermite_state(theta, h, step, probe)
    tau = theta * h
    phase = step[0, 4] + w0 * tau + 0.5 * alpha * tau * tau
    rates_at_phase(probe, phase, w0 + alpha * tau, alpha, p, axes, counts, modes, rates, forces)
    return capacity(g, p, counts) - side * forces[g]


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def breakaway(
    g: int,
    side: float,
    h: float,
    step: FloatArray,
    w0: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    probe: FloatArray,
    rates: FloatArray,
    forces: FloatArray,
) -> float:
    """The fraction of the step at which stuck group ``g``'s holding force reaches its capacity
    on ``side`` (it is within at the start and beyond at the end): regula falsi, Illinois
    variant, on the margin at the interpolated state. The margin is taken at the step's start,
    at its end, then at each iterate."""
    low = 0.0
    high = 1.0
    f_low = 0.0
    f_high = 0.0
    kept = 0  # how many times in a row the high end was kept (Illinois halves its value)
    theta = 0.0
    for evaluation in range(EVENT_ROOT_ITERATIONS + 2):
        value = margin_at(
            theta,
            g,
            side,
            h,
            step,
            w0,
            alpha,
            p,
            axes,
            counts,
            modes,
            probe,
            rates,
            forces,
        )
        if evaluation == 0:
            if value <= 0.0:
                return 0.0
            f_low = value
            theta = 1.0
            continue
        if evaluation == 1:
            if value >= 0.0:
                return 1.0
            f_high = value
        elif value == 0.0:
            return theta
        elif value > 0.0:
            low = theta
            f_low = value
            kept += 1
            if kept >= 2:
                f_high *= 0.5
        else:
            high = theta
            f_high = value
            kept = 0
        if evaluation == EVENT_ROOT_ITERATIONS + 1 or high - low <= 1e-14:
            break
        theta = (low * f_high - high * f_low) / (f_high - f_low)
        if not low < theta < high:
            theta = 0.5 * (low + high)
    return high


@kernel_function(nogil=True, error_model="numpy", inline="always")
def interpolate_output(
    theta: float,
    h: float,
    step: FloatArray,
    w0: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    probe: FloatArray,
    rates: FloatArray,
    forces: FloatArray,
    out: FloatArray,
    out_forces: FloatArray,
    row: int,
) -> None:
    """The state at ``theta`` ∈ (0, 1) of a step on its cubic Hermite interpolant (positions
    from positions and velocities, velocities from velocities and accelerations, E_d from E_d
    and power: each of the step's fourth order), the phase exact, and the groups' forces there
    in the step's modes."""
    h00, h10, h01, h11 = hermite_state(theta, h, step, probe)
    start, k_start, end, k_end = step[0], step[1], step[2], step[3]
    probe[5] = h00 * start[5] + h10 * h * k_start[5] + h01 * end[5] + h11 * h * k_end[5]
    tau = theta * h
    probe[4] = start[4] + w0 * tau + 0.5 * alpha * tau * tau
    for n in range(STATE_SIZE):
        out[row, n] = probe[n]
    stuck = False
    for g in range(axes.shape[0]):
        if modes[g] == 0.0:
            stuck = True
    if stuck:
        # A holding force depends on every force on the tub, the unbalance's phase included.
        rates_at_phase(
            probe, probe[4], w0 + alpha * tau, alpha, p, axes, counts, modes, rates, forces
        )
        for g in range(axes.shape[0]):
            out_forces[row, g] = forces[g]
    else:
        # Every group slipping: each force is its law at its piston's velocity.
        for g in range(axes.shape[0]):
            v = probe[2] * axes[g, 0] + probe[3] * axes[g, 1]
            out_forces[row, g] = slip_force(v, modes[g], counts[g], p)


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def outputs_in_step(
    i: int,
    last: int,
    step_start: float,
    h: float,
    step: FloatArray,
    w0: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    probe: FloatArray,
    rates: FloatArray,
    forces: FloatArray,
    out_times: FloatArray,
    out: FloatArray,
    out_forces: FloatArray,
    out_modes: FloatArray,
) -> int:
    """Outputs ``i`` onward before ``last`` that fall within the step from ``step_start`` of
    length ``h``, interpolated on it, with the step's modes; returns the next output's index."""
    while i < last and out_times[i] < step_start + h:
        interpolate_output(
            (out_times[i] - step_start) / h,
            h,
            step,
            w0,
            alpha,
            p,
            axes,
            counts,
            modes,
            probe,
            rates,
            forces,
            out,
            out_forces,
            i,
        )
        for g in range(axes.shape[0]):
            out_modes[i, g] = modes[g]
        i += 1
    return i


__all__ = [
    "breakaway",
    "hermite",
    "hermite_state",
    "interpolate_output",
    "margin_at",
    "outputs_in_step",
    "velocity_along",
    "velocity_zero",
]
