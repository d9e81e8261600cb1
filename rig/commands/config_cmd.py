"""`hwm config check FILE` and `hwm config show [FILE]`."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rig.cli_support import CommandError, print_json
from rig.config import ConfigError, as_dict, default_config_path, load_config, to_toml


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
        f"{args.file}: OK — {len(config.channels)} channels at {config.sample_rate_hz:g} S/s, "
        f"model {model.configuration} at θD = {model.theta_d_deg:g}°, profile "
        f"{config.profile.name!r} ({config.profile.duration_s:g} s, up to "
        f"{config.profile.max_rpm:g} rpm), {len(config.alarms)} alarms"
    )
    return 0


def run_show(args: argparse.Namespace) -> int:
    try:
        config = load_config(args.file)
    except ConfigError as error:
        raise CommandError(str(error)) from None
    if args.json:
        print_json(as_dict(config))
    else:
        source = args.file or default_config_path()
        sys.stdout.write(f"# resolved from {source}\n" + to_toml(as_dict(config)))
    return 0
