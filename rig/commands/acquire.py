"""`hwm acquire`: a run of the rig, recorded, with the live model beside it."""

from __future__ import annotations

import argparse
import math
import sys
from datetime import datetime
from pathlib import Path
from typing import Any

from daq import ManualClock
from recordings import RecordingMetadata
from rig import __version__
from rig.cli_support import CommandError, print_json
from rig.commands.run_support import (
    add_calibration_dir_argument,
    add_config_argument,
    calibration_in_force,
    config_from_args,
    open_device,
    result_json,
    result_text,
    watch,
)
from rig.config import ConfigError, as_dict, to_toml
from rig.profiles import ProfileError, drive_follows, for_run_length, load_profile_file
from rig.session import RecordingPlan, Session


def _number(text: str, *, strict: bool) -> float:
    """A finite number > 0 (``strict``) or >= 0, for argparse."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and (value > 0 if strict else value >= 0)):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a number {'>' if strict else '>='} 0")
    return value


def _positive(text: str) -> float:
    return _number(text, strict=True)


def _non_negative(text: str) -> float:
    return _number(text, strict=False)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "acquire",
        help="run the rig (or the simulated card), record every sample, compare with the model",
        description="Acquire S × R samples per channel from the card, drive the motor through a "
        "spin profile, record everything to HDF5 with the live model's traces, and print a "
        "Table-2-like comparison of measured and model amplitudes at the end.",
    )
    p.add_argument(
        "--device",
        default="sim",
        help="'sim' for the simulated USB-6251 (the default), or an NI device name such as Dev1",
    )
    add_config_argument(p)
    speed = p.add_mutually_exclusive_group()
    speed.add_argument(
        "--rpm",
        type=_non_negative,
        help="ramp to N rpm, hold, ramp down (a short run: ramp, then hold to the end; 0: at rest)",
    )
    speed.add_argument("--profile", metavar="FILE", help="spin profile: CSV time_s,rpm or TOML")
    p.add_argument(
        "--seconds", type=_positive, help="run length (default: the profile's length; 20 s)"
    )
    p.add_argument("--rate", type=_positive, help="samples per second per channel")
    p.add_argument("--out", metavar="FILE", help="recording (default: hwm-run-<time>.h5 here)")
    p.add_argument(
        "--record",
        choices=("all", "events"),
        help="record everything, or only windows around events (default: the rig file's)",
    )
    p.add_argument("--seed", type=int, help="simulated card: noise seed (default: rig file's)")
    p.add_argument(
        "--fast",
        action="store_true",
        help="simulated card: run as fast as possible instead of in real time",
    )
    add_calibration_dir_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    if args.rate is not None:
        config = config.with_rate(args.rate)
    try:
        config.acquisition(args.device)  # the rate against the card's limits, before anything
    except ConfigError as error:
        raise CommandError(str(error)) from None
    try:
        if args.profile is not None:
            profile = load_profile_file(Path(args.profile))
        elif args.rpm is not None:
            profile = for_run_length(args.rpm, args.seconds or 20.0)
        else:
            profile = config.profile
    except ProfileError as error:
        raise CommandError(str(error)) from None
    setpoint = config.speed_setpoint
    if setpoint is not None and profile.max_rpm * setpoint.volts_per_rpm > setpoint.max_volts:
        raise CommandError(
            f"profile {profile.name!r}: {profile.max_rpm:g} rpm needs "
            f"{profile.max_rpm * setpoint.volts_per_rpm:g} V, over the setpoint's "
            f"{setpoint.max_volts:g} V"
        )
    seconds = args.seconds if args.seconds is not None else profile.duration_s
    samples = round(seconds * config.sample_rate_hz)
    if samples < 1:
        raise CommandError(f"--seconds {seconds:g} at {config.sample_rate_hz:g} S/s is no sample")
    out = Path(args.out) if args.out else Path(f"hwm-run-{datetime.now():%Y%m%d-%H%M%S}.h5")
    if out.exists():
        raise CommandError(f"{out} already exists; a recording is never overwritten")
    if not out.parent.exists():
        raise CommandError(f"{out.parent}: no such directory for the recording")
    calibration = calibration_in_force(config, args)
    simulated = args.device == "sim"
    realtime = not (simulated and args.fast)
    source, outputs = open_device(
        config,
        args.device,
        samples,
        realtime=realtime,
        clock=None if realtime else ManualClock(),
        seed=args.seed,
    )
    mode = args.record or config.session.recording_mode
    metadata = RecordingMetadata(
        source=source.description,
        simulated=source.simulated,
        config_text=to_toml(as_dict(config)),
        software_version=__version__,
        test_properties={
            "profile": profile.name,
            "configuration": config.model.configuration,
            "theta_d_deg": config.model.theta_d_deg,
            "seconds": seconds,
        },
    )
    session = Session(
        config,
        source,
        outputs,
        calibration=calibration,
        profile=profile,
        recording=RecordingPlan(out, metadata, mode),
        samples_expected=samples,
    )
    note = drive_follows(profile, config.drive.accel_rpm_per_s, config.drive.brake_rpm_per_s)
    if note and not args.json:
        sys.stderr.write(f"hwm acquire: note: {note}\n")
    session.start()
    watch(session, label="acquire", quiet=args.json)
    result = session.result
    assert result is not None
    if args.json:
        print_json(
            result_json(
                result,
                {
                    "device": args.device,
                    "sample_rate_hz": config.sample_rate_hz,
                    "seconds": seconds,
                    "profile": profile.as_dict(),
                    "drive_note": note or None,
                },
            )
        )
    else:
        header = (
            f"hwm acquire: {source.description}, {config.sample_rate_hz:g} S/s × "
            f"{len(config.channels)} channels, {seconds:g} s, profile: {profile.name}"
        )
        print(result_text(result, header + (f"\n({note})" if note else "")))
    return 0 if result.ok else 1
