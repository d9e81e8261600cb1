"""`hwm calibrate`: tare, two-point and datasheet calibrations, headless; the history on disk."""

from __future__ import annotations

import argparse
from typing import Any

from daq import ManualClock
from rig.calibration.history import (
    Calibration,
    CalibrationError,
    ChannelCalibration,
    applies_to,
    read_at_rest,
    rest_loads,
    tare,
    two_point,
)
from rig.cli.commands.run_support import (
    add_calibration_dir_argument,
    add_config_argument,
    config_from_args,
    history_for,
)
from rig.cli.support import name_value, print_json
from rig.config import MAX_TARE_SECONDS, RigConfig
from rig.session.device import open_device
from rig.user_input import CommandError, number, number_type


def _point(text: str) -> tuple[float, float]:
    load, sep, volts = text.partition(":")
    if not sep or not load.strip() or not volts.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected LOAD:VOLTS, e.g. 0:0.012")
    return number(load), number(volts)


def _rest_load(text: str) -> tuple[str, float]:
    name, load = name_value(text, "LOAD", "spring_right=162")
    return name, number(load)


_seconds = number_type(
    above=0.0,
    maximum=MAX_TARE_SECONDS,
    unit="s",
    why="a tare or measurement averages the rig at rest; a few seconds are enough",
)


def _common(p: argparse.ArgumentParser) -> None:
    add_config_argument(p)
    add_calibration_dir_argument(p)


def _device_argument(p: argparse.ArgumentParser, default: str | None, help_text: str) -> None:
    p.add_argument("--device", default=default, help=help_text)


def _device_args(p: argparse.ArgumentParser) -> None:
    _device_argument(
        p,
        "sim",
        "'sim' (the default) or an NI device name such as Dev1; the calibration is recorded "
        "for this card only",
    )
    p.add_argument(
        "--seconds",
        type=_seconds,
        default=None,
        help=f"averaging window (default: rig file's; at most {MAX_TARE_SECONDS:g} s)",
    )
    p.add_argument("--fast", action="store_true", help="simulated card: do not wait in real time")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "calibrate", help="calibrate the sensors (tare, two-point, datasheet)"
    )
    sub = p.add_subparsers(dest="calibrate_command", metavar="ACTION", required=True)

    show = sub.add_parser("show", help="the calibration in force")
    _common(show)
    _device_argument(
        show,
        None,
        "the calibration in force on this card, 'sim' or e.g. Dev1 (default: the latest entry "
        "of any card)",
    )
    show.add_argument("--json", action="store_true")
    show.set_defaults(handler=run_show)

    history = sub.add_parser("history", help="every calibration recorded, oldest first")
    _common(history)
    history.add_argument("--channel", help="only this channel")
    _device_argument(
        history, None, "only the entries that count for this card (its own and card-less ones)"
    )
    history.add_argument("--json", action="store_true")
    history.set_defaults(handler=run_history)

    t = sub.add_parser(
        "tare",
        help="set the load cells' zeros at rest (drive disabled), averaged",
        description="Read the channels with the drum at rest and set each one's zero so that it "
        "reads what it really carries at rest: a damper cell 0, a spring cell the model's static "
        "load (its share of the tub's weight, about 162 N on the paper's rig), an LVDT 0. The "
        "scale is kept.",
    )
    _common(t)
    _device_args(t)
    t.add_argument(
        "--channels", help="comma-separated channels (default: every spring and damper cell)"
    )
    t.add_argument(
        "--rest-load",
        type=_rest_load,
        action="append",
        default=[],
        metavar="NAME=LOAD",
        help="what a channel really carries at rest, in its units (default: a spring cell the "
        "model's static load, every other channel 0); repeat per channel",
    )
    t.set_defaults(handler=run_tare)

    m = sub.add_parser("measure", help="the mean volts of channels at rest (for two-point)")
    _common(m)
    _device_args(m)
    m.add_argument("--channels", required=True, help="comma-separated channels")
    m.add_argument("--json", action="store_true")
    m.set_defaults(handler=run_measure)

    tp = sub.add_parser("two-point", help="scale and zero from two known loads")
    _common(tp)
    _device_argument(
        tp,
        "sim",
        "the card the volts were read on (as `measure --device`): 'sim' (the default) or e.g. "
        "Dev1; the calibration is recorded for this card only",
    )
    tp.add_argument("--channel", required=True)
    tp.add_argument(
        "--point",
        type=_point,
        action="append",
        required=True,
        metavar="LOAD:VOLTS",
        help="a known load (channel units) and the volts read under it; give it twice",
    )
    tp.set_defaults(handler=run_two_point)

    d = sub.add_parser("datasheet", help="go back to the rig file's datasheet scale and zero")
    _common(d)
    d.add_argument("--channel", required=True, help="a channel, or 'all'")
    _device_argument(d, None, "only for this card, 'sim' or e.g. Dev1 (default: every card)")
    d.set_defaults(handler=run_datasheet)


def _print_entries(entries: list[ChannelCalibration], as_json: bool) -> None:
    if as_json:
        print_json([e.as_record() for e in entries])
        return
    for e in entries:
        when = f" {e.date}" if e.date else ""
        note = f"  ({e.note})" if e.note else ""
        card = _card(e)
        print(
            f"{e.channel:14} {e.method:10} {card:12} scale {e.scale:.6g} {e.units}/V  zero "
            f"{e.offset_v:+.6g} V{when}{note}"
        )


def _card(entry: ChannelCalibration) -> str:
    return f"on {entry.device}" if entry.device else "any card"


def _in_force(config: RigConfig, args: argparse.Namespace, device: str | None) -> Calibration:
    """The calibration in force on ``device`` (None: the latest entry of any card)."""
    try:
        return history_for(config, args).in_force(config, device)
    except CalibrationError as error:
        raise CommandError(str(error)) from None


def run_show(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    _print_entries(list(_in_force(config, args, args.device).channels), args.json)
    return 0


def run_history(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    try:
        entries = history_for(config, args).entries()
    except CalibrationError as error:
        raise CommandError(str(error)) from None
    if args.channel:
        entries = [e for e in entries if e.channel == args.channel]
    if args.device is not None:
        entries = [e for e in entries if applies_to(e, args.device)]
    if not entries and not args.json:
        print(f"no calibrations recorded in {history_for(config, args).path}")
        return 0
    _print_entries(entries, args.json)
    return 0


def _channels(config: RigConfig, text: str | None, default_cells: bool) -> list[str]:
    if text is None and default_cells:
        return [c.name for c in config.channels if c.sensor in ("spring_cell", "damper_cell")]
    names = [n.strip() for n in (text or "").split(",") if n.strip()]
    for name in names:
        if name not in config.channel_names:
            raise CommandError(
                f"--channels: no channel {name!r} (channels: {', '.join(config.channel_names)})"
            )
    if not names:
        raise CommandError("--channels: name at least one channel")
    return names


def _read(config: RigConfig, args: argparse.Namespace, channels: list[str]) -> dict[str, Any]:
    seconds = args.seconds if args.seconds is not None else config.tare_seconds
    samples = max(1, round(seconds * config.sample_rate_hz))
    realtime = not (args.device == "sim" and args.fast)
    source, outputs = open_device(
        config, args.device, samples, realtime=realtime, clock=None if realtime else ManualClock()
    )
    outputs.safe_state()  # the drum must be at rest: enable off, setpoint 0
    try:
        return dict(read_at_rest(source, channels, samples))
    except CalibrationError as error:
        raise CommandError(str(error)) from None
    except Exception as error:
        raise CommandError(f"reading {args.device} failed: {error}") from None
    finally:
        outputs.safe_state()


def run_tare(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    channels = _channels(config, args.channels, default_cells=True)
    given = dict(args.rest_load)
    unknown = [n for n in given if n not in channels]
    if unknown:
        raise CommandError(
            f"--rest-load {unknown[0]}: not one of the tared channels ({', '.join(channels)})"
        )
    loads = {**rest_loads(config, channels), **given}
    calibration = _in_force(config, args, args.device)
    volts = _read(config, args, channels)
    try:
        entries = tare(calibration, volts, rest_loads=loads, device=args.device)
        history_for(config, args).append(entries)
    except CalibrationError as error:
        raise CommandError(str(error)) from None
    count = f"{len(entries)} channel" + ("" if len(entries) == 1 else "s")
    print(f"tared {count} on {args.device}; history: {history_for(config, args).path}")
    for name in channels:
        print(f"  {name:14} reads {_rest_text(config, name, loads[name], name in given)}")
    _print_entries(entries, False)
    return 0


def _rest_text(config: RigConfig, name: str, load: float, given: bool) -> str:
    """What the channel is set to read at rest, and where that figure comes from."""
    units = config.channel(name).units
    if given:
        return f"{load:.6g} {units} at rest (--rest-load)"
    if config.channel(name).sensor == "spring_cell":
        m = config.model
        return (
            f"{load:.1f} {units} at rest: the model's static spring load M·g / (2 cos θs) = "
            f"{m.tub_mass_kg:g} kg × {m.gravity_m_s2:g} m/s² / (2 cos {m.spring_angle_deg:g}°) "
            f"(--rest-load {name}=LOAD for another)"
        )
    return f"0 {units} at rest"


def run_measure(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    channels = _channels(config, args.channels, default_cells=False)
    volts = _read(config, args, channels)
    figures = {
        n: {"mean_v": float(v.mean()), "sd_v": float(v.std()), "samples": int(v.size)}
        for n, v in volts.items()
    }
    if args.json:
        print_json(figures)
    else:
        for name, f in figures.items():
            print(f"{name:14} {f['mean_v']:+.6f} V (sd {f['sd_v']:.2g} V, {f['samples']} samples)")
    return 0


def run_two_point(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    if args.channel not in config.channel_names:
        raise CommandError(
            f"--channel: no channel {args.channel!r} (channels: {', '.join(config.channel_names)})"
        )
    channel = config.channel(args.channel)
    for load, volts in args.point:
        if abs(volts) > channel.range_v:
            raise CommandError(
                f"--point {load:g}:{volts:g}: {volts:g} V is outside channel {channel.name!r}'s "
                f"input range ±{channel.range_v:g} V ({channel.physical_channel}): the card "
                "cannot have read it"
            )
    calibration = _in_force(config, args, args.device)
    try:
        entry = two_point(calibration, args.channel, args.point, device=args.device)
        history_for(config, args).append([entry])
    except CalibrationError as error:
        raise CommandError(str(error)) from None
    _print_entries([entry], False)
    return 0


def run_datasheet(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    from rig.calibration.history import Calibration, _now

    sheet = Calibration.datasheet(config)
    if args.channel == "all":
        names = list(config.channel_names)
    elif args.channel in config.channel_names:
        names = [args.channel]
    else:
        raise CommandError(
            f"--channel: no channel {args.channel!r} (channels: {', '.join(config.channel_names)}"
            ", or 'all')"
        )
    import dataclasses

    device = args.device or ""
    entries = [dataclasses.replace(sheet.get(n), date=_now(), device=device) for n in names]
    try:
        history_for(config, args).append(entries)
    except CalibrationError as error:
        raise CommandError(str(error)) from None
    _print_entries(entries, False)
    return 0
