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

__all__ = [
    "CREEP_STEP_FRACTION",
    "LOOKAHEAD",
    "NEAR_STICK",
    "PARAMETER_LAYOUT",
    "SHORTEST_STEP_FRACTION",
    "STATE_SIZE",
    "STEPS_ACROSS_BAND",
    "STEPS_PER_REVOLUTION",
]
