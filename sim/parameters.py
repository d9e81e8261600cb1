"""The rig's physical parameters as frozen dataclasses, in SI units, defaulting to the paper's rig.

Every value is validated on construction so a bad number is reported where it is given, by field
name, instead of surfacing later as a NaN in a trace.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields, replace
from typing import Literal

STANDARD_GRAVITY_M_S2 = 9.80665

Side = Literal["R", "L"]
FrictionLaw = Literal["exact", "regularised"]
FRICTION_LAWS: tuple[FrictionLaw, ...] = ("exact", "regularised")

# How many dampers one side can carry: more than this is not a washing machine.
MAX_DAMPERS_PER_SIDE = 9

# The fastest a damper's piston can move on the rig: the tub's whole travel (±25 mm, the LVDTs'
# stroke) at the model's top speed (5000 rpm, 524 rad/s) is 13 m/s. A law is checked up to there.
REACHABLE_PISTON_SPEED_M_S = 0.025 * 5000.0 * 2.0 * math.pi / 60.0
# The largest force a damper law may give at a speed the rig reaches: the paper's dampers hold
# 59 N; ten meganewtons is no friction damper, and far larger forces overflow the model's
# arithmetic (a law with C1 = 1e308 passed every other check and then divided by zero).
MAX_DAMPER_FORCE_N = 1e7

_CONFIGURATION_PATTERN = re.compile(r"^\s*(\d+)\s*R\s*(\d+)\s*L\s*$", re.IGNORECASE)


class ParameterError(ValueError):
    """A parameter is missing, non-finite or outside what the model allows.

    The message names the field, the value given and what is allowed.
    """


def _require_finite(name: str, value: float) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(f"{name} = {value!r}: must be a finite number")


def _require_positive(name: str, value: float) -> None:
    _require_finite(name, value)
    if value <= 0:
        raise ParameterError(f"{name} = {value!r}: must be > 0")


def _require_angle(name: str, value: float, low: float, high: float) -> None:
    _require_finite(name, value)
    if not low < value < high:
        raise ParameterError(
            f"{name} = {value!r}°: must lie strictly between {low:g}° and {high:g}°"
        )


@dataclass(frozen=True, slots=True)
class DamperLaw:
    """Friction-damper force–velocity law F(v) = sign(v)·(C2 + C1·|v| + C0·v²), in N.

    The paper fitted F = C0·V² + C1·V + C2 on V ≥ 0; friction opposes motion, so the law is
    extended as an odd function. ``fit_limit_m_s`` is the largest piston speed the fit is trusted
    at; by default the speed where the polynomial stops rising (C1 / 2|C0|, about 1.42 m/s), since
    beyond it the fitted force falls with speed, which no friction damper does.
    """

    c0: float = -14.305
    c1: float = 40.734
    c2: float = 59.243
    fit_limit_m_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("c0", "c1", "c2"):
            _require_finite(f"damper_law.{name}", getattr(self, name))
        if self.c2 < 0 or self.c1 < 0:
            raise ParameterError(
                f"damper_law: c1 = {self.c1!r} and c2 = {self.c2!r} must be >= 0 "
                "(a damper dissipates energy)"
            )
        if self.fit_limit_m_s is not None:
            _require_positive("damper_law.fit_limit_m_s", self.fit_limit_m_s)
        if self.force_at(self.valid_speed_m_s) < 0:
            raise ParameterError(
                f"damper_law: the force turns negative below the fit limit "
                f"{self.valid_speed_m_s:g} m/s; lower fit_limit_m_s"
            )
        self._check_reachable_forces()

    def _check_reachable_forces(self) -> None:
        """Over the piston speeds the rig reaches the law's force must be a number a damper can
        give: finite (no coefficient so large that C1·v or C0·v² overflows) and at most
        ``MAX_DAMPER_FORCE_N``. The polynomial's extreme on the range is at its ends or at its
        vertex, so those are the speeds checked."""
        reach = REACHABLE_PISTON_SPEED_M_S
        speeds = [0.0, reach]
        if self.c0 != 0.0 and 0.0 < -self.c1 / (2.0 * self.c0) < reach:
            speeds.append(-self.c1 / (2.0 * self.c0))
        for speed in sorted(speeds):
            force = self.c2 + self.c1 * speed + self.c0 * speed * speed
            if not (math.isfinite(force) and abs(force) <= MAX_DAMPER_FORCE_N):
                raise ParameterError(
                    f"damper_law: c0 = {self.c0!r}, c1 = {self.c1!r}, c2 = {self.c2!r} give "
                    f"{force:g} N at a piston speed of {speed:.3g} m/s; within the "
                    f"{reach:.3g} m/s the rig reaches a damper's force must be finite and at "
                    f"most {MAX_DAMPER_FORCE_N:g} N"
                )

    @property
    def valid_speed_m_s(self) -> float:
        """Piston speed up to which the law is used without a warning flag."""
        if self.fit_limit_m_s is not None:
            return self.fit_limit_m_s
        if self.c0 < 0:
            return self.c1 / (2.0 * -self.c0)
        return math.inf

    def force_at(self, speed_m_s: float) -> float:
        """Force magnitude at a piston speed ≥ 0 (finite limit means the law's own value)."""
        if not math.isfinite(speed_m_s):
            return math.inf
        return self.c2 + self.c1 * speed_m_s + self.c0 * speed_m_s * speed_m_s

    def scaled(self, factor: float) -> DamperLaw:
        """The same law with every force multiplied by ``factor`` (a stronger or weaker damper)."""
        _require_positive("damper law scale factor", factor)
        return replace(self, c0=self.c0 * factor, c1=self.c1 * factor, c2=self.c2 * factor)

    @classmethod
    def linear(cls, coefficient_n_s_m: float) -> DamperLaw:
        """A viscous damper F = c·v, as the paper's linear comparison model."""
        _require_positive("linear damping coefficient", coefficient_n_s_m)
        return cls(c0=0.0, c1=coefficient_n_s_m, c2=0.0)


@dataclass(frozen=True, slots=True)
class Damper:
    """One friction damper below the tub: its side, its inclination from vertical, and a factor
    on the rig's damper law for this damper alone (``law_scale``: a worn damper is weaker than
    its neighbours; 1 for the rig's law as it is)."""

    side: Side
    angle_deg: float = 33.0
    law_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.side not in ("R", "L"):
            raise ParameterError(f"damper side = {self.side!r}: must be 'R' or 'L'")
        _require_angle("damper angle_deg (θD)", self.angle_deg, 0.0, 90.0)
        _require_positive("damper law_scale", self.law_scale)

    @property
    def axis(self) -> tuple[float, float]:
        """Unit vector of the damper's axis (x right, y up)."""
        angle = math.radians(self.angle_deg)
        sign = 1.0 if self.side == "R" else -1.0
        return (sign * math.sin(angle), math.cos(angle))


def parse_configuration(text: str) -> tuple[int, int]:
    """'1R2L' → (1, 2): the number of dampers on the right and on the left."""
    match = _CONFIGURATION_PATTERN.match(text) if isinstance(text, str) else None
    if match is None:
        raise ParameterError(
            f"damper configuration {text!r}: must be <nR>R<nL>L with whole numbers, e.g. 1R2L, 2R2L"
        )
    n_right, n_left = int(match.group(1)), int(match.group(2))
    if n_right + n_left == 0:
        raise ParameterError(f"damper configuration {text!r}: needs at least one damper")
    if max(n_right, n_left) > MAX_DAMPERS_PER_SIDE:
        raise ParameterError(
            f"damper configuration {text!r}: at most {MAX_DAMPERS_PER_SIDE} dampers per side"
        )
    return n_right, n_left


def configuration_name(n_right: int, n_left: int) -> str:
    """(1, 2) → '1R2L': a configuration as the rig's files and tables spell it."""
    return f"{n_right}R{n_left}L"


def canonical_configuration(text: str) -> str:
    """'1r2l' → '1R2L': ``text`` checked (``parse_configuration``'s errors) and spelt the one
    way, so that configurations written differently compare equal."""
    return configuration_name(*parse_configuration(text))


def dampers_for(configuration: str, angle_deg: float = 33.0) -> tuple[Damper, ...]:
    """The dampers of a configuration such as '1R2L', all at one inclination, right ones first."""
    n_right, n_left = parse_configuration(configuration)
    return tuple([Damper("R", angle_deg)] * n_right + [Damper("L", angle_deg)] * n_left)


@dataclass(frozen=True, slots=True)
class RigParameters:
    """The 2-DOF tub model's parameters. Defaults: the paper's LG WD 8990TDS rig, 1R2L at 33°.

    ``unbalance_radius_m`` is not given by the paper; 0.25 m is the radius of an 8 kg LG drum
    (about 500 mm across), and it is a parameter to calibrate.

    ``friction_law`` is how the Coulomb part of the damper law is treated at v = 0: ``"exact"``
    (the default) makes it set-valued, so a damper group sticks while its holding force is within
    n·C2 (sim/kernel_stick.py); ``"regularised"`` replaces sign(v) by v/√(v² + ε²) with
    ε = ``stick_velocity_m_s``, kept to compare (docs/model.md: it converges only at first order
    in ε). ``stick_velocity_m_s`` is used by the regularised law only.
    """

    tub_mass_kg: float = 32.5
    unbalance_mass_kg: float = 0.62
    unbalance_radius_m: float = 0.25
    spring_stiffness_n_m: float = 5500.0
    spring_angle_deg: float = 10.0
    damper_law: DamperLaw = field(default_factory=DamperLaw)
    dampers: tuple[Damper, ...] = field(default_factory=lambda: dampers_for("1R2L", 33.0))
    stick_velocity_m_s: float = 1e-3
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2
    friction_law: FrictionLaw = "exact"

    def __post_init__(self) -> None:
        _require_positive("tub_mass_kg", self.tub_mass_kg)
        _require_finite("unbalance_mass_kg", self.unbalance_mass_kg)
        if self.unbalance_mass_kg < 0:
            raise ParameterError(f"unbalance_mass_kg = {self.unbalance_mass_kg!r}: must be >= 0")
        if self.unbalance_mass_kg >= self.tub_mass_kg:
            raise ParameterError(
                f"unbalance_mass_kg = {self.unbalance_mass_kg!r}: must be less than the tub's mass "
                f"tub_mass_kg = {self.tub_mass_kg!r} (it is part of it)"
            )
        _require_positive("unbalance_radius_m", self.unbalance_radius_m)
        if self.unbalance_radius_m > 1.0:
            raise ParameterError(
                f"unbalance_radius_m = {self.unbalance_radius_m!r}: must be <= 1 m (a drum radius)"
            )
        _require_positive("spring_stiffness_n_m", self.spring_stiffness_n_m)
        _require_angle("spring_angle_deg (θs)", self.spring_angle_deg, -90.0, 90.0)
        _require_positive("stick_velocity_m_s", self.stick_velocity_m_s)
        _require_positive("gravity_m_s2", self.gravity_m_s2)
        if self.friction_law not in FRICTION_LAWS:
            raise ParameterError(
                f"friction_law = {self.friction_law!r}: must be one of {', '.join(FRICTION_LAWS)}"
            )
        if not isinstance(self.damper_law, DamperLaw):
            raise ParameterError(f"damper_law = {self.damper_law!r}: must be a DamperLaw")
        if not isinstance(self.dampers, tuple) or not all(
            isinstance(d, Damper) for d in self.dampers
        ):
            raise ParameterError("dampers: must be a tuple of Damper")

    @classmethod
    def paper_rig(cls, configuration: str = "1R2L", theta_d_deg: float = 33.0) -> RigParameters:
        return cls(dampers=dampers_for(configuration, theta_d_deg))

    def with_configuration(
        self, configuration: str, theta_d_deg: float | None = None
    ) -> RigParameters:
        """The same rig with other dampers, e.g. ``with_configuration('2R2L', 30)``."""
        angle = theta_d_deg if theta_d_deg is not None else self.theta_d_deg
        return replace(self, dampers=dampers_for(configuration, angle))

    @property
    def configuration(self) -> str:
        n_right = sum(1 for d in self.dampers if d.side == "R")
        return configuration_name(n_right, len(self.dampers) - n_right)

    @property
    def theta_d_deg(self) -> float:
        """The dampers' inclination (the first damper's, when they differ)."""
        return self.dampers[0].angle_deg if self.dampers else 33.0

    @property
    def spring_axes(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Unit vectors from the tub to each spring's anchor above it: (right, left)."""
        angle = math.radians(self.spring_angle_deg)
        return ((math.sin(angle), math.cos(angle)), (-math.sin(angle), math.cos(angle)))

    @property
    def spring_preload_n(self) -> float:
        """Static tension in each spring: the pair carries the tub's weight."""
        return (
            self.tub_mass_kg
            * self.gravity_m_s2
            / (2.0 * math.cos(math.radians(self.spring_angle_deg)))
        )

    def as_dict(self) -> dict[str, object]:
        """Plain values for reports and JSON."""
        out: dict[str, object] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, DamperLaw):
                out[f.name] = {g.name: getattr(value, g.name) for g in fields(value)}
            elif f.name == "dampers":
                out[f.name] = [
                    {"side": d.side, "angle_deg": d.angle_deg}
                    | ({"law_scale": d.law_scale} if d.law_scale != 1.0 else {})
                    for d in value
                ]
            else:
                out[f.name] = value
        out["configuration"] = self.configuration
        return out
