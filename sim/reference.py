"""Tight-tolerance adaptive references (scipy ``solve_ivp``) of the same equations.

They exist to measure the compiled kernels' accuracy (bench/bench_model.py, tests), so they are
written independently of the kernels, straight from the vector form of the equations of motion:
``reference_states`` with the regularised friction law, ``exact_reference`` with the exact one.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from sim.parameters import RigParameters
from sim.speed import rpm_to_rad_s

FloatArray = npt.NDArray[np.float64]

REFERENCE_STEPS_PER_REVOLUTION = 128


def reference_states(
    params: RigParameters,
    rpm: float,
    times_s: FloatArray,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    method: str = "DOP853",
    ramp_rpm_per_s: float = 0.0,
    tangential: bool = True,
) -> FloatArray:
    """(n, 6) states x, y, vx, vy, phase, E_d at ``times_s`` from rest, the drum at ``rpm`` at
    t = 0 and changing at ``ramp_rpm_per_s`` (0: the paper's constant speed). ``tangential=False``
    drops the φ̈ part of the unbalance force, to show what it contributes."""
    omega0 = rpm_to_rad_s(rpm)
    alpha = rpm_to_rad_s(ramp_rpm_per_s)
    springs = np.array(params.spring_axes)
    stiffness = params.spring_stiffness_n_m * springs.T @ springs
    axes = np.array([d.axis for d in params.dampers]).reshape(-1, 2)
    law = params.damper_law
    eps = params.stick_velocity_m_s
    mass = params.tub_mass_kg
    m_r = params.unbalance_mass_kg * params.unbalance_radius_m

    def rhs(t: float, s: FloatArray) -> FloatArray:
        u, velocity, phase = s[0:2], s[2:4], s[4]
        omega = omega0 + alpha * t
        v = axes @ velocity
        speed = np.minimum(np.abs(v), law.valid_speed_m_s)  # held beyond the fitted range
        force = v / np.sqrt(v * v + eps * eps) * (law.c2 + law.c1 * speed + law.c0 * speed**2)
        total = -stiffness @ u - axes.T @ force
        c, sn = np.cos(phase), np.sin(phase)
        a = alpha if tangential else 0.0
        total += m_r * np.array([omega**2 * c + a * sn, omega**2 * sn - a * c])
        return np.concatenate([velocity, total / mass, [omega, float(force @ v)]])

    solution = solve_ivp(
        rhs,
        (0.0, float(times_s[-1])),
        np.zeros(6),
        method=method,
        t_eval=times_s,
        rtol=rtol,
        atol=atol,
    )
    if not solution.success:
        raise RuntimeError(f"reference solver failed: {solution.message}")
    return np.asarray(solution.y.T, dtype=np.float64)


@dataclass(frozen=True, slots=True, eq=False)
class ExactReference:
    """An event-driven solution with the damper law set-valued at v = 0 (``exact_reference``)."""

    times_s: FloatArray
    states: FloatArray  # (n, 6) x, y, vx, vy, phase, E_d
    damper_forces_n: FloatArray  # (n_dampers, n) axial force, tension positive
    events: int  # mode changes on the way


class _Groups:
    """The dampers sharing an axis, as one: their axes, capacities (n·C2) and modes."""

    def __init__(self, params: RigParameters) -> None:
        axes: list[tuple[float, float]] = []
        members: list[list[int]] = []
        for j, damper in enumerate(params.dampers):
            for g, axis in enumerate(axes):
                if np.allclose(axis, damper.axis, rtol=0, atol=1e-15):
                    members[g].append(j)
                    break
            else:
                axes.append(damper.axis)
                members.append([j])
        self.axes = np.array(axes, dtype=np.float64).reshape(-1, 2)
        self.members = members
        self.counts = np.array([len(m) for m in members], dtype=np.float64)
        self.capacity = self.counts * params.damper_law.c2


def exact_reference(
    params: RigParameters,
    rpm: float,
    times_s: FloatArray,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-13,
    ramp_rpm_per_s: float = 0.0,
) -> ExactReference:
    """The model with the exact (set-valued) friction law, integrated by events, from rest.

    Written apart from the compiled kernel (sim/kernel_stick.py) and with another method, to
    measure it: between mode changes scipy's DOP853 integrates the smooth equations of the
    current modes, each stuck group's holding force solved with the acceleration from the
    equality-constrained balance (a KKT linear system); the mode changes are solve_ivp's own
    terminal events (a slipping piston's velocity reaching 0, a holding force reaching n·C2),
    and the new modes at a velocity zero are found by trying every stick/slip pattern of the
    groups at rest against the conditions a pattern must meet (stuck: |λ| ≤ n·C2; slipping from
    rest: accelerating the way it slips), the most stuck first."""
    omega0 = rpm_to_rad_s(rpm)
    alpha = rpm_to_rad_s(ramp_rpm_per_s)
    springs = np.array(params.spring_axes)
    stiffness = params.spring_stiffness_n_m * springs.T @ springs
    law = params.damper_law
    mass = params.tub_mass_kg
    m_r = params.unbalance_mass_kg * params.unbalance_radius_m
    groups = _Groups(params)
    n_groups = groups.axes.shape[0]

    def magnitude(speed: float) -> float:
        held = min(speed, law.valid_speed_m_s)
        return law.c2 + law.c1 * held + law.c0 * held * held

    def other_forces(t: float, s: FloatArray) -> FloatArray:
        omega = omega0 + alpha * t
        c, sn = math.cos(s[4]), math.sin(s[4])
        unbalance = m_r * np.array([omega**2 * c + alpha * sn, omega**2 * sn - alpha * c])
        return np.asarray(-stiffness @ s[0:2] + unbalance, dtype=np.float64)

    def balance(t: float, s: FloatArray, modes: list[int]) -> tuple[FloatArray, FloatArray, float]:
        """Acceleration, each group's axial force, and the friction power in ``modes``
        (0 stuck, ±1 slipping; a slipping group at rest pushes with n·C2)."""
        force = other_forces(t, s)
        group_force = np.zeros(n_groups)
        power = 0.0
        stuck = [g for g in range(n_groups) if modes[g] == 0]
        for g in range(n_groups):
            if modes[g] != 0:
                v = float(groups.axes[g] @ s[2:4])
                group_force[g] = modes[g] * groups.counts[g] * magnitude(max(modes[g] * v, 0.0))
                force -= group_force[g] * groups.axes[g]
                power += group_force[g] * v
        if not stuck:
            return force / mass, group_force, power
        # [M·I  Eᵀ] [a]   [f]
        # [E    0 ] [λ] = [0]   (E: the stuck axes as rows)
        e = groups.axes[stuck]
        k = len(stuck)
        system = np.zeros((2 + k, 2 + k))
        system[0:2, 0:2] = mass * np.eye(2)
        system[0:2, 2:] = e.T
        system[2:, 0:2] = e
        rhs = np.concatenate([force, np.zeros(k)])
        solution = np.linalg.solve(system, rhs)
        group_force[stuck] = solution[2:]
        return solution[0:2], group_force, power

    def modes_at_rest(t: float, s: FloatArray, modes: list[int], resting: list[int]) -> list[int]:
        patterns = sorted(
            itertools.product((0, 1, -1), repeat=len(resting)),
            key=lambda pattern: sum(1 for m in pattern if m != 0),
        )
        for pattern in patterns:
            trial = list(modes)
            for g, m in zip(resting, pattern, strict=True):
                trial[g] = m
            acceleration, group_force, _ = balance(t, s, trial)
            fits = True
            for g, m in zip(resting, pattern, strict=True):
                if m == 0:
                    fits &= abs(group_force[g]) <= groups.capacity[g] * (1 + 1e-12) + 1e-12
                else:
                    fits &= m * float(groups.axes[g] @ acceleration) > 0.0
            if fits:
                return trial
        raise RuntimeError(f"no consistent stick/slip pattern at t = {t:.9f} s")

    def rest_velocity(s: FloatArray, resting: list[int]) -> None:
        """Remove the velocity along the resting groups' axes (the event's round-off)."""
        e = groups.axes[resting]
        if e.shape[0] >= 2:
            s[2:4] = 0.0
        elif e.shape[0] == 1:
            s[2:4] -= (e[0] @ s[2:4]) * e[0]

    # solve_ivp looks for an event's sign change between its steps only; held still, the tub's
    # equations would let it step over a whole revolution and miss a holding force that
    # exceeds its capacity and returns within it. So: at least 128 steps a revolution.
    fastest = max(abs(omega0), abs(omega0 + alpha * float(times_s[-1])), 1.0)
    max_step = 2.0 * math.pi / (REFERENCE_STEPS_PER_REVOLUTION * fastest)
    state = np.zeros(6)
    active = [g for g in range(n_groups) if groups.counts[g] > 0]
    modes = modes_at_rest(0.0, state, [0] * n_groups, active)
    end = float(times_s[-1])
    out_states = np.empty((times_s.size, 6))
    out_forces = np.empty((times_s.size, n_groups))
    t = 0.0
    events = 0
    stalled = 0
    while True:
        current = list(modes)

        def rhs(time: float, s: FloatArray, current: list[int] = current) -> FloatArray:
            acceleration, _, power = balance(time, s, current)
            return np.concatenate([s[2:4], acceleration, [omega0 + alpha * time, power]])

        functions = []
        for g in active:
            if current[g] != 0:

                def slowing(
                    time: float, s: FloatArray, g: int = g, modes: list[int] = current
                ) -> float:
                    return float(modes[g] * (groups.axes[g] @ s[2:4]))

                functions.append(_event(slowing))
            else:
                for side in (1.0, -1.0):

                    def holding(
                        time: float,
                        s: FloatArray,
                        g: int = g,
                        side: float = side,
                        modes: list[int] = current,
                    ) -> float:
                        return float(groups.capacity[g] - side * balance(time, s, modes)[1][g])

                    functions.append(_event(holding))
        solution = solve_ivp(
            rhs,
            (t, end),
            state,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            events=functions,
            dense_output=True,
            max_step=max_step,
        )
        if not solution.success:
            raise RuntimeError(f"reference solver failed: {solution.message}")
        t_stop = float(solution.t[-1])
        inside = (times_s >= t) & (times_s <= t_stop)
        if np.any(inside):
            for i in np.flatnonzero(inside):
                s = solution.sol(times_s[i])
                out_states[i] = s
                out_forces[i] = balance(float(times_s[i]), s, current)[1]
        if solution.status != 1:
            break
        state = np.array(solution.y[:, -1])
        stalled = stalled + 1 if t_stop - t < 1e-12 else 0
        if stalled > 20:
            raise RuntimeError(f"reference: mode changes without progress at t = {t_stop:.9f} s")
        t = t_stop
        events += 1
        fired = next(k for k, hits in enumerate(solution.t_events) if hits.size)
        which = [g for g in active for _ in range(1 if current[g] != 0 else 2)][fired]
        if current[which] != 0:
            resting = [g for g in active if g == which or current[g] == 0]
            rest_velocity(state, resting)
            modes = modes_at_rest(t, state, current, resting)
        else:
            modes = list(current)
            modes[which] = 1 if balance(t, state, current)[1][which] > 0 else -1
    damper_forces = np.empty((len(params.dampers), times_s.size))
    for g, members in enumerate(groups.members):
        for j in members:
            damper_forces[j] = out_forces[:, g] / groups.counts[g]
    return ExactReference(times_s, out_states, damper_forces, events)


def _event(function: Callable[[float, FloatArray], float]) -> Callable[[float, FloatArray], float]:
    """A terminal event of solve_ivp when ``function`` falls through 0."""
    function.terminal = True  # type: ignore[attr-defined]
    function.direction = -1.0  # type: ignore[attr-defined]
    return function
