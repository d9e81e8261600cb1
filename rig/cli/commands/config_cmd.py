"""`hwm config check FILE` and `hwm config show [FILE]`."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rig.cli.support import print_json
from rig.config import (
    ConfigError,
    RigConfig,
    as_dict,
    default_config_path,
    load_config,
    to_toml,
)
from rig.config.input_ranges import range_findings
from rig.user_input import CommandError


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("config", help="check or show a rig file")
    sub = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    check = sub.add_parser("check", help="validate a rig file (exit 2 with the first problem)")
    check.add_argument("file", metavar="FILE")
    check.set_defaults(handler=run_check)
    show = sub.add_parser("show", help="print the resolved configuration (a valid rig file itself)")
    show.add_argument("file", metavar="FILE", nargs="?", default=None)
    show.add_argument("--json", action="store_true", help="as JSON instead of TOML")
    show.set_defaults(handler=run_show)


def run_check(args: argparse.Namespace) -> int:
    try:
        config = load_config(args.file)
    except ConfigError as error:
        raise CommandError(str(error)) from None
    model = config.model
    print(
        f"{args.file}: OK — {_inputs(config)} at {config.sample_rate_hz:g} S/s, "
        f"model {model.configuration} at θD = {model.theta_d_deg:g}°, profile "
        f"{config.profile.name!r} ({config.profile.duration_s:g} s, up to "
        f"{config.profile.max_rpm:g} rpm), {_count(len(config.alarms), 'alarm')}"
    )
    warnings, notes = range_findings(config)
    for warning in warnings:
        print(f"warning: {warning}")
    for note in notes:
        print(f"note: {note}")
    enable = config.drive_enable
    if enable is not None and config.heartbeat is None:
        if enable.run_without_heartbeat:
            print(
                "warning: the drive runs without a heartbeat relay (drive_enable."
                "run_without_heartbeat = true): if the program dies a real card keeps the drive "
                "enabled at its last setpoint"
            )
        else:
            print(
                "warning: drive_enable without a [heartbeat]: only --device sim will run; a real "
                "card is refused (it keeps its outputs when the program dies; docs/hardware.md)"
            )
    missing = config.uninstrumented_dampers
    if missing:
        sides = [model.dampers[i].side for i in missing]
        which = ", ".join(f"{i} ({side})" for i, side in zip(missing, sides, strict=True))
        print(
            f"note: the model's {model.configuration} dampers {which} have no damper cell: "
            "they are not instrumented, and the measured E_d covers only the dampers that are"
        )
    return 0


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _inputs(config: RigConfig) -> str:
    """The analog inputs, and the speed input when there is one (a monitor is an input too)."""
    text = _count(len(config.channels), "analog input")
    speed = config.speed_input
    if speed is not None:
        if speed.kind == "monitor":
            text += f" + speed monitor on {speed.physical_channel}"
        else:
            text += f" + tach on {speed.counter}"
    return text


def run_show(args: argparse.Namespace) -> int:
    try:
        config = load_config(args.file)
    except ConfigError as error:
        raise CommandError(str(error)) from None
    if args.json:
        print_json(as_dict(config))
    else:
        source = args.file or default_config_path()
        text = to_toml(as_dict(config), comments_from=config.text)
        sys.stdout.write(f"# resolved from {source}\n" + text)
    return 0
