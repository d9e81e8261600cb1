"""The exact-stick kernel's forces (sim/kernel_stick.py): within a set of the damper groups'
modes, the equations of motion (a slipping group's force, one or two stuck groups' holding
forces, the rates and RK4's step), and at a velocity zero the new modes from the
acceleration-level friction problem of the groups at rest."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from sim.kernel_cache import kernel_function
from sim.kernel_layout import (
    HOLD_TOLERANCE_N,
    STATE_SIZE,
)

FloatArray = npt.NDArray[np.float64]


@kernel_function(nogil=True, error_model="numpy", inline="always")
def hold_two(
    fx: float, fy: float, ax: float, ay: float, bx: float, by: float
) -> tuple[float, float]:
    """The forces λa, λb along two independent axes a, b that balance (fx, fy)."""
    det = ax * by - bx * ay
    return (fx * by - fy * bx) / det, (ax * fy - ay * fx) / det


@kernel_function(nogil=True, error_model="numpy", inline="always")
def slip_force(v: float, mode: float, count: float, p: FloatArray) -> float:
    """A slipping group's axial force (tension positive) in its mode's direction: smooth in v
    through the mode (mode·v may be a hair below 0 at the step where it ends)."""
    along = mode * v
    law_speed = along if along < p[9] else p[9]  # held beyond the fitted range
    return mode * count * (p[7] + p[6] * law_speed + p[5] * law_speed * law_speed)


@kernel_function(nogil=True, error_model="numpy", inline="always")
def state_rates(
    state: FloatArray,
    cos_phase: float,
    sin_phase: float,
    omega: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    out: FloatArray,
    forces: FloatArray,
) -> float:
    """d(state)/dt in the given modes into ``out``; each group's axial force (the holding force
    of a stuck one) into ``forces``; returns the largest piston speed."""
    vx = state[2]
    vy = state[3]
    w2 = omega * omega
    fx = -(p[2] * state[0] + p[3] * state[1]) + p[1] * (w2 * cos_phase + alpha * sin_phase)
    fy = -(p[3] * state[0] + p[4] * state[1]) + p[1] * (w2 * sin_phase - alpha * cos_phase)
    power = 0.0
    fastest = 0.0
    first = -1
    second = -1
    for g in range(axes.shape[0]):
        ex = axes[g, 0]
        ey = axes[g, 1]
        v = vx * ex + vy * ey
        if abs(v) > fastest:
            fastest = abs(v)
        if modes[g] == 0.0:
            if first < 0:
                first = g
            else:
                second = g
            continue
        force = slip_force(v, modes[g], counts[g], p)
        forces[g] = force
        fx -= force * ex
        fy -= force * ey
        power += force * v
    if second >= 0:
        la, lb = hold_two(fx, fy, axes[first, 0], axes[first, 1], axes[second, 0], axes[second, 1])
        forces[first] = la
        forces[second] = lb
        fx = 0.0
        fy = 0.0
    elif first >= 0:
        ex = axes[first, 0]
        ey = axes[first, 1]
        hold = fx * ex + fy * ey
        forces[first] = hold
        fx -= hold * ex
        fy -= hold * ey
    out[0] = vx
    out[1] = vy
    out[2] = fx * p[10]
    out[3] = fy * p[10]
    out[4] = 0.0
    out[5] = power
    return fastest


@kernel_function(nogil=True, error_model="numpy", inline="always")
def capacity(g: int, p: FloatArray, counts: FloatArray) -> float:
    """The largest force group ``g`` holds without slipping (with a round-off margin)."""
    return counts[g] * p[7] + HOLD_TOLERANCE_N


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def resolve_at_rest(
    state: FloatArray,
    cos_phase: float,
    sin_phase: float,
    omega: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    at_rest: npt.NDArray[np.bool_],
) -> None:
    """New modes for the groups ``at_rest`` (piston velocity 0): the solution of the
    acceleration-level friction problem, by its stick/slip patterns. Their velocity components
    are set to exactly 0 first (the event was located to within the interpolant's error)."""
    first = -1
    second = -1
    for g in range(axes.shape[0]):
        if at_rest[g]:
            if first < 0:
                first = g
            else:
                second = g
    if first < 0:
        return
    if second >= 0:
        state[2] = 0.0
        state[3] = 0.0
    else:
        v = state[2] * axes[first, 0] + state[3] * axes[first, 1]
        state[2] -= v * axes[first, 0]
        state[3] -= v * axes[first, 1]
    # b: every force but the friction of the groups at rest.
    w2 = omega * omega
    bx = -(p[2] * state[0] + p[3] * state[1]) + p[1] * (w2 * cos_phase + alpha * sin_phase)
    by = -(p[3] * state[0] + p[4] * state[1]) + p[1] * (w2 * sin_phase - alpha * cos_phase)
    for g in range(axes.shape[0]):
        if at_rest[g] or counts[g] == 0.0:
            continue
        v = state[2] * axes[g, 0] + state[3] * axes[g, 1]
        force = slip_force(v, modes[g], counts[g], p)
        bx -= force * axes[g, 0]
        by -= force * axes[g, 1]
    if second < 0:
        push = bx * axes[first, 0] + by * axes[first, 1]
        if abs(push) <= capacity(first, p, counts):
            modes[first] = 0.0
        else:
            modes[first] = 1.0 if push > 0.0 else -1.0
        return
    ax, ay = axes[first, 0], axes[first, 1]
    cx, cy = axes[second, 0], axes[second, 1]
    cap_a = capacity(first, p, counts)
    cap_c = capacity(second, p, counts)
    slip_a = counts[first] * p[7]
    slip_c = counts[second] * p[7]
    # Both stuck.
    la, lc = hold_two(bx, by, ax, ay, cx, cy)
    if abs(la) <= cap_a and abs(lc) <= cap_c:
        modes[first] = 0.0
        modes[second] = 0.0
        return
    # One stuck, the other slipping: the slipping one's force is its capacity, the stuck one takes
    # the rest along its axis, and the slip must go the way of the resulting acceleration.
    for stuck in range(2):
        kx, ky, jx, jy = (ax, ay, cx, cy) if stuck == 0 else (cx, cy, ax, ay)
        cap_k = cap_a if stuck == 0 else cap_c
        slip_j = slip_c if stuck == 0 else slip_a
        for sign in (1.0, -1.0):
            rx = bx - sign * slip_j * jx
            ry = by - sign * slip_j * jy
            hold = rx * kx + ry * ky
            if abs(hold) > cap_k:
                continue
            if sign * ((rx - hold * kx) * jx + (ry - hold * ky) * jy) > 0.0:
                modes[first] = 0.0 if stuck == 0 else sign
                modes[second] = sign if stuck == 0 else 0.0
                return
    # Both slipping.
    for sign_a in (1.0, -1.0):
        for sign_c in (1.0, -1.0):
            rx = bx - sign_a * slip_a * ax - sign_c * slip_c * cx
            ry = by - sign_a * slip_a * ay - sign_c * slip_c * cy
            if sign_a * (rx * ax + ry * ay) > 0.0 and sign_c * (rx * cx + ry * cy) > 0.0:
                modes[first] = sign_a
                modes[second] = sign_c
                return
    # Only a degenerate case (a zero capacity and a force exactly across an axis) gets here.
    push_a = bx * ax + by * ay
    push_c = bx * cx + by * cy
    modes[first] = 0.0 if push_a == 0.0 else (1.0 if push_a > 0.0 else -1.0)
    modes[second] = 0.0 if push_c == 0.0 else (1.0 if push_c > 0.0 else -1.0)


@kernel_function(nogil=True, error_model="numpy", inline="always")
def rates_at_phase(
    state: FloatArray,
    phase: float,
    omega: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    out: FloatArray,
    forces: FloatArray,
) -> float:
    """``state_rates`` with the unbalance at ``phase`` (its cosine and sine taken here)."""
    return state_rates(
        state, math.cos(phase), math.sin(phase), omega, alpha, p, axes, counts, modes, out, forces
    )


@kernel_function(nogil=True, error_model="numpy", inline="always")
def step_turn(w0: float, alpha: float, h: float) -> tuple[float, float, float, float, float]:
    """The drum's turn over a step of length ``h`` from speed ``w0`` at ``alpha`` = φ̈: the
    cosine and sine of its half and of its whole, and the whole."""
    half_turn = w0 * 0.5 * h + alpha * h * h / 8.0
    full_turn = w0 * h + alpha * h * h / 2.0
    return (
        math.cos(half_turn),
        math.sin(half_turn),
        math.cos(full_turn),
        math.sin(full_turn),
        full_turn,
    )


@kernel_function(nogil=True, error_model="numpy", inline="always")
def stage_rates(
    state: FloatArray,
    k: FloatArray,
    step: float,
    cos_phase: float,
    sin_phase: float,
    omega: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    tmp: FloatArray,
    out: FloatArray,
    forces: FloatArray,
) -> None:
    """An RK4 stage: the rates into ``out`` at ``state + step·k`` (built in ``tmp``)."""
    for n in range(STATE_SIZE):
        tmp[n] = state[n] + step * k[n]
    state_rates(tmp, cos_phase, sin_phase, omega, alpha, p, axes, counts, modes, out, forces)


@kernel_function(nogil=True, error_model="numpy", inline="always")
def rk4_step(
    state: FloatArray,
    k1: FloatArray,
    h: float,
    c0: float,
    s0: float,
    turn: tuple[float, float, float, float, float],
    w0: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    stages: FloatArray,
    forces: FloatArray,
    new: FloatArray,
) -> tuple[float, float]:
    """One RK4 step of length ``h`` from ``state`` (rates ``k1``) into ``new``, the drum turning
    by ``turn`` (``step_turn``'s); ``stages``: 4 rows of scratch (k2, k3, k4 and the stages'
    states). Returns the cosine and sine of the new phase."""
    cos_half, sin_half, cos_full, sin_full, full_turn = turn
    k2 = stages[0]
    k3 = stages[1]
    k4 = stages[2]
    tmp = stages[3]
    w_mid = w0 + alpha * (0.5 * h)
    w1 = w0 + alpha * h
    c_mid = c0 * cos_half - s0 * sin_half
    s_mid = s0 * cos_half + c0 * sin_half
    c1 = c0 * cos_full - s0 * sin_full
    s1 = s0 * cos_full + c0 * sin_full
    stage_rates(
        state, k1, 0.5 * h, c_mid, s_mid, w_mid, alpha, p, axes, counts, modes, tmp, k2, forces
    )
    stage_rates(
        state, k2, 0.5 * h, c_mid, s_mid, w_mid, alpha, p, axes, counts, modes, tmp, k3, forces
    )
    stage_rates(state, k3, h, c1, s1, w1, alpha, p, axes, counts, modes, tmp, k4, forces)
    for n in range(STATE_SIZE):
        new[n] = state[n] + (h / 6.0) * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])
    new[4] = state[4] + full_turn
    return c1, s1


__all__ = [
    "capacity",
    "hold_two",
    "rates_at_phase",
    "resolve_at_rest",
    "rk4_step",
    "slip_force",
    "stage_rates",
    "state_rates",
    "step_turn",
]
