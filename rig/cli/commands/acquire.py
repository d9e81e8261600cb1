"""`hwm acquire`: a run of the rig, recorded, with the live model beside it."""

from __future__ import annotations

import argparse
import errno
import os
import shutil
import sys
import textwrap
import tomllib
from datetime import datetime
from pathlib import Path
from typing import Any

from daq import USB_6251, ManualClock
from recordings import RecordingMetadata
from recordings.disk_space import reserve_bytes
from rig import __version__
from rig.analysis.summary import TABLE_HELP
from rig.cli.commands.run_support import (
    add_calibration_dir_argument,
    add_config_argument,
    calibration_in_force,
    config_from_args,
    leave_now_if_abandoned,
    next_steps,
    result_json,
    result_text,
    watch,
)
from rig.cli.support import print_json
from rig.config import ConfigError, RigConfig, as_dict, default_config_path, to_toml
from rig.config.profiles import (
    MAX_PROFILE_RPM,
    ProfileError,
    SpinProfile,
    drive_follows,
    for_run_length,
    load_profile_file,
)
from rig.output_files import missing_folder
from rig.session import RecordingPlan, RunResult, Session
from rig.session.device import open_device
from rig.system.stop_signals import StopRequested
from rig.user_input import CommandError, number_type, short_text

MAX_SEED = 2**63 - 1  # as a rig file's simulated.seed: it is stored as a 64-bit integer


def _seed(text: str | None) -> int | None:
    """``--seed``: a simulated card's noise seed, an integer from 0 to 2**63 - 1 as in a rig file
    (a CommandError: one line). A seed is a label, not a quantity: not bounded as numbers are."""
    if text is None:
        return None
    try:
        value = int(text) if text.strip().isascii() else -1  # "١٢" is no seed a rig file holds
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_SEED:
        raise CommandError(f"--seed {short_text(text)}: must be an integer from 0 to {MAX_SEED}")
    return value


_positive = number_type(above=0.0)
_rate = number_type(
    above=0.0,
    maximum=USB_6251.ai_max_single_channel_rate_hz,
    unit="S/s",
    why=f"the {USB_6251.product_type}'s fastest sample clock",
)
_rpm = number_type(
    minimum=0.0,
    maximum=MAX_PROFILE_RPM,
    unit="rpm",
    why=f"the model runs up to {MAX_PROFILE_RPM:g} rpm",
)


# The help's description and epilog keep their lines (the table of the comparison's rows).
HELP_WIDTH = 79


def _bundled_rate() -> float:
    """The bundled rig file's sample rate, read as plain TOML (no validation: this is help)."""
    with default_config_path().open("rb") as handle:
        return float(tomllib.load(handle)["device"]["sample_rate_hz"])


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "acquire",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Run the rig and record it: drive the drum through a spin profile, record every "
            "sample of the card (or of the simulated card) to HDF5 with the model run beside "
            "it at the same speed, and print how the measurement compares with the model.",
            HELP_WIDTH,
        ),
        epilog=TABLE_HELP
        + "\n\n"
        + textwrap.fill(
            "Exit status: 0 the run completed; 1 the run failed (a fault: the rig was put in "
            "its safe state, the recording closed); 2 bad input (nothing was started); 3 the run "
            "completed but the interlock tripped (an alarm reached its critical level: the drive "
            "was stopped, the run-down recorded; INTERLOCK TRIPPED in the result, "
            '"state": "tripped" with --json); 130 stopped by Ctrl-C (the run so far is recorded '
            "and its result printed); 1 also when stopped by SIGTERM, SIGHUP, Ctrl-Break or "
            "the console closing (stopped as by Ctrl-C, the reason in the recording's events).",
            HELP_WIDTH,
        ),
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
        type=_rpm,
        help="ramp to N rpm, hold, ramp down (a short run: ramp, then hold to the end; 0: at rest)",
    )
    speed.add_argument("--profile", metavar="FILE", help="spin profile: CSV time_s,rpm or TOML")
    p.add_argument(
        "--seconds", type=_positive, help="run length (default: the profile's length; 20 s)"
    )
    p.add_argument(
        "--rate",
        type=_rate,
        metavar="S/s",
        help="samples per second per channel (default: the rig file's device.sample_rate_hz, "
        f"{_bundled_rate():g} S/s in the bundled rig file)",
    )
    p.add_argument("--out", metavar="FILE", help="recording (default: hwm-run-<time>.h5 here)")
    p.add_argument(
        "--record",
        choices=("all", "events"),
        help="record everything, or only windows around events (default: the rig file's)",
    )
    p.add_argument(
        "--seed", metavar="N", help="simulated card: noise seed, >= 0 (default: rig file's)"
    )
    p.add_argument("--operator", metavar="NAME", default="", help="who runs the test (recorded)")
    p.add_argument("--notes", metavar="TEXT", default="", help="free text (recorded)")
    p.add_argument(
        "--fast",
        action="store_true",
        help="simulated card: run as fast as possible instead of in real time",
    )
    add_calibration_dir_argument(p)
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    seed = _seed(args.seed)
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
    mode = args.record or config.session.recording_mode
    _check_out(out, args.out, mode)
    if mode == "all":
        _check_room(out, config, samples, seconds)
    calibration = calibration_in_force(config, args)
    simulated = args.device == "sim"
    realtime = not (simulated and args.fast)
    source, outputs = open_device(
        config,
        args.device,
        samples,
        realtime=realtime,
        clock=None if realtime else ManualClock(),
        seed=seed,
    )
    metadata = RecordingMetadata(
        operator=args.operator,
        notes=args.notes,
        source=source.description,
        simulated=source.simulated,
        config_text=to_toml(as_dict(config)),
        software_version=__version__,
        test_properties=_test_properties(config, profile, seconds),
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
    note = drive_follows(
        profile, config.drive.accel_rpm_per_s, config.drive.brake_rpm_per_s, seconds
    )
    header = (
        f"hwm acquire: {source.description}, {config.sample_rate_hz:g} S/s × "
        f"{len(config.channels)} channels, {seconds:g} s, profile: {profile.name}"
    )
    if not args.json:  # what is about to run, before it runs
        print(header + (f"\n({note})" if note else ""), flush=True)
    session.start()
    interrupted = False
    terminated = ""
    try:
        watch(session, label="acquire", quiet=args.json)
    except KeyboardInterrupt:  # the run was stopped cleanly; its result is still reported
        interrupted = True
    except StopRequested as stop:  # SIGTERM, SIGHUP, a console event: stopped the same way
        terminated = stop.reason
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
                    "interrupted": interrupted,
                    "terminated": terminated or None,
                },
                trip_fails=True,
            )
        )
    else:
        print(result_text(result))
        steps = next_steps(result)
        if steps:
            print("")
            print(steps)
    if result.error:  # also in a log that keeps only stderr: one line, the reason
        reason = " ".join(result.error.split())
        sys.stderr.write(f"hwm acquire: RUN FAILED: {reason} (the rig was put in its safe state)\n")
    if terminated:
        sys.stderr.write(f"hwm acquire: {terminated}; the run so far is recorded\n")
    return leave_now_if_abandoned(session, _exit_code(result, interrupted, terminated))


def _exit_code(result: RunResult, interrupted: bool, terminated: str) -> int:
    if interrupted:
        return 130
    if terminated or not result.ok:
        return 1
    return 3 if result.interlock_tripped else 0


def _test_properties(config: RigConfig, profile: SpinProfile, seconds: float) -> dict[str, Any]:
    """The recording's ``test.<property>`` attributes (docs/recording-format.md)."""
    model = config.model
    return {
        "damper_configuration": model.configuration,
        "theta_d_deg": model.theta_d_deg,
        "unbalance_mass_kg": model.unbalance_mass_kg,
        "unbalance_radius_m": model.unbalance_radius_m,
        "profile": profile.name,
        "max_rpm": profile.max_rpm,
        "seconds": seconds,
    }


def _size(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def _check_room(out: Path, config: RigConfig, samples: int, seconds: float) -> None:
    """A run whose recording cannot fit on the disk is bad input (``--seconds 1e9``): float32
    per sample for every channel and model trace, uncompressed (docs/recording-format.md), plus
    the free space the writer keeps in reserve (it stops the recording when less is left)."""
    channels = len(config.channels) + (1 if config.speed_input is not None else 0)
    models = sum(c.sensor in ("lvdt", "spring_cell", "damper_cell") for c in config.channels)
    traces = 1 + (models + 3 if config.session.record_model else 0)
    data = samples * (channels + traces) * 4.0
    reserve = float(reserve_bytes(config.sample_rate_hz, channels))
    try:
        free = float(shutil.disk_usage(out.parent).free)
    except OSError:
        return  # _check_out has made sure the folder is there; nothing more to say
    if data + reserve > free:
        raise CommandError(
            f"--seconds {seconds:g}: the recording would need about {_size(data)} plus the "
            f"{_size(reserve)} the recorder keeps free, {out.parent.resolve()} has "
            f"{_size(free)} free"
        )


def _check_out(out: Path, given: str | None, mode: str) -> None:
    """Bad input before the card starts: the recording's folder must exist and the file must
    be creatable there; an existing recording is never overwritten (nor an event window's)."""
    name = f"--out {given}" if given else str(out)
    # The folder first: a name inside a folder the user cannot enter cannot even be looked at.
    problem = missing_folder(out.parent)
    if problem is not None:
        raise CommandError(f"{name}: cannot create the recording ({problem})")
    if out.exists() or out.is_symlink():
        raise CommandError(f"{out} already exists; a recording is never overwritten")
    if mode == "events":
        windows = sorted(out.parent.glob(f"{out.stem}-[0-9][0-9][0-9]{out.suffix or '.h5'}"))
        if windows:
            raise CommandError(
                f"{windows[0]} already exists (an event window of {out.name}); a recording is "
                "never overwritten"
            )
    probe = out if mode != "events" else out.with_name(f"{out.stem}-000.probe")
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except OSError as error:
        reason = os.strerror(error.errno).lower() if error.errno else str(error)
        if error.errno == errno.EEXIST:
            reason = "the file appeared meanwhile"
        raise CommandError(f"{name}: cannot create the recording ({reason})") from None
    os.close(fd)
    probe.unlink(missing_ok=True)
