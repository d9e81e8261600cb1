"""`hwm replay`: the live run's comparison again, from a recording (HDF5 or TDMS)."""

from __future__ import annotations

import argparse
import sys
import textwrap
from typing import Any

from rig.analysis.summary import TABLE_HELP
from rig.cli.commands.run_support import result_json, result_text, watch
from rig.cli.support import add_channel_map_argument, channel_map_dict, print_json
from rig.config import ConfigError
from rig.replay.opening import CALIBRATION_CHOICES, ReplayError, open_replay
from rig.session import RECORDING_UNREADABLE
from rig.user_input import CommandError, number_type


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "replay",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Play a recording back through the same comparison as a live run: an HDF5 recording "
            "(with its own rig file and calibration) or a TDMS file (with --config and --map) "
            "goes through the speed estimate, the model, the comparison and the alarms. On a "
            "simulated run's recording the figures are the live run's.",
            79,
        ),
        epilog=TABLE_HELP,
    )
    p.add_argument("file", metavar="FILE")
    p.add_argument("--config", metavar="FILE", help="rig file for a TDMS file or to override")
    add_channel_map_argument(p)
    p.add_argument(
        "--calibration",
        choices=CALIBRATION_CHOICES,
        default=None,
        help="'recording' (the default for an HDF5 recording, also with --config): the "
        "calibration stored with the run; 'config': the rig file's datasheet values",
    )
    p.add_argument(
        "--salvage",
        action="store_true",
        help="replay a truncated or damaged recording anyway, at the samples that are intact",
    )
    p.add_argument(
        "--rate",
        type=number_type(above=0.0),
        metavar="HZ",
        help="for a TDMS file without wf_increment: its sample rate, S/s",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    mapping = channel_map_dict(args.map)
    try:
        plan = open_replay(
            args.file,
            config_path=args.config,
            channel_map=mapping,
            calibration=args.calibration,
            salvage=args.salvage,
            sample_rate_hz=args.rate,
        )
    except (ReplayError, ConfigError) as error:
        raise CommandError(str(error)) from None
    try:
        session = plan.session
        session.start()
        watch(session, label="replay", quiet=True)
        result = session.result
        assert result is not None
    finally:
        plan.recording.close()
    if args.json:
        print_json(
            result_json(
                result,
                {
                    "file": args.file,
                    "config_from_recording": plan.config_from_recording,
                    "calibration_from_recording": plan.calibration_from_recording,
                    "notices": list(plan.notices),
                },
            )
        )
    else:
        for notice in plan.notices:
            print(f"note: {notice}")
        print(result_text(result, f"hwm replay: {args.file}"))
    if result.error:
        if result.error.startswith(RECORDING_UNREADABLE):
            # The file's fault (a damaged chunk met as it was played), said as any bad file is.
            detail = result.error.removeprefix(RECORDING_UNREADABLE).lstrip(": ")
            sys.stderr.write(f"hwm replay: error: {' '.join(detail.split())}\n")
            return 2
        sys.stderr.write(f"hwm replay: FAILED: {' '.join(result.error.split())}\n")
    return 0 if result.ok else 1
