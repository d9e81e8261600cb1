"""The compiled integrator: classical RK4 with fixed sub-steps between requested output times.

Why fixed-step RK4 rather than an adaptive solver: the forcing is smooth and periodic, the
regularised friction law has a known stiffness (so a stable step is known in advance), and the live
comparison must advance the model by exactly one DAQ block at a time and resume where it stopped.
Accuracy against a tight-tolerance adaptive reference is measured in bench/bench_model.py.

State layout (6 floats): x, y (m), vx, vy (m/s), phase φ (rad), dissipated energy E_d (J).
Parameter layout (11 floats): see ``PARAMETER_LAYOUT``.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from sim.kernel_cache import kernel_function
from sim.kernel_layout import (
    LOOKAHEAD,
    NEAR_STICK,
    PARAMETER_LAYOUT,
    SHORTEST_STEP_FRACTION,
    STATE_SIZE,
    STEPS_ACROSS_BAND,
    STEPS_PER_REVOLUTION,
)


@kernel_function(nogil=True, inline="always")
def _derivatives(
    state: npt.NDArray[np.float64],
    cos_phase: float,
    sin_phase: float,
    omega: float,
    alpha: float,
    p: npt.NDArray[np.float64],
    axes: npt.NDArray[np.float64],
    counts: npt.NDArray[np.float64],
    out: npt.NDArray[np.float64],
) -> float:
    """Write d(x, y, vx, vy, ·, E_d)/dt into ``out``; return the largest piston speed here.

    The phase is not integrated here: it is known exactly from ω(t), so its sine and cosine come in
    as arguments (and can be shared between RK4 stages at the same time)."""
    x = state[0]
    y = state[1]
    vx = state[2]
    vy = state[3]
    fx = -(p[2] * x + p[3] * y)
    fy = -(p[3] * x + p[4] * y)
    eps2 = p[8] * p[8]
    power = 0.0
    fastest = 0.0
    for j in range(axes.shape[0]):
        ex = axes[j, 0]
        ey = axes[j, 1]
        v = vx * ex + vy * ey
        speed = abs(v)
        if speed > fastest:
            fastest = speed
        # Beyond the fitted range the polynomial falls (and turns negative near 3.9 m/s, which
        # would feed energy in): hold the force at the range's end instead. The run is flagged.
        law_speed = speed if speed < p[9] else p[9]
        magnitude = p[7] + p[6] * law_speed + p[5] * law_speed * law_speed
        # Smooth sign(v) = v / sqrt(v² + ε²): odd, bounded, and F·v ≥ 0 so E_d never decreases.
        force = counts[j] * (v / math.sqrt(v * v + eps2)) * magnitude
        fx -= force * ex
        fy -= force * ey
        power += force * v
    w2 = omega * omega
    fx += p[1] * (w2 * cos_phase + alpha * sin_phase)
    fy += p[1] * (w2 * sin_phase - alpha * cos_phase)
    out[0] = vx
    out[1] = vy
    out[2] = fx * p[10]
    out[3] = fy * p[10]
    out[4] = 0.0
    out[5] = power
    return fastest


@kernel_function(nogil=True, inline="always")
def _step_length(
    state: npt.NDArray[np.float64],
    rates: npt.NDArray[np.float64],
    axes: npt.NDArray[np.float64],
    band: float,
    regular: float,
    inside: float,
) -> float:
    """The step to take from ``state`` (whose derivatives are ``rates``): at most ``regular``,
    and at most ``inside`` while a piston is within the band."""
    h = regular
    shortest = min(regular * SHORTEST_STEP_FRACTION, inside)
    for j in range(axes.shape[0]):
        v = state[2] * axes[j, 0] + state[3] * axes[j, 1]
        a = rates[2] * axes[j, 0] + rates[3] * axes[j, 1]
        speed = abs(v)
        if speed <= band:
            # Inside the band: cross it in a few steps, or creep with short ones while stuck.
            across = 2.0 * band / (STEPS_ACROSS_BAND * abs(a)) if a != 0.0 else regular
            candidate = min(across, inside)
        elif v * a < 0.0 and (speed - band) < LOOKAHEAD * abs(a) * h:
            # Heading into the band within this step: stop at its edge.
            candidate = (speed - band) / abs(a)
        else:
            continue
        h = min(h, max(candidate, shortest))
    return h


@kernel_function(nogil=True, reference_counted=False)
def advance(
    state: npt.NDArray[np.float64],
    time_s: float,
    omega_rad_s: float,
    out_times: npt.NDArray[np.float64],
    out_omegas: npt.NDArray[np.float64],
    p: npt.NDArray[np.float64],
    axes: npt.NDArray[np.float64],
    counts: npt.NDArray[np.float64],
    max_step_s: float,
    band_step_s: float,
    out: npt.NDArray[np.float64],
    work: npt.NDArray[np.float64],
) -> float:
    """Advance ``state`` (in place) from ``time_s`` through every output time; fill ``out``.

    ω is taken linear between consecutive known points (the current one, then each output time),
    so φ̈ is constant over each interval and φ is an exact quadratic in time. The step is the
    largest that divides the interval into steps ≤ ``max_step_s``, shortened around the
    friction law's switch (see ``_step_length``). Returns the largest piston speed met on the way.
    ``work``: ``REGULARISED_WORK_ROWS`` states' rows of scratch, handed in so that it allocates
    nothing and is compiled without reference counts, as the exact-stick kernel is.
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    fastest = 0.0
    band = NEAR_STICK * p[8]
    t = time_s
    w = omega_rad_s
    for i in range(out_times.shape[0]):
        interval = out_times[i] - t
        w_end = out_omegas[i]
        if interval > 0.0:
            alpha = (w_end - w) / interval
            # At most max_step_s, and at least STEPS_PER_REVOLUTION steps a turn at any speed.
            fastest_turn = max(abs(w), abs(w_end))
            step_cap = max_step_s
            if fastest_turn * max_step_s * STEPS_PER_REVOLUTION > 2.0 * math.pi:
                step_cap = 2.0 * math.pi / (STEPS_PER_REVOLUTION * fastest_turn)
            n_sub = math.ceil(interval / step_cap - 1e-9)
            h_regular = interval / n_sub
            # Phase advance over a regular step at constant speed: the same for the whole interval.
            regular_half = w * 0.5 * h_regular
            regular_full = w * h_regular
            cos_rh = math.cos(regular_half)
            sin_rh = math.sin(regular_half)
            cos_rf = math.cos(regular_full)
            sin_rf = math.sin(regular_full)
            elapsed = 0.0
            while interval - elapsed > 1e-9 * h_regular:
                w0 = w + alpha * elapsed
                c0 = math.cos(state[4])
                s0 = math.sin(state[4])
                speed = _derivatives(state, c0, s0, w0, alpha, p, axes, counts, k1)
                if speed > fastest:
                    fastest = speed
                h = _step_length(state, k1, axes, band, h_regular, band_step_s)
                if h > interval - elapsed:
                    h = interval - elapsed
                w_mid = w0 + alpha * (0.5 * h)
                w1 = w0 + alpha * h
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
                c_mid = c0 * cos_half - s0 * sin_half
                s_mid = s0 * cos_half + c0 * sin_half
                c1 = c0 * cos_full - s0 * sin_full
                s1 = s0 * cos_full + c0 * sin_full
                for n in range(STATE_SIZE):
                    tmp[n] = state[n] + 0.5 * h * k1[n]
                _derivatives(tmp, c_mid, s_mid, w_mid, alpha, p, axes, counts, k2)
                for n in range(STATE_SIZE):
                    tmp[n] = state[n] + 0.5 * h * k2[n]
                _derivatives(tmp, c_mid, s_mid, w_mid, alpha, p, axes, counts, k3)
                for n in range(STATE_SIZE):
                    tmp[n] = state[n] + h * k3[n]
                _derivatives(tmp, c1, s1, w1, alpha, p, axes, counts, k4)
                for n in range(STATE_SIZE):
                    state[n] += (h / 6.0) * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])
                state[4] += full_turn
                elapsed += h
            t = out_times[i]
            w = w_end
        for n in range(STATE_SIZE):
            out[i, n] = state[n]
    return fastest


__all__ = ["PARAMETER_LAYOUT", "STATE_SIZE", "advance"]
