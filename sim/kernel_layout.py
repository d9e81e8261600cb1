"""The kernel's layouts and stepping constants, readable without loading numba.

``sim/kernel.py`` compiles these values into the integrator; the model (``sim/model.py``) needs
them to size its arrays and choose its steps before any run, and must not load numba for that.
The kernel's compiled copy is cached under a digest of this file and of ``kernel.py``
(``sim/kernel_cache.py``), so changing a value here recompiles the kernel.
"""

from __future__ import annotations

STATE_SIZE = 6
PARAMETER_LAYOUT = (
    "mass",
    "m_r",
    "kxx",
    "kxy",
    "kyy",
    "c0",
    "c1",
    "c2",
    "stick_velocity",
    "law_speed_limit",
    "inverse_mass",  # 1/mass: a division costs as much as the rest of the rates together
)

# The regularised friction law switches sign within ±NEAR_STICK·ε of zero piston speed. A step
# that jumps across that band gets each switch's impulse wrong, and the errors pile up in the
# weakly damped horizontal mode; near stick, a step at the stability limit gets the creep wrong.
# So the step shortens to land on the band's edge, crosses the band in a few steps, and stays
# short while a piston creeps inside it.
NEAR_STICK = 3.0
STEPS_ACROSS_BAND = 4.0
SHORTEST_STEP_FRACTION = 1.0 / 64.0
CREEP_STEP_FRACTION = 1.0 / 8.0
# RK4 on the forced response: 64 steps a turn keep its phase error below 1e-8 a turn.
STEPS_PER_REVOLUTION = 64.0
# Margin on the linear forecast of when a piston reaches the band (its acceleration changes).
LOOKAHEAD = 1.5

# The exact-stick kernel (sim/kernel_stick.py). A group's mode: +1 / −1 slipping with its piston
# extending / shortening, 0 stuck; MODE_UNKNOWN until the kernel has worked it out.
MODE_UNKNOWN = 2.0
# An event is first bracketed by sampling the step's interpolant at this many points (so that a
# piston setting off from rest is not found at rest again), then found to round-off.
EVENT_BRACKET_SAMPLES = 16
EVENT_ROOT_ITERATIONS = 60
# A holding force within this of the capacity still holds (round-off between two evaluations of
# the same force must not make a group slip and stick again on the spot).
HOLD_TOLERANCE_N = 1e-9
# An event this close to the step's start is handled where the step starts; a run of this many
# events that move no time (a degenerate case) ends event handling for that step.
SHORTEST_EVENT_STEP_S = 1e-13
MAX_EVENTS_WITHOUT_PROGRESS = 8
# The exact kernel turns the phase's cosine and sine by each step's rotation, and computes them
# from the phase afresh this often (a rotation's round-off is 1e-16 a step).
EXACT_PHASE_EVERY = 256
# The kernels' scratch, handed in by the model (they allocate nothing): the exact kernel's is the
# state and the rows of a step's rates, its end and RK4's stages; the regularised one's RK4's.
EXACT_WORK_ROWS = 9
REGULARISED_WORK_ROWS = 5
# The exact kernel's longest step and fewest steps a turn: its error is of fourth order in the
# step, and at these (6 ms up to 625 rpm, 4.7 ms at 800 rpm) every figure is within 1.2e-4 of the
# converged reference (docs/model.md), a hundredth of the 1 % asked of it.
EXACT_MAX_STEP_S = 6e-3
EXACT_STEPS_PER_REVOLUTION = 16.0

__all__ = [
    "CREEP_STEP_FRACTION",
    "EVENT_BRACKET_SAMPLES",
    "EVENT_ROOT_ITERATIONS",
    "EXACT_MAX_STEP_S",
    "EXACT_PHASE_EVERY",
    "EXACT_STEPS_PER_REVOLUTION",
    "EXACT_WORK_ROWS",
    "HOLD_TOLERANCE_N",
    "LOOKAHEAD",
    "MAX_EVENTS_WITHOUT_PROGRESS",
    "MODE_UNKNOWN",
    "NEAR_STICK",
    "PARAMETER_LAYOUT",
    "REGULARISED_WORK_ROWS",
    "SHORTEST_EVENT_STEP_S",
    "SHORTEST_STEP_FRACTION",
    "STATE_SIZE",
    "STEPS_ACROSS_BAND",
    "STEPS_PER_REVOLUTION",
]
