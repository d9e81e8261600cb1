"""Model parameters from the command line; a parameter file (TOML) is read by the rig file's
``[model]`` loader (rig/config/loader.py), so both take the same keys and give the same messages."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

from rig.user_input import number_type
from sim import ParameterError, RigParameters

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
        group.add_argument(option, type=number_type(), default=None, help=text)


def parameters_from_args(
    args: argparse.Namespace, configuration: str, theta_d: float
) -> RigParameters:
    """The model the options describe: the paper's rig with the given dampers, then a parameter
    file if given (read like a rig file's ``[model]`` table: its configuration and θD, when it
    sets them, win), then the single options."""
    base = RigParameters().with_configuration(configuration, theta_d)
    if args.params is not None:
        from rig.config import ConfigError, load_model_file

        try:
            base = load_model_file(args.params, base)
        except ConfigError as error:
            raise ParameterError(str(error)) from None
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
    return replace(base, damper_law=law, **changes)  # type: ignore[arg-type]
