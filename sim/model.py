"""The 2-DOF tub model: one integrator for whole runs and for block-by-block streaming.

``LiveModel.advance`` moves the model over the next stretch of time with that stretch's measured
spin speed and resumes exactly where it stopped: the live comparison calls it once per DAQ block,
and ``simulate`` calls it once for a whole run, so both uses share one code path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim import kernel_layout
from sim.parameters import FRICTION_LAWS, ParameterError, RigParameters

FloatArray = npt.NDArray[np.float64]

# RK4's stability interval on the negative real axis is about [-2.785, 0].
_RK4_REAL_STABILITY = 2.785
# The regularised law's longest step (its error is of first order in ε, and its steps cross the
# switch band shortened: sim/kernel.py).
REGULARISED_MAX_STEP_S = 1e-3

# The fewest integrated output points a second a caller at a high sample rate needs: 10 000
# resolves the orbit at the model's top speed (5000 rpm, 83 Hz: 120 points a turn, where linear
# interpolation between points is within (2π/120)²/8 = 0.03 % of the amplitude; at 1400 rpm
# 0.003 %), and at the rig's usual 10 kS/s every sample is integrated.
MIN_OUTPUT_RATE_HZ = 10_000.0


def output_every_for(sample_rate_hz: float) -> int:
    """The ``LiveModel.advance`` stride for a sample rate: every sample up to 20 kS/s, then
    every k-th with at least ``MIN_OUTPUT_RATE_HZ`` points a second (14 at 142 857 S/s)."""
    return max(1, math.floor(sample_rate_hz / MIN_OUTPUT_RATE_HZ))


@dataclass(frozen=True, slots=True)
class SolverSettings:
    """Step control. The regular step is the smaller of ``max_step_s`` and a fraction of the
    explicit stability limit set by the friction law's slope outside the switch band
    (|v| > NEAR_STICK·ε); inside the band, where the slope peaks at C2/ε, steps are shortened to
    that fraction of its own, much tighter, limit (see ``sim.kernel``). ``max_step_s`` None
    takes the friction law's own: ``EXACT_MAX_STEP_S`` and ``EXACT_STEPS_PER_REVOLUTION`` with
    the exact law (its error is of fourth order in the step, docs/model.md), 1 ms and 64 steps
    a turn with the regularised one."""

    max_step_s: float | None = None
    stability_fraction: float = 0.7

    def __post_init__(self) -> None:
        if self.max_step_s is not None and not (
            math.isfinite(self.max_step_s) and self.max_step_s > 0
        ):
            raise ParameterError(f"max_step_s = {self.max_step_s!r}: must be > 0")
        if not 0 < self.stability_fraction <= 1:
            raise ParameterError(
                f"stability_fraction = {self.stability_fraction!r}: must be in (0, 1]"
            )


@dataclass(frozen=True, slots=True, eq=False)
class CompiledParameters:
    """The arrays the kernel takes, derived once from RigParameters."""

    vector: FloatArray
    axes: FloatArray
    counts: FloatArray
    damper_axes: FloatArray
    spring_axes: FloatArray
    step_s: float
    band_step_s: float
    exact: bool
    damper_groups: npt.NDArray[np.intp]  # each damper's group (its row in ``axes``)

    @classmethod
    def build(cls, params: RigParameters, settings: SolverSettings) -> CompiledParameters:
        springs = np.array(params.spring_axes, dtype=np.float64)
        stiffness = params.spring_stiffness_n_m * (springs.T @ springs)
        law = params.damper_law
        vector = np.array(
            [
                params.tub_mass_kg,
                params.unbalance_mass_kg * params.unbalance_radius_m,
                stiffness[0, 0],
                stiffness[0, 1],
                stiffness[1, 1],
                law.c0,
                law.c1,
                law.c2,
                params.stick_velocity_m_s,
                law.valid_speed_m_s,
                1.0 / params.tub_mass_kg,
            ],
            dtype=np.float64,
        )
        # Dampers sharing an axis act as one with a multiple of the force: fewer evaluations.
        # The multiple is the sum of their own law factors (a worn damper counts for less):
        # they share the piston velocity, so each carries its own factor times the law.
        grouped: dict[tuple[float, float], float] = {}
        for damper in params.dampers:
            grouped[damper.axis] = grouped.get(damper.axis, 0.0) + damper.law_scale
        axes = np.array(list(grouped) or [(0.0, 1.0)], dtype=np.float64).reshape(-1, 2)
        counts = np.array(list(grouped.values()) or [0], dtype=np.float64)
        groups = np.array([list(grouped).index(d.axis) for d in params.dampers], dtype=np.intp)
        damper_axes = np.array([d.axis for d in params.dampers], dtype=np.float64).reshape(-1, 2)
        limit = settings.stability_fraction * _RK4_REAL_STABILITY * params.tub_mass_kg
        exact = params.friction_law == "exact"
        max_step = settings.max_step_s
        if max_step is None:
            max_step = kernel_layout.EXACT_MAX_STEP_S if exact else REGULARISED_MAX_STEP_S

        def stable_step(slope: float) -> float:
            return limit / slope if slope > 0 else math.inf

        n_dampers = float(np.sum(counts))
        if exact:
            if len(grouped) > 2:
                raise ParameterError(
                    f"dampers: {len(grouped)} different axes; the exact friction law takes "
                    "dampers on two axes at most (one inclination a side): use "
                    "friction_law = 'regularised' for more"
                )
            # Set-valued at v = 0, the law is no stiffer than its viscous part C1 + 2·C0·|v|.
            speed = min(law.valid_speed_m_s, 10.0)
            slope = n_dampers * (law.c1 + 2.0 * max(law.c0, 0.0) * speed)
            step = min(max_step, stable_step(slope))
            return cls(vector, axes, counts, damper_axes, springs, step, step, True, groups)
        eps = params.stick_velocity_m_s
        band = kernel_layout.NEAR_STICK * eps
        # d/dv of C2·v/√(v²+ε²) is C2·ε²/(v²+ε²)^1.5: C2/ε at v = 0, 32× less at the band edge.
        slope_inside = n_dampers * (law.c2 / eps + law.c1)
        slope_outside = n_dampers * (law.c2 * eps * eps / (band * band + eps * eps) ** 1.5 + law.c1)
        step = min(max_step, stable_step(slope_outside))
        band_step = min(step * kernel_layout.CREEP_STEP_FRACTION, stable_step(slope_inside))
        return cls(vector, axes, counts, damper_axes, springs, step, band_step, False, groups)


@dataclass(frozen=True, slots=True, eq=False)
class Trace:
    """The model's output at the requested times, with the forces the load cells would read."""

    params: RigParameters
    times_s: FloatArray
    omega_rad_s: FloatArray
    states: FloatArray  # (n, 6): x, y, vx, vy, phase, E_d
    damper_axes: FloatArray
    spring_axes: FloatArray
    max_piston_speed_m_s: float
    # With the exact friction law (None with the regularised one): (n, groups) each damper
    # group's axial force, tension positive, the holding force while it is stuck, and its mode
    # (+1 / −1 slipping with the piston extending / shortening, 0 stuck); each damper's group
    # and the dampers in each group.
    group_forces_n: FloatArray | None = None
    group_modes: FloatArray | None = None
    damper_groups: npt.NDArray[np.intp] | None = None
    group_counts: FloatArray | None = None

    @property
    def n_samples(self) -> int:
        return int(self.times_s.shape[0])

    @property
    def x_m(self) -> FloatArray:
        return self.states[:, 0]

    @property
    def y_m(self) -> FloatArray:
        return self.states[:, 1]

    @property
    def vx_m_s(self) -> FloatArray:
        return self.states[:, 2]

    @property
    def vy_m_s(self) -> FloatArray:
        return self.states[:, 3]

    @property
    def phase_rad(self) -> FloatArray:
        return self.states[:, 4]

    @property
    def dissipated_energy_j(self) -> FloatArray:
        return self.states[:, 5]

    @property
    def beyond_fit_range(self) -> bool:
        """True when some piston moved faster than the damper law was fitted for."""
        return self.max_piston_speed_m_s > self.params.damper_law.valid_speed_m_s

    @property
    def piston_speeds_m_s(self) -> FloatArray:
        """(n_dampers, n) piston velocity along each damper's axis (extension positive)."""
        # Written out rather than a matrix product: a 2-term sum per damper needs no BLAS call
        # (whose threads would spin on other cores for nothing).
        axes = self.damper_axes
        speeds = axes[:, 0:1] * self.states[:, 2]
        speeds += axes[:, 1:2] * self.states[:, 3]
        return speeds

    @property
    def stuck(self) -> npt.NDArray[np.bool_]:
        """(n_dampers, n) True where a damper is stuck (always False with the regularised law,
        whose pistons creep instead)."""
        if self.group_modes is None or self.damper_groups is None:
            return np.zeros((self.damper_axes.shape[0], self.n_samples), dtype=np.bool_)
        return np.ascontiguousarray(self.group_modes[:, self.damper_groups].T == 0.0)

    @property
    def damper_forces_n(self) -> FloatArray:
        """(n_dampers, n) axial damper force, tension positive: what a damper load cell reads.

        With the exact law: the group's force shared by its dampers in proportion to their own
        law factors (identical dampers on one axis hold alike; a worn one carries its factor of
        the law while slipping, and of the holding force while stuck)."""
        if (
            self.group_forces_n is not None
            and self.damper_groups is not None
            and self.group_counts is not None
        ):
            groups = self.damper_groups
            scales = np.array([d.law_scale for d in self.params.dampers], dtype=np.float64)
            shares = self.group_forces_n[:, groups] * (scales / self.group_counts[groups])
            return np.ascontiguousarray(shares.T)
        # (v / √(v² + ε²)) · (c2 + c1·s + c0·s²), s = min(|v|, valid speed), in place: at a
        # card's full rate each temporary is a few hundred kB; the same operations in the same
        # order as written out, so the same values.
        v = self.piston_speeds_m_s
        law = self.params.damper_law
        speed = np.abs(v)
        np.minimum(speed, law.valid_speed_m_s, out=speed)  # held beyond the fit, as the kernel
        law_value = speed * law.c1
        law_value += law.c2
        square = speed * law.c0
        square *= speed
        law_value += square
        eps = self.params.stick_velocity_m_s
        direction = v * v
        direction += eps * eps
        np.sqrt(direction, out=direction)
        np.divide(v, direction, out=direction)
        direction *= law_value
        own = [d.law_scale for d in self.params.dampers]
        if any(scale != 1.0 for scale in own):
            direction *= np.array(own, dtype=np.float64)[:, None]
        return direction

    @property
    def spring_forces_n(self) -> FloatArray:
        """(2, n) spring tension (right, left) including the static preload the cells also read.

        Moving the tub toward a spring's anchor shortens the spring and lowers its tension."""
        axes = self.spring_axes
        along = axes[:, 0:1] * self.states[:, 0] + axes[:, 1:2] * self.states[:, 1]
        return self.params.spring_preload_n - self.params.spring_stiffness_n_m * along


class LiveModel:
    """A model state that advances over successive stretches of time.

    It starts at rest at the static equilibrium at ``start_time_s``, phase ``initial_phase_rad``.
    ω between calls is taken linear from the last known speed to the first of the next call.
    """

    def __init__(
        self,
        params: RigParameters,
        settings: SolverSettings | None = None,
        *,
        start_time_s: float = 0.0,
        initial_phase_rad: float = 0.0,
        initial_omega_rad_s: float | None = None,
    ) -> None:
        self.params = params
        self.settings = settings or SolverSettings()
        self._compiled = CompiledParameters.build(params, self.settings)
        # The kernels' scratch, the state its first row (the exact kernel steps it there).
        self._work = np.zeros(
            (
                max(kernel_layout.EXACT_WORK_ROWS, kernel_layout.REGULARISED_WORK_ROWS + 1),
                kernel_layout.STATE_SIZE,
            ),
            dtype=np.float64,
        )
        self._state = self._work[0]
        # The exact law's damper-group modes (worked out by the kernel on its first call) and
        # forces at the model's time, carried between calls with the state.
        groups = self._compiled.axes.shape[0]
        self._modes = np.full(groups, kernel_layout.MODE_UNKNOWN, dtype=np.float64)
        self._forces: FloatArray | None = None
        self._state[4] = initial_phase_rad
        self._time_s = float(start_time_s)
        self._omega: float | None = initial_omega_rad_s

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def step_s(self) -> float:
        """The integration step in use."""
        return self._compiled.step_s

    @property
    def band_step_s(self) -> float:
        """The longest step taken while a piston is inside the friction law's switch band."""
        return self._compiled.band_step_s

    @property
    def state(self) -> FloatArray:
        """A copy of x, y, vx, vy, phase, E_d."""
        return self._state.copy()

    @property
    def phase_rad(self) -> float:
        return float(self._state[4])

    def set_parameters(self, params: RigParameters) -> None:
        """Go on from the present state with other parameters (a rig that changes during a run,
        the simulated card's wear): the motion is continuous, the forces follow the new law."""
        self.params = params
        self._compiled = CompiledParameters.build(params, self.settings)
        # A stuck group may no longer hold under the new law: its mode is found again from the
        # present state at the next step, as at the start.
        self._modes[:] = kernel_layout.MODE_UNKNOWN

    @property
    def exact_friction(self) -> bool:
        """True when the damper law is set-valued at v = 0 (sim/kernel_stick.py)."""
        return self._compiled.exact

    def shift_phase(self, delta_rad: float) -> None:
        """Turn the unbalance by ``delta_rad`` at once, a step of the drum angle. The session's
        phase lock does not use it: it turns its correction over a block as a speed, since a
        step once a block puts lines in the model's spectrum (rig/session/model.py)."""
        self._state[4] += delta_rad

    def advance(
        self,
        times_s: FloatArray,
        omega_rad_s: FloatArray,
        *,
        output_every: int = 1,
        dense: bool = False,
    ) -> Trace:
        """Advance through ``times_s`` at the speeds ``omega_rad_s``; the state at every time.

        ``output_every`` > 1 integrates to every that-many-th time only (and the last) and fills
        the times between by linear interpolation of the state: the integrator still takes its
        own steps (at most ``max_step_s``, at least 64 a revolution), so a sample rate far above
        what resolves the motion (a card at 142 kS/s) costs the interpolation, not a step per
        sample. Between those times ω is taken linear, as between any two output times.

        ``dense`` (the exact friction law only; a whole run, ``simulate``): the kernel crosses
        the output times along which ω is one straight line in its own steps and interpolates
        each output on its step, to the step's order (sim/kernel_stick.py), so a 1 kHz trace
        costs the steps the motion needs, not a step per output. Without it every output
        time ends a step, so that a run cut into blocks is the same run to round-off."""
        times = np.ascontiguousarray(times_s, dtype=np.float64)
        omegas = np.ascontiguousarray(omega_rad_s, dtype=np.float64)
        if times.ndim != 1 or times.shape != omegas.shape:
            raise ValueError("times and omegas must be 1-D arrays of the same length")
        if times.size and (times[0] < self._time_s or np.any(np.diff(times) <= 0)):
            raise ValueError(
                f"output times must be increasing and start at or after the model time "
                f"{self._time_s:.6f} s (got {times[0]:.6f} s)"
            )
        if not np.all(np.isfinite(omegas)):
            raise ValueError("spin speeds must be finite")
        if output_every < 1:
            raise ValueError(f"output_every must be >= 1, got {output_every}")
        n = times.size
        fastest = 0.0
        c = self._compiled
        groups = c.axes.shape[0]
        forces: FloatArray | None = None
        modes: FloatArray | None = None
        if n and output_every > 1 and n > 2:
            picks = np.arange(output_every - 1, n, output_every)
            if picks[-1] != n - 1:
                picks = np.append(picks, n - 1)
            knots = np.empty((picks.size + 1, kernel_layout.STATE_SIZE), dtype=np.float64)
            knots[0] = self._state
            knot_times = np.concatenate(([self._time_s], times[picks]))
            knot_forces = np.empty((picks.size + 1, groups), dtype=np.float64)
            knot_modes = np.empty((picks.size + 1, groups), dtype=np.float64)
            if c.exact and self._forces is None:
                # The forces at the model's own time are not known before its first call: the
                # kernel gives them as an output at that time (an interval of length 0).
                start = self._omega if self._omega is not None else float(omegas[0])
                fastest = self._integrate(
                    knot_times,
                    np.concatenate(([start], omegas[picks])),
                    knots,
                    knot_forces,
                    knot_modes,
                )
            else:
                knot_forces[0] = self._forces if self._forces is not None else 0.0
                knot_modes[0] = self._modes
                fastest = self._integrate(
                    times[picks], omegas[picks], knots[1:], knot_forces[1:], knot_modes[1:]
                )
            out = _interpolated(times, knot_times, knots, output_every)
            out[picks] = knots[1:]
            if c.exact:
                # Forces linear between knots (a slip's sign change spreads over one knot
                # interval, at most 0.1 ms), modes those of the knot before.
                forces = _interpolated(times, knot_times, knot_forces, output_every)
                forces[picks] = knot_forces[1:]
                modes = knot_modes[np.minimum(np.arange(n) // output_every, picks.size)]
                modes[picks] = knot_modes[1:]
        else:
            out = np.empty((n, kernel_layout.STATE_SIZE), dtype=np.float64)
            forces = np.empty((n, groups), dtype=np.float64)
            modes = np.empty((n, groups), dtype=np.float64)
            if n:
                fastest = self._integrate(times, omegas, out, forces, modes, dense)
        exact = c.exact  # the groups' forces and modes are the exact law's outputs only
        return Trace(
            self.params,
            times,
            omegas,
            out,
            c.damper_axes,
            c.spring_axes,
            float(fastest),
            group_forces_n=forces if exact else None,
            group_modes=modes if exact else None,
            damper_groups=c.damper_groups if exact else None,
            group_counts=c.counts if exact else None,
        )

    def _integrate(
        self,
        times: FloatArray,
        omegas: FloatArray,
        out: FloatArray,
        forces: FloatArray,
        modes: FloatArray,
        dense: bool = False,
    ) -> float:
        # Loaded on the first run, not on import: numba takes most of a second to load, and
        # a command can say what it is doing (or a run's thread load it) meanwhile.
        start_omega = self._omega if self._omega is not None else float(omegas[0])
        c = self._compiled
        if c.exact:
            from sim import kernel_stick

            groups = c.axes.shape[0]
            fastest = kernel_stick.advance(
                self._work,
                self._modes,
                self._time_s,
                start_omega,
                times,
                omegas,
                c.vector,
                c.axes,
                c.counts,
                c.step_s,
                kernel_layout.EXACT_STEPS_PER_REVOLUTION,
                dense,
                out,
                forces,
                modes,
                np.zeros((3, groups), dtype=np.float64),
                np.zeros(groups, dtype=np.bool_),
            )
            self._forces = forces[-1].copy()
            self._time_s = float(times[-1])
            self._omega = float(omegas[-1])
            return float(fastest)
        from sim import kernel

        fastest = kernel.advance(
            self._state,
            self._time_s,
            start_omega,
            times,
            omegas,
            c.vector,
            c.axes,
            c.counts,
            c.step_s,
            c.band_step_s,
            out,
            self._work[1 : 1 + kernel_layout.REGULARISED_WORK_ROWS],
        )
        self._time_s = float(times[-1])
        self._omega = float(omegas[-1])
        return float(fastest)


def _interpolated(
    times: FloatArray, knot_times: FloatArray, knots: FloatArray, every: int
) -> FloatArray:
    """The state at ``times`` by linear interpolation between the knots (the state at
    ``knot_times``: the model's time before ``times[0]``, then every ``every``-th time and the
    last). Sample ``i`` lies between knots ``i // every`` and the next: all columns in one
    broadcast (the segments are known, no search), not one ``np.interp`` a column."""
    n, columns = times.size, knots.shape[1]
    whole = (n // every) * every  # samples in whole segments; the rest end at the last knot
    out = np.empty((n, columns), dtype=np.float64)
    left_t = knot_times[:-1]
    span = np.diff(knot_times)
    slopes = np.diff(knots, axis=0) / span[:, None]
    segments = whole // every
    if segments:
        offsets = times[:whole].reshape(segments, every) - left_t[:segments, None]
        shaped = out[:whole].reshape(segments, every, columns)
        np.multiply(slopes[:segments, None, :], offsets[:, :, None], out=shaped)
        shaped += knots[:segments, None, :]
    if whole < n:
        tail = times[whole:] - left_t[segments]
        np.multiply(slopes[segments], tail[:, None], out=out[whole:])
        out[whole:] += knots[segments]
    return out


def compile_kernel() -> None:
    """Compile (or load from the cache) the integrators now (the exact friction law's and the
    regularised one's), with the types every run uses, so a caller can say so first instead of
    the first run pausing without a word."""
    for law in FRICTION_LAWS:
        LiveModel(RigParameters(friction_law=law)).advance(np.array([1e-3]), np.array([0.0]))
