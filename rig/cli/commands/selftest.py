"""`hwm selftest`: the check a technician runs on the lab PC before a test day, and that a bug
report attaches (rig/checks/selftest.py does the checks; docs/hardware.md the loopback wiring)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rig.checks.selftest import run_selftest
from rig.cli.commands.run_support import (
    add_calibration_dir_argument,
    add_config_argument,
    calibration_in_force,
    config_from_args,
)
from rig.cli.support import print_json
from rig.user_input import number_type


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "selftest",
        help="check the card, the driver, the rig file's channels and the recorder",
        description="Check the acquisition chain before a test day: driver and nidaqmx versions, "
        "which device it is (product, serial, whether NI MAX simulates it), its own self-test, "
        "its limits against the USB-6251, the rig file's channels committed, seconds of "
        "contiguous blocks at the rig's rate, each sensor with the drum at rest (railed, flat, "
        "floating, a load cell off its static load), the recorder writing and reading back; "
        "with --loopback (wiring in docs/hardware.md) ctr1's pulses read on the tach input, the "
        "setpoint, enable and heartbeat outputs read back, and an overflow provoked on purpose. "
        "The drive is never enabled. A check that cannot run on the card says 'skipped'. Exit 0 "
        "when every check that ran passed, 1 when one failed.",
    )
    parser.add_argument(
        "--device", required=True, help="'sim' for the simulated card, or the NI device (Dev1)"
    )
    parser.add_argument(
        "--loopback", action="store_true", help="run the loopback checks (wiring in the docs)"
    )
    parser.add_argument(
        "--seconds",
        type=number_type(minimum=0.1, maximum=600.0, unit="s"),
        default=10.0,
        help="length of the acquisition check, 0.1 to 600 s (10 s)",
    )
    parser.add_argument(
        "--spare-input",
        metavar="AI",
        default=None,
        help="the analog input the setpoint output is wired to for --loopback (default: the "
        "first the rig file leaves free, ai7 on the bundled rig)",
    )
    add_calibration_dir_argument(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_config_argument(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    report = run_selftest(
        config,
        args.device,
        loopback=args.loopback,
        seconds=args.seconds,
        spare_input=args.spare_input,
        # The load cells' static loads are read in the calibration in force on this card.
        calibration=calibration_in_force(config, args),
    )
    if args.json:
        print_json(report.as_dict())
    else:
        for check in report.checks:
            print(check.line())
        failed = sum(1 for check in report.checks if check.status == "fail")
        verdict = "every check that ran passed" if report.ok else f"{failed} check(s) FAILED"
        if report.skipped:
            verdict += f"; {len(report.skipped)} skipped (not passed: they could not run here)"
        print(f"selftest on {report.device}: {verdict}", file=sys.stderr)
    return 0 if report.ok else 1
