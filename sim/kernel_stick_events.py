"""The exact-stick kernel's events (sim/kernel_stick.py): where in a step a mode ends (a slipping
piston's velocity reaching 0, a stuck group's holding force reaching its capacity), located on
the step's cubic Hermite interpolant, and the outputs interpolated on a step."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from sim.kernel_cache import kernel_function
from sim.kernel_layout import (
    EVENT_BRACKET_SAMPLES,
    EVENT_ROOT_ITERATIONS,
    STATE_SIZE,
)
from sim.kernel_stick_forces import capacity, slip_force, state_rates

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
    start: FloatArray,
    k_start: FloatArray,
    end: FloatArray,
    k_end: FloatArray,
    ex: float,
    ey: float,
) -> float:
    """A piston's velocity on the step's cubic Hermite interpolant at ``theta`` ∈ [0, 1]."""
    h00, h10, h01, h11 = hermite(theta)
    vx = h00 * start[2] + h10 * h * k_start[2] + h01 * end[2] + h11 * h * k_end[2]
    vy = h00 * start[3] + h10 * h * k_start[3] + h01 * end[3] + h11 * h * k_end[3]
    return vx * ex + vy * ey


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def velocity_zero(
    h: float,
    start: FloatArray,
    k_start: FloatArray,
    end: FloatArray,
    k_end: FloatArray,
    ex: float,
    ey: float,
    mode: float,
) -> float:
    """The fraction of the step at which mode·v first reaches 0 (it is ≥ 0 at the start and < 0
    at the end). The interpolant is sampled first so that a piston that set off from rest at
    the step's start is not found at its start again."""
    low = 0.0
    high = 1.0
    for i in range(1, EVENT_BRACKET_SAMPLES + 1):
        theta = i / EVENT_BRACKET_SAMPLES
        if mode * velocity_along(theta, h, start, k_start, end, k_end, ex, ey) < 0.0:
            high = theta
            break
        low = theta
    for _ in range(EVENT_ROOT_ITERATIONS):
        if high - low <= 1e-15:
            break
        middle = 0.5 * (low + high)
        if mode * velocity_along(middle, h, start, k_start, end, k_end, ex, ey) < 0.0:
            high = middle
        else:
            low = middle
    return high


@kernel_function(nogil=True, error_model="numpy", inline="always")
def margin_at(
    theta: float,
    g: int,
    side: float,
    h: float,
    start: FloatArray,
    k_start: FloatArray,
    end: FloatArray,
    k_end: FloatArray,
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
    state at ``theta`` (positions from positions and velocities, velocities from velocities and
    accelerations: both cubic Hermite)."""
    h00, h10, h01, h11 = hermite(theta)
    for n in range(2):
        probe[n] = h00 * start[n] + h10 * h * start[n + 2] + h01 * end[n] + h11 * h * end[n + 2]
        probe[n + 2] = (
            h00 * start[n + 2]
            + h10 * h * k_start[n + 2]
            + h01 * end[n + 2]
            + h11 * h * k_end[n + 2]
        )
    tau = theta * h
    phase = start[4] + w0 * tau + 0.5 * alpha * tau * tau
    state_rates(
        probe,
        math.cos(phase),
        math.sin(phase),
        w0 + alpha * tau,
        alpha,
        p,
        axes,
        counts,
        modes,
        rates,
        forces,
    )
    return capacity(g, p, counts) - side * forces[g]


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def breakaway(
    g: int,
    side: float,
    h: float,
    start: FloatArray,
    k_start: FloatArray,
    end: FloatArray,
    k_end: FloatArray,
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
    variant, on the margin at the interpolated state."""
    low = 0.0
    high = 1.0
    f_low = margin_at(
        0.0,
        g,
        side,
        h,
        start,
        k_start,
        end,
        k_end,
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
    if f_low <= 0.0:
        return 0.0
    f_high = margin_at(
        1.0,
        g,
        side,
        h,
        start,
        k_start,
        end,
        k_end,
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
    if f_high >= 0.0:
        return 1.0
    kept = 0  # how many times in a row the high end was kept (Illinois halves its value)
    for _ in range(EVENT_ROOT_ITERATIONS):
        if high - low <= 1e-14:
            break
        theta = (low * f_high - high * f_low) / (f_high - f_low)
        if not low < theta < high:
            theta = 0.5 * (low + high)
        value = margin_at(
            theta,
            g,
            side,
            h,
            start,
            k_start,
            end,
            k_end,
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
        if value == 0.0:
            return theta
        if value > 0.0:
            low = theta
            f_low = value
            kept += 1
            if kept >= 2:
                f_high *= 0.5
        else:
            high = theta
            f_high = value
            kept = 0
    return high


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def interpolate_output(
    theta: float,
    h: float,
    start: FloatArray,
    k_start: FloatArray,
    end: FloatArray,
    k_end: FloatArray,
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
    h00, h10, h01, h11 = hermite(theta)
    for n in range(2):
        probe[n] = h00 * start[n] + h10 * h * start[n + 2] + h01 * end[n] + h11 * h * end[n + 2]
        probe[n + 2] = (
            h00 * start[n + 2]
            + h10 * h * k_start[n + 2]
            + h01 * end[n + 2]
            + h11 * h * k_end[n + 2]
        )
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
        state_rates(
            probe,
            math.cos(probe[4]),
            math.sin(probe[4]),
            w0 + alpha * tau,
            alpha,
            p,
            axes,
            counts,
            modes,
            rates,
            forces,
        )
        for g in range(axes.shape[0]):
            out_forces[row, g] = forces[g]
    else:
        # Every group slipping: each force is its law at its piston's velocity.
        for g in range(axes.shape[0]):
            v = probe[2] * axes[g, 0] + probe[3] * axes[g, 1]
            out_forces[row, g] = slip_force(v, modes[g], counts[g], p)


__all__ = [
    "breakaway",
    "hermite",
    "interpolate_output",
    "margin_at",
    "velocity_along",
    "velocity_zero",
]
