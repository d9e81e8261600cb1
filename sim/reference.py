"""A tight-tolerance adaptive reference (scipy ``solve_ivp``) of the same equations.

It exists to measure the fixed-step kernel's accuracy (bench/bench_model.py, tests), so it is
written independently of the kernel, straight from the vector form of the equations of motion.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp

from sim.parameters import RigParameters
from sim.speed import rpm_to_rad_s

FloatArray = npt.NDArray[np.float64]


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
