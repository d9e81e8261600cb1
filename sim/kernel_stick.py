"""The compiled integrator with the damper law set-valued at v = 0: event-driven RK4.

The dampers sharing an axis act as one group (the nR right dampers, the nL left ones). Each group
is in one of three modes: slipping with its piston extending (+1), slipping while it shortens
(−1), or stuck (0): its piston still and its force whatever holds it there, within the static
capacity n·C2. Within a set of modes the equations of motion are smooth:

- a slipping group pushes with ∓n·(C2 + C1·|v| + C0·v²) along its axis;
- one stuck group constrains the tub to move across its axis; its holding force is the part of
  the other forces along the axis (λ = e·f), so that the tub does not accelerate along it;
- two stuck groups (two independent axes) hold the tub still; their forces solve the 2 × 2
  balance λR·eR + λL·eL = f.

RK4 integrates them with the regular step. A mode ends at an event: a slipping piston's velocity
reaching 0, or a stuck group's holding force reaching its capacity. After each step the event
functions are checked at its end; when one has changed sign, its time is found on the step's cubic
Hermite interpolant (values and derivatives at both ends, error O(h⁴)) and the step is taken again
to end there. At a velocity zero the new modes of every group at rest are the solution of the
acceleration-level friction problem (Gauss's principle with Coulomb friction, a convex projection)

    a = argmin ½·M·|a − a_free|² + Σ_groups at rest n·C2·|e·a|

solved exactly by trying its few stick/slip patterns against its optimality conditions; at a
breakaway the group slips toward the side that pushed it (its force equals the capacity at that
instant, so nothing else changes). The method is of RK4's order between events, and the events
are located to the interpolant's order, so the whole run converges at fourth order in the step
instead of the first order of a regularised sign() or of a time-stepping scheme.

State layout (6 floats) as ``sim.kernel``: x, y, vx, vy, phase φ, E_d. ``modes`` (one float per
group) persists between calls with the state; ``MODE_UNKNOWN`` asks the kernel to work it out.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from sim.kernel_cache import KERNEL_CACHE_DIR
from sim.kernel_layout import (
    EVENT_BRACKET_SAMPLES,
    EVENT_ROOT_ITERATIONS,
    EXACT_PHASE_EVERY,
    HOLD_TOLERANCE_N,
    MAX_EVENTS_WITHOUT_PROGRESS,
    MODE_UNKNOWN,
    SHORTEST_EVENT_STEP_S,
    STATE_SIZE,
)

_CACHE = KERNEL_CACHE_DIR is not None
_OTHERS_CACHE_DIR = numba.config.CACHE_DIR  # type: ignore[attr-defined]
if KERNEL_CACHE_DIR is not None:
    numba.config.CACHE_DIR = str(KERNEL_CACHE_DIR)  # type: ignore[attr-defined]

FloatArray = npt.NDArray[np.float64]


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _hold_two(
    fx: float, fy: float, ax: float, ay: float, bx: float, by: float
) -> tuple[float, float]:
    """The forces λa, λb along two independent axes a, b that balance (fx, fy)."""
    det = ax * by - bx * ay
    return (fx * by - fy * bx) / det, (ax * fy - ay * fx) / det


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _slip_force(v: float, mode: float, count: float, p: FloatArray) -> float:
    """A slipping group's axial force (tension positive) in its mode's direction: smooth in v
    through the mode (mode·v may be a hair below 0 at the step where it ends)."""
    along = mode * v
    law_speed = along if along < p[9] else p[9]  # held beyond the fitted range
    return mode * count * (p[7] + p[6] * law_speed + p[5] * law_speed * law_speed)


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _rates(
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
        force = _slip_force(v, modes[g], counts[g], p)
        forces[g] = force
        fx -= force * ex
        fy -= force * ey
        power += force * v
    if second >= 0:
        la, lb = _hold_two(fx, fy, axes[first, 0], axes[first, 1], axes[second, 0], axes[second, 1])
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


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _capacity(g: int, p: FloatArray, counts: FloatArray) -> float:
    """The largest force group ``g`` holds without slipping (with a round-off margin)."""
    return counts[g] * p[7] + HOLD_TOLERANCE_N


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
def _resolve_at_rest(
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
        force = _slip_force(v, modes[g], counts[g], p)
        bx -= force * axes[g, 0]
        by -= force * axes[g, 1]
    if second < 0:
        push = bx * axes[first, 0] + by * axes[first, 1]
        if abs(push) <= _capacity(first, p, counts):
            modes[first] = 0.0
        else:
            modes[first] = 1.0 if push > 0.0 else -1.0
        return
    ax, ay = axes[first, 0], axes[first, 1]
    cx, cy = axes[second, 0], axes[second, 1]
    cap_a = _capacity(first, p, counts)
    cap_c = _capacity(second, p, counts)
    slip_a = counts[first] * p[7]
    slip_c = counts[second] * p[7]
    # Both stuck.
    la, lc = _hold_two(bx, by, ax, ay, cx, cy)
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


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _rk4_step(
    state: FloatArray,
    k1: FloatArray,
    h: float,
    c0: float,
    s0: float,
    cos_half: float,
    sin_half: float,
    cos_full: float,
    sin_full: float,
    full_turn: float,
    w0: float,
    alpha: float,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    modes: FloatArray,
    k2: FloatArray,
    k3: FloatArray,
    k4: FloatArray,
    tmp: FloatArray,
    forces: FloatArray,
    new: FloatArray,
) -> tuple[float, float]:
    """One RK4 step of length ``h`` from ``state`` (rates ``k1``) into ``new``; returns the
    cosine and sine of the new phase."""
    w_mid = w0 + alpha * (0.5 * h)
    w1 = w0 + alpha * h
    c_mid = c0 * cos_half - s0 * sin_half
    s_mid = s0 * cos_half + c0 * sin_half
    c1 = c0 * cos_full - s0 * sin_full
    s1 = s0 * cos_full + c0 * sin_full
    for n in range(STATE_SIZE):
        tmp[n] = state[n] + 0.5 * h * k1[n]
    _rates(tmp, c_mid, s_mid, w_mid, alpha, p, axes, counts, modes, k2, forces)
    for n in range(STATE_SIZE):
        tmp[n] = state[n] + 0.5 * h * k2[n]
    _rates(tmp, c_mid, s_mid, w_mid, alpha, p, axes, counts, modes, k3, forces)
    for n in range(STATE_SIZE):
        tmp[n] = state[n] + h * k3[n]
    _rates(tmp, c1, s1, w1, alpha, p, axes, counts, modes, k4, forces)
    for n in range(STATE_SIZE):
        new[n] = state[n] + (h / 6.0) * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])
    new[4] = state[4] + full_turn
    return c1, s1


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _hermite(theta: float) -> tuple[float, float, float, float]:
    t2 = theta * theta
    t3 = t2 * theta
    return 2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + theta, -2.0 * t3 + 3.0 * t2, t3 - t2


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _velocity_along(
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
    h00, h10, h01, h11 = _hermite(theta)
    vx = h00 * start[2] + h10 * h * k_start[2] + h01 * end[2] + h11 * h * k_end[2]
    vy = h00 * start[3] + h10 * h * k_start[3] + h01 * end[3] + h11 * h * k_end[3]
    return vx * ex + vy * ey


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
def _velocity_zero(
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
        if mode * _velocity_along(theta, h, start, k_start, end, k_end, ex, ey) < 0.0:
            high = theta
            break
        low = theta
    for _ in range(EVENT_ROOT_ITERATIONS):
        if high - low <= 1e-15:
            break
        middle = 0.5 * (low + high)
        if mode * _velocity_along(middle, h, start, k_start, end, k_end, ex, ey) < 0.0:
            high = middle
        else:
            low = middle
    return high


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy", inline="always")
def _margin_at(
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
    h00, h10, h01, h11 = _hermite(theta)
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
    _rates(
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
    return _capacity(g, p, counts) - side * forces[g]


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
def _breakaway(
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
    f_low = _margin_at(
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
    f_high = _margin_at(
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
        value = _margin_at(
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


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
def _interpolate_output(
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
    h00, h10, h01, h11 = _hermite(theta)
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
        _rates(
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
            out_forces[row, g] = _slip_force(v, modes[g], counts[g], p)


@numba.njit(cache=_CACHE, nogil=True, error_model="numpy")
def advance(
    state: FloatArray,
    modes: FloatArray,
    time_s: float,
    omega_rad_s: float,
    out_times: FloatArray,
    out_omegas: FloatArray,
    p: FloatArray,
    axes: FloatArray,
    counts: FloatArray,
    max_step_s: float,
    steps_per_revolution: float,
    dense: bool,
    out: FloatArray,
    out_forces: FloatArray,
    out_modes: FloatArray,
) -> float:
    """Advance ``state`` and ``modes`` (in place) from ``time_s`` through every output time;
    fill ``out`` (states), ``out_forces`` (each group's axial force, tension positive) and
    ``out_modes``. ω is linear between consecutive known points, as in ``sim.kernel.advance``.
    Returns the largest piston speed met on the way.

    Steps are at most ``max_step_s`` and ``steps_per_revolution`` a turn. Without ``dense``
    every output time ends a step (so a run cut into blocks is the same run, to round-off);
    with it, the output times along which ω is one straight line (a constant speed, a ramp)
    are one stretch that the kernel crosses in its own steps, each output interpolated on its
    step (a whole run at a rate far above what the steps need costs its steps, not its
    outputs)."""
    n_groups = axes.shape[0]
    n_out = out_times.shape[0]
    k1 = np.empty(STATE_SIZE)
    k2 = np.empty(STATE_SIZE)
    k3 = np.empty(STATE_SIZE)
    k4 = np.empty(STATE_SIZE)
    k_end = np.empty(STATE_SIZE)
    tmp = np.empty(STATE_SIZE)
    new = np.empty(STATE_SIZE)
    probe = np.empty(STATE_SIZE)
    forces = np.zeros(n_groups)
    scratch = np.zeros(n_groups)
    forces_end = np.zeros(n_groups)
    at_rest = np.zeros(n_groups, dtype=np.bool_)
    fastest = 0.0
    t = time_s
    w = omega_rad_s
    # k1 (the rates at the state) is carried from one step's end to the next step's start, and
    # across output times while φ̈ stays the same; it is evaluated afresh after a mode change.
    fresh = True
    k1_alpha = 0.0
    held = False  # two groups stuck: the tub is held still
    # The phase's cosine and sine are carried by rotation from step to step and recomputed from
    # the phase every EXACT_PHASE_EVERY steps (and after each event), so that their round-off
    # does not build up; the regular step's rotation is kept while ω and the step stay the same.
    since_exact = 0
    last_w = math.nan
    last_h = math.nan
    cos_rh = 1.0
    sin_rh = 0.0
    cos_rf = 1.0
    sin_rf = 0.0
    # Groups without dampers exert nothing and never stick; a group whose mode is not known
    # yet (a model just made) takes the sign of its velocity, or, at rest, what the forces now
    # on the tub make of it (φ̈ taken 0 until the first interval sets it).
    c0 = math.cos(state[4])
    s0 = math.sin(state[4])
    unknown = False
    for g in range(n_groups):
        if counts[g] == 0.0:
            modes[g] = 1.0
        elif modes[g] == MODE_UNKNOWN:
            v = state[2] * axes[g, 0] + state[3] * axes[g, 1]
            if v != 0.0:
                modes[g] = 1.0 if v > 0.0 else -1.0
            else:
                at_rest[g] = True
                unknown = True
    if unknown:
        for g in range(n_groups):
            if modes[g] == 0.0:
                at_rest[g] = True
        _resolve_at_rest(state, c0, s0, w, 0.0, p, axes, counts, modes, at_rest)
    _rates(state, c0, s0, w, 0.0, p, axes, counts, modes, k1, forces)
    i = 0
    while i < n_out:
        interval = out_times[i] - t
        if not interval > 0.0:
            for n in range(STATE_SIZE):
                out[i, n] = state[n]
            for g in range(n_groups):
                out_forces[i, g] = forces[g]
                out_modes[i, g] = modes[g]
            i += 1
            continue
        # The stretch: this interval, and with ``dense`` the following ones on the same line.
        alpha = (out_omegas[i] - w) / interval
        last = i
        if dense:
            tolerance = 1e-9 * (abs(alpha) + abs(w) / interval)
            while last + 1 < n_out:
                span = out_times[last + 1] - out_times[last]
                if not span > 0.0:
                    break
                if abs(out_omegas[last + 1] - out_omegas[last] - alpha * span) > tolerance * span:
                    break
                last += 1
            interval = out_times[last] - t
        w_end = out_omegas[last]
        alpha = (w_end - w) / interval
        fastest_turn = max(abs(w), abs(w_end))
        step_cap = max_step_s
        if fastest_turn * max_step_s * steps_per_revolution > 2.0 * math.pi:
            step_cap = 2.0 * math.pi / (steps_per_revolution * fastest_turn)
        n_sub = math.ceil(interval / step_cap - 1e-9)
        h_regular = interval / n_sub
        regular_full = w * h_regular
        if w != last_w or h_regular != last_h:
            last_w = w
            last_h = h_regular
            cos_rh = math.cos(0.5 * regular_full)
            sin_rh = math.sin(0.5 * regular_full)
            cos_rf = math.cos(regular_full)
            sin_rf = math.sin(regular_full)
        elapsed = 0.0
        if alpha != k1_alpha:
            fresh = True
        stalled = 0  # events in a row that moved no time
        while interval - elapsed > 1e-9 * h_regular:
            w0 = w + alpha * elapsed
            if fresh or since_exact >= EXACT_PHASE_EVERY:
                c0 = math.cos(state[4])
                s0 = math.sin(state[4])
                since_exact = 0
            if fresh:
                k1_alpha = alpha
                speed = _rates(state, c0, s0, w0, alpha, p, axes, counts, modes, k1, forces)
                if speed > fastest:
                    fastest = speed
                # A holding force beyond capacity already (the phase was shifted, ω jumped
                # at the interval's start): that group breaks away now.
                broke = False
                if stalled < MAX_EVENTS_WITHOUT_PROGRESS:
                    for g in range(n_groups):
                        if modes[g] == 0.0 and abs(forces[g]) > _capacity(g, p, counts):
                            modes[g] = 1.0 if forces[g] > 0.0 else -1.0
                            broke = True
                            break
                if broke:
                    stalled += 1
                    continue
                fresh = False
                stuck_groups = 0
                for g in range(n_groups):
                    if modes[g] == 0.0:
                        stuck_groups += 1
                held = stuck_groups == 2
            h = h_regular
            if h > interval - elapsed:
                h = interval - elapsed
            if alpha == 0.0 and h == h_regular:
                full_turn = regular_full
                cos_half, sin_half, cos_full, sin_full = cos_rh, sin_rh, cos_rf, sin_rf
            else:
                half_turn = w0 * 0.5 * h + alpha * h * h / 8.0
                full_turn = w0 * h + alpha * h * h / 2.0
                cos_half = math.cos(half_turn)
                sin_half = math.sin(half_turn)
                cos_full = math.cos(full_turn)
                sin_full = math.sin(full_turn)
            if held:
                # Both groups stuck: the tub stands still, only the drum turns.
                for n in range(STATE_SIZE):
                    new[n] = state[n]
                new[4] = state[4] + full_turn
                c1 = c0 * cos_full - s0 * sin_full
                s1 = s0 * cos_full + c0 * sin_full
            else:
                c1, s1 = _rk4_step(
                    state,
                    k1,
                    h,
                    c0,
                    s0,
                    cos_half,
                    sin_half,
                    cos_full,
                    sin_full,
                    full_turn,
                    w0,
                    alpha,
                    p,
                    axes,
                    counts,
                    modes,
                    k2,
                    k3,
                    k4,
                    tmp,
                    scratch,
                    new,
                )
            speed = _rates(
                new, c1, s1, w0 + alpha * h, alpha, p, axes, counts, modes, k_end, forces_end
            )
            # The earliest event in the step, if any.
            first_event = 2.0
            event_group = -1
            if stalled < MAX_EVENTS_WITHOUT_PROGRESS:
                for g in range(n_groups):
                    if counts[g] == 0.0:
                        continue
                    ex = axes[g, 0]
                    ey = axes[g, 1]
                    if modes[g] != 0.0:
                        if modes[g] * (new[2] * ex + new[3] * ey) < 0.0:
                            theta = _velocity_zero(h, state, k1, new, k_end, ex, ey, modes[g])
                            if theta < first_event:
                                first_event = theta
                                event_group = g
                    elif abs(forces_end[g]) > _capacity(g, p, counts):
                        side = 1.0 if forces_end[g] > 0.0 else -1.0
                        theta = _breakaway(
                            g,
                            side,
                            h,
                            state,
                            k1,
                            new,
                            k_end,
                            w0,
                            alpha,
                            p,
                            axes,
                            counts,
                            modes,
                            probe,
                            tmp,
                            scratch,
                        )
                        if theta < first_event:
                            first_event = theta
                            event_group = g
            if event_group < 0:
                if speed > fastest:
                    fastest = speed
                # The outputs inside the step, on its interpolant.
                if dense:
                    step_start = t + elapsed
                    while i < last and out_times[i] < step_start + h:
                        _interpolate_output(
                            (out_times[i] - step_start) / h,
                            h,
                            state,
                            k1,
                            new,
                            k_end,
                            w0,
                            alpha,
                            p,
                            axes,
                            counts,
                            modes,
                            probe,
                            tmp,
                            scratch,
                            out,
                            out_forces,
                            i,
                        )
                        for g in range(n_groups):
                            out_modes[i, g] = modes[g]
                        i += 1
                for n in range(STATE_SIZE):
                    state[n] = new[n]
                    k1[n] = k_end[n]
                for g in range(n_groups):
                    forces[g] = forces_end[g]
                c0 = c1
                s0 = s1
                since_exact += 1
                elapsed += h
                stalled = 0
                continue
            # Take the step again, to the event, and change the modes there.
            h_event = first_event * h
            if h_event > SHORTEST_EVENT_STEP_S:
                half_turn = w0 * 0.5 * h_event + alpha * h_event * h_event / 8.0
                full_turn = w0 * h_event + alpha * h_event * h_event / 2.0
                c1, s1 = _rk4_step(
                    state,
                    k1,
                    h_event,
                    c0,
                    s0,
                    math.cos(half_turn),
                    math.sin(half_turn),
                    math.cos(full_turn),
                    math.sin(full_turn),
                    full_turn,
                    w0,
                    alpha,
                    p,
                    axes,
                    counts,
                    modes,
                    k2,
                    k3,
                    k4,
                    tmp,
                    scratch,
                    new,
                )
                step_start = t + elapsed
                if dense and i < last and out_times[i] < step_start + h_event:
                    _rates(
                        new,
                        c1,
                        s1,
                        w0 + alpha * h_event,
                        alpha,
                        p,
                        axes,
                        counts,
                        modes,
                        k_end,
                        forces_end,
                    )
                    while i < last and out_times[i] < step_start + h_event:
                        _interpolate_output(
                            (out_times[i] - step_start) / h_event,
                            h_event,
                            state,
                            k1,
                            new,
                            k_end,
                            w0,
                            alpha,
                            p,
                            axes,
                            counts,
                            modes,
                            probe,
                            tmp,
                            scratch,
                            out,
                            out_forces,
                            i,
                        )
                        for g in range(n_groups):
                            out_modes[i, g] = modes[g]
                        i += 1
                for n in range(STATE_SIZE):
                    state[n] = new[n]
                elapsed += h_event
                stalled = 0
            else:
                stalled += 1
            g = event_group
            if modes[g] != 0.0:
                # A piston came to rest: it and every stuck group are at rest now.
                for k in range(n_groups):
                    at_rest[k] = k == g or (modes[k] == 0.0 and counts[k] != 0.0)
                w_event = w + alpha * elapsed
                _resolve_at_rest(
                    state,
                    math.cos(state[4]),
                    math.sin(state[4]),
                    w_event,
                    alpha,
                    p,
                    axes,
                    counts,
                    modes,
                    at_rest,
                )
            else:
                # Breakaway: it slips toward the side that pushed it, with the force that
                # held it, so nothing else changes at this instant.
                modes[g] = 1.0 if forces_end[g] > 0.0 else -1.0
            fresh = True
        if fresh:
            # The modes changed at the stretch's very end: the forces in the new modes.
            _rates(
                state,
                math.cos(state[4]),
                math.sin(state[4]),
                w_end,
                alpha,
                p,
                axes,
                counts,
                modes,
                k1,
                forces,
            )
            k1_alpha = alpha
            fresh = False
            stuck_groups = 0
            for g in range(n_groups):
                if modes[g] == 0.0:
                    stuck_groups += 1
            held = stuck_groups == 2
        t = out_times[last]
        w = w_end
        # The stretch's last output (and any the steps' round-off left), at its end.
        while i <= last:
            for n in range(STATE_SIZE):
                out[i, n] = state[n]
            for g in range(n_groups):
                out_forces[i, g] = forces[g]
                out_modes[i, g] = modes[g]
            i += 1
    return fastest


numba.config.CACHE_DIR = _OTHERS_CACHE_DIR  # type: ignore[attr-defined]

__all__ = ["advance"]
