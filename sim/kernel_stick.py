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

import numpy as np
import numpy.typing as npt

from sim.kernel_cache import kernel_function
from sim.kernel_layout import (
    EXACT_PHASE_EVERY,
    MAX_EVENTS_WITHOUT_PROGRESS,
    MODE_UNKNOWN,
    SHORTEST_EVENT_STEP_S,
    STATE_SIZE,
)
from sim.kernel_stick_events import breakaway, outputs_in_step, velocity_zero
from sim.kernel_stick_forces import (
    capacity,
    rates_at_phase,
    resolve_at_rest,
    rk4_step,
    state_rates,
    step_turn,
)

FloatArray = npt.NDArray[np.float64]


@kernel_function(nogil=True, error_model="numpy", reference_counted=False)
def advance(
    work: FloatArray,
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
    group_work: FloatArray,
    at_rest: npt.NDArray[np.bool_],
) -> float:
    """Advance the state (the first of ``work``'s ``EXACT_WORK_ROWS`` rows, the others scratch)
    and ``modes`` in place from ``time_s`` through every output time; fill ``out`` (states),
    ``out_forces`` (each group's axial force, tension positive) and ``out_modes``. ω is linear
    between consecutive known points, as in ``sim.kernel.advance``. Returns the largest piston
    speed met on the way. ``group_work`` (3 rows of a value per group) and ``at_rest`` (a flag
    per group) come as zeros and False.

    Steps are at most ``max_step_s`` and ``steps_per_revolution`` a turn. Without ``dense``
    every output time ends a step (so a run cut into blocks is the same run, to round-off);
    with it, the output times along which ω is one straight line (a constant speed, a ramp)
    are one stretch that the kernel crosses in its own steps, each output interpolated on its
    step (a whole run at a rate far above what the steps need costs its steps, not its
    outputs).

    Its scratch is handed in so that it allocates nothing, and so is compiled without
    reference counts (``kernel_function``): their atomic operations on every array handed to
    a helper took 64 % of a run at 600 rpm."""
    n_groups = axes.shape[0]
    n_out = out_times.shape[0]
    # A step: its start (the state), the rates there, its end and the rates there.
    ends = work[0:4]
    state = work[0]
    k1 = work[1]
    new = work[2]
    k_end = work[3]
    stages = work[4:8]  # RK4's k2, k3, k4 and its stages' states
    tmp = work[7]
    probe = work[8]
    forces = group_work[0]
    scratch = group_work[1]
    forces_end = group_work[2]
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
        resolve_at_rest(state, c0, s0, w, 0.0, p, axes, counts, modes, at_rest)
    state_rates(state, c0, s0, w, 0.0, p, axes, counts, modes, k1, forces)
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
                speed = state_rates(state, c0, s0, w0, alpha, p, axes, counts, modes, k1, forces)
                if speed > fastest:
                    fastest = speed
                # A holding force beyond capacity already (the phase was shifted, ω jumped
                # at the interval's start): that group breaks away now.
                broke = False
                if stalled < MAX_EVENTS_WITHOUT_PROGRESS:
                    for g in range(n_groups):
                        if modes[g] == 0.0 and abs(forces[g]) > capacity(g, p, counts):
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
                turn = (cos_rh, sin_rh, cos_rf, sin_rf, regular_full)
            else:
                turn = step_turn(w0, alpha, h)
            # The step, and once more to end on its earliest event if it has one (h = 0: the
            # event is where the step starts).
            event_group = -1
            event_side = 0.0
            while True:
                if held:
                    # Both groups stuck: the tub stands still, only the drum turns.
                    for n in range(STATE_SIZE):
                        new[n] = state[n]
                    new[4] = state[4] + turn[4]
                    c1 = c0 * turn[2] - s0 * turn[3]
                    s1 = s0 * turn[2] + c0 * turn[3]
                else:
                    c1, s1 = rk4_step(
                        state,
                        k1,
                        h,
                        c0,
                        s0,
                        turn,
                        w0,
                        alpha,
                        p,
                        axes,
                        counts,
                        modes,
                        stages,
                        scratch,
                        new,
                    )
                speed = state_rates(
                    new, c1, s1, w0 + alpha * h, alpha, p, axes, counts, modes, k_end, forces_end
                )
                if event_group >= 0 or stalled >= MAX_EVENTS_WITHOUT_PROGRESS:
                    break
                first_event = 2.0
                for g in range(n_groups):
                    if counts[g] == 0.0:
                        continue
                    ex = axes[g, 0]
                    ey = axes[g, 1]
                    theta = 2.0
                    side = 0.0
                    if modes[g] != 0.0:
                        if modes[g] * (new[2] * ex + new[3] * ey) < 0.0:
                            theta = velocity_zero(h, ends, ex, ey, modes[g])
                    elif abs(forces_end[g]) > capacity(g, p, counts):
                        side = 1.0 if forces_end[g] > 0.0 else -1.0
                        theta = breakaway(
                            g, side, h, ends, w0, alpha, p, axes, counts, modes, probe, tmp, scratch
                        )
                    if theta < first_event:
                        first_event = theta
                        event_group = g
                        event_side = side
                if event_group < 0:
                    break
                h *= first_event
                if not h > SHORTEST_EVENT_STEP_S:
                    h = 0.0
                    break
                turn = step_turn(w0, alpha, h)
            if event_group < 0 and speed > fastest:
                fastest = speed
            if h > 0.0:
                # The step taken: its outputs on its interpolant, and its end.
                if dense:
                    i = outputs_in_step(
                        i,
                        last,
                        t + elapsed,
                        h,
                        ends,
                        w0,
                        alpha,
                        p,
                        axes,
                        counts,
                        modes,
                        probe,
                        tmp,
                        scratch,
                        out_times,
                        out,
                        out_forces,
                        out_modes,
                    )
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
            else:
                stalled += 1
            if event_group < 0:
                continue
            g = event_group
            if modes[g] != 0.0:
                # A piston came to rest: it and every stuck group are at rest now.
                for k in range(n_groups):
                    at_rest[k] = k == g or (modes[k] == 0.0 and counts[k] != 0.0)
                w_event = w + alpha * elapsed
                resolve_at_rest(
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
                modes[g] = event_side
            fresh = True
        if fresh:
            # The modes changed at the stretch's very end: the forces in the new modes.
            rates_at_phase(state, state[4], w_end, alpha, p, axes, counts, modes, k1, forces)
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


__all__ = ["advance"]
