"""The model parameters a fit may adjust, and how a value of each is put into the model.

Each parameter is fitted as a factor on its nominal value (all start at 1, so the solver's steps
and tolerances mean the same for a radius in metres and a stiffness in N/m); the factor's bounds
keep the model physical (a radius up to 1 m, an inclination strictly between 0° and 90°, a tub
heavier than its unbalance).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from sim import ParameterError, RigParameters


class FitParameterError(ValueError):
    """An unknown, repeated or empty parameter list; the message lists the allowed names."""


@dataclass(frozen=True, slots=True)
class FitParameter:
    """One adjustable parameter: its name, unit, how to read it from and put it into the model,
    and the widest factor range on its nominal value a fit may reach."""

    name: str
    unit: str
    describe: str
    read: Callable[[RigParameters], float]
    write: Callable[[RigParameters, float], RigParameters]
    absolute_bounds: Callable[[RigParameters], tuple[float, float]]

    def factor_bounds(self, nominal: RigParameters) -> tuple[float, float]:
        """Bounds on value / nominal value: at most a factor 5 either way, and physical."""
        value = self.read(nominal)
        low, high = self.absolute_bounds(nominal)
        return max(0.2, low / value), min(5.0, high / value)


def _law_scale(params: RigParameters) -> float:
    # The factor is relative to the nominal law: the nominal model's value is 1 by definition.
    return 1.0


def _with_law_scale(nominal: RigParameters, factor: float) -> RigParameters:
    return dataclasses.replace(nominal, damper_law=nominal.damper_law.scaled(factor))


def _with_theta(nominal: RigParameters, value: float) -> RigParameters:
    return nominal.with_configuration(nominal.configuration, value)


def _field_writer(name: str) -> Callable[[RigParameters, float], RigParameters]:
    def write(nominal: RigParameters, value: float) -> RigParameters:
        return dataclasses.replace(nominal, **{name: value})  # type: ignore[arg-type]

    return write


PARAMETERS: tuple[FitParameter, ...] = (
    FitParameter(
        "unbalance_radius_m",
        "m",
        "radius r at which the unbalanced mass turns",
        lambda p: p.unbalance_radius_m,
        _field_writer("unbalance_radius_m"),
        lambda p: (1e-4, 1.0),
    ),
    FitParameter(
        "damper_law_scale",
        "",
        "one factor on the damper law's C0, C1 and C2",
        _law_scale,
        _with_law_scale,
        lambda p: (0.05, 20.0),
    ),
    FitParameter(
        "spring_stiffness_n_m",
        "N/m",
        "stiffness k of each spring",
        lambda p: p.spring_stiffness_n_m,
        _field_writer("spring_stiffness_n_m"),
        lambda p: (1.0, 1e7),
    ),
    FitParameter(
        "tub_mass_kg",
        "kg",
        "tub + drum mass M",
        lambda p: p.tub_mass_kg,
        _field_writer("tub_mass_kg"),
        lambda p: (p.unbalance_mass_kg * 1.5, 1e4),
    ),
    FitParameter(
        "theta_d_deg",
        "°",
        "damper inclination θD from vertical",
        lambda p: p.theta_d_deg,
        _with_theta,
        lambda p: (1.0, 89.0),
    ),
)
PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
DEFAULT_PARAMETERS: tuple[str, ...] = ("unbalance_radius_m", "damper_law_scale")
_BY_NAME = {p.name: p for p in PARAMETERS}


def parameter(name: str) -> FitParameter:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise FitParameterError(
            f"parameter {name!r}: not a fit parameter (allowed: {', '.join(PARAMETER_NAMES)})"
        ) from None


def parse_parameter_list(text: str) -> tuple[str, ...]:
    """'unbalance_radius_m,damper_law_scale' → the names, checked (known, each once)."""
    names = tuple(n.strip() for n in text.split(","))
    if not text.strip() or any(not n for n in names):
        raise FitParameterError(
            f"--params {text!r}: a comma-separated list of names from {', '.join(PARAMETER_NAMES)}"
        )
    for name in names:
        parameter(name)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise FitParameterError(f"--params {text!r}: {repeated[0]!r} is given twice")
    return names


def apply_values(
    nominal: RigParameters, names: Sequence[str], values: Sequence[float]
) -> RigParameters:
    """The nominal model with the named parameters set to ``values`` (in their own units; the
    damper law's scale as a factor on the nominal law). Raises ParameterError."""
    params = nominal
    law_scale = 1.0
    for name, value in zip(names, values, strict=True):
        if name == "damper_law_scale":
            law_scale = float(value)
            continue
        params = parameter(name).write(params, float(value))
    if law_scale != 1.0:
        params = _with_law_scale(params, law_scale)
    return params


def nominal_values(nominal: RigParameters, names: Sequence[str]) -> tuple[float, ...]:
    return tuple(parameter(n).read(nominal) for n in names)


__all__ = [
    "DEFAULT_PARAMETERS",
    "PARAMETERS",
    "PARAMETER_NAMES",
    "FitParameter",
    "FitParameterError",
    "ParameterError",
    "apply_values",
    "nominal_values",
    "parameter",
    "parse_parameter_list",
]
