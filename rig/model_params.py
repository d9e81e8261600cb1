"""Model parameters from the command line and from parameter files (TOML), validated by name."""

from __future__ import annotations

import argparse
import math
import tomllib
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from sim import DamperLaw, ParameterError, RigParameters

# Command-line option → RigParameters field (or damper_law coefficient), with its unit for --help.
SCALAR_OPTIONS: tuple[tuple[str, str, str], ...] = (
    ("--mass", "tub_mass_kg", "tub + drum mass M, kg (default 32.5)"),
    ("--unbalance-mass", "unbalance_mass_kg", "unbalanced mass m, kg (default 0.62)"),
    ("--radius", "unbalance_radius_m", "radius r at which m turns, m (default 0.25)"),
    ("--spring-k", "spring_stiffness_n_m", "stiffness k of each spring, N/m (default 5500)"),
    ("--theta-s", "spring_angle_deg", "spring inclination θs from vertical, degrees (default 10)"),
    (
        "--stick-velocity",
        "stick_velocity_m_s",
        "friction regularisation scale ε, m/s (default 1e-3)",
    ),
)
LAW_OPTIONS: tuple[tuple[str, str, str], ...] = (
    ("--c0", "c0", "damper law C0, N·s²/m² (default -14.305)"),
    ("--c1", "c1", "damper law C1, N·s/m (default 40.734)"),
    ("--c2", "c2", "damper law C2 (Coulomb part), N (default 59.243)"),
)


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("model parameters (SI units; defaults: the paper's rig)")
    group.add_argument(
        "--params",
        type=Path,
        metavar="FILE",
        help="TOML file of model parameters: RigParameters field names (tub_mass_kg, "
        "unbalance_mass_kg, unbalance_radius_m, spring_stiffness_n_m, spring_angle_deg, "
        "stick_velocity_m_s), a [damper_law] table (c0, c1, c2), configuration and theta_d_deg; "
        "single options override it",
    )
    for option, _field, text in SCALAR_OPTIONS + LAW_OPTIONS:
        group.add_argument(option, type=float, default=None, help=text)


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{key} = {value!r}: must be a number")
    return float(value)


def parameters_from_file(path: Path) -> tuple[RigParameters, dict[str, Any]]:
    """Read a parameter file: RigParameters fields at the top, coefficients under [damper_law],
    and optionally ``configuration`` and ``theta_d_deg``. Returns the parameters and the extras."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"parameter file {path}: no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ParameterError(f"parameter file {path}: cannot be read ({error})") from None
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"parameter file {path}: not valid TOML ({error})") from None
    scalar_fields = {f.name for f in fields(RigParameters)} - {"dampers", "damper_law"}
    law_fields = {f.name for f in fields(DamperLaw)}
    allowed = sorted(scalar_fields | {"damper_law", "configuration", "theta_d_deg"})
    changes: dict[str, float] = {}
    extras: dict[str, Any] = {}
    law = DamperLaw()
    for key, value in data.items():
        if key in scalar_fields:
            changes[key] = _number(key, value)
        elif key == "damper_law":
            if not isinstance(value, dict):
                raise ParameterError(f"{path}: damper_law must be a table [damper_law]")
            unknown = set(value) - law_fields
            if unknown:
                raise ParameterError(
                    f"{path}: unknown damper_law key(s) {sorted(unknown)}; "
                    f"allowed: {sorted(law_fields)}"
                )
            law = DamperLaw(**{k: _number(f"damper_law.{k}", v) for k, v in value.items()})
        elif key == "configuration":
            extras[key] = str(value)
        elif key == "theta_d_deg":
            extras[key] = _number(key, value)
        else:
            raise ParameterError(f"{path}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    params = RigParameters(damper_law=law, **changes)  # type: ignore[arg-type]
    return params, extras


def parameters_from_args(
    args: argparse.Namespace, configuration: str, theta_d: float
) -> RigParameters:
    """The model the options describe: a parameter file if given, overridden by single options."""
    base = RigParameters()
    if args.params is not None:
        base, extras = parameters_from_file(args.params)
        configuration = extras.get("configuration", configuration)
        theta_d = extras.get("theta_d_deg", theta_d)
    changes: dict[str, float] = {}
    for option, field_name, _ in SCALAR_OPTIONS:
        value = getattr(args, option.lstrip("-").replace("-", "_"))
        if value is not None:
            changes[field_name] = value
    law_changes = {
        field_name: getattr(args, option.lstrip("-"))
        for option, field_name, _ in LAW_OPTIONS
        if getattr(args, option.lstrip("-")) is not None
    }
    law = replace(base.damper_law, **law_changes) if law_changes else base.damper_law
    for name, value in changes.items():
        if not math.isfinite(value):
            raise ParameterError(f"{name} = {value!r}: must be a finite number")
    params = replace(base, damper_law=law, **changes)  # type: ignore[arg-type]
    return params.with_configuration(configuration, theta_d)
