"""What the paper printed: its study grid, its Table 2 and the E_d values it quotes for Fig. 8.

Kept apart from the computation so each number can be checked against the paper in one place.
"""

from __future__ import annotations

PAPER_SPEEDS_RPM: tuple[float, ...] = (600.0, 800.0)
PAPER_THETA_D_DEG: tuple[float, ...] = tuple(float(a) for a in range(10, 46))
PAPER_CONFIGURATIONS: tuple[str, ...] = ("1R1L", "1R2L", "2R2L", "3R3L", "2R4L", "2R5L")
PAPER_ORBIT_THETA_D_DEG: tuple[float, ...] = (10.0, 20.0, 30.0, 33.0, 40.0, 45.0)
# The paper's suitable set (its Section 5): the other configurations are implied not to be.
PAPER_SUITABLE_CONFIGURATIONS: tuple[str, ...] = ("1R1L", "1R2L", "2R2L", "3R3L")
PAPER_RIG_CONFIGURATION = "1R2L"
PAPER_RIG_THETA_D_DEG = 33.0
# The inclinations the paper calls stable, and the range it recommends (as production uses).
PAPER_STABLE_THETA_D_DEG = (30.0, 35.0)
PAPER_RECOMMENDED_THETA_D_DEG = (30.0, 33.0)

# Table 2 of the paper, amplitudes in mm (half the peak-to-peak), keyed (rpm, axis).
TABLE2_MEASURED_MM: dict[tuple[float, str], float] = {
    (600.0, "x"): 4.61,
    (600.0, "y"): 5.89,
    (800.0, "x"): 4.48,
    (800.0, "y"): 5.36,
}
TABLE2_PAPER_LINEAR_MM: dict[tuple[float, str], float] = {
    (600.0, "x"): 4.57,
    (600.0, "y"): 4.85,
    (800.0, "x"): 4.58,
    (800.0, "y"): 4.73,
}
TABLE2_PAPER_NONLINEAR_MM: dict[tuple[float, str], float] = {
    (600.0, "x"): 5.04,
    (600.0, "y"): 6.45,
    (800.0, "x"): 4.93,
    (800.0, "y"): 5.78,
}
# The values the paper quotes in its text for Fig. 8 (rpm → θD → value at 10 s). It calls them J,
# but they come from ∫(F_LD·x_LD + F_RD·x_RD) dt, whose unit is N·m·s.
PAPER_FIG8_VALUES_N_M_S: dict[float, dict[float, float]] = {
    600.0: {10.0: 8.16, 33.0: 7.38, 40.0: 8.18},
    800.0: {10.0: 7.20, 33.0: 6.85, 40.0: 11.6},
}

__all__ = [
    "PAPER_CONFIGURATIONS",
    "PAPER_FIG8_VALUES_N_M_S",
    "PAPER_ORBIT_THETA_D_DEG",
    "PAPER_RECOMMENDED_THETA_D_DEG",
    "PAPER_RIG_CONFIGURATION",
    "PAPER_RIG_THETA_D_DEG",
    "PAPER_SPEEDS_RPM",
    "PAPER_STABLE_THETA_D_DEG",
    "PAPER_SUITABLE_CONFIGURATIONS",
    "PAPER_THETA_D_DEG",
    "TABLE2_MEASURED_MM",
    "TABLE2_PAPER_LINEAR_MM",
    "TABLE2_PAPER_NONLINEAR_MM",
]
