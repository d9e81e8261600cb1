"""`hwm info` and `hwm export`: look into a recording (or a TDMS file) without writing code."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from recordings import (
    UNITS,
    Recording,
    RecordingBase,
    RecordingFormatError,
    export_csv,
    open_recording,
)
from recordings.recover import file_state
from recordings.verify import VerifyReport, verify
from rig.cli.support import add_channel_map_argument, channel_map_dict, print_json
from rig.output_files import OutputFileError, check_output, open_output
from rig.user_input import CommandError, number_type


@contextmanager
def _opened(args: argparse.Namespace) -> Iterator[RecordingBase]:
    path = args.file
    try:
        recording = open_recording(
            path, channel_map_dict(args.map), salvage=args.salvage, sample_rate_hz=args.rate
        )
    except (RecordingFormatError, ValueError) as error:
        raise CommandError(str(error)) from None
    except OSError as error:
        raise CommandError(f"{path}: {error}") from None
    try:
        yield recording
    finally:
        recording.close()


def describe(recording: RecordingBase) -> dict[str, Any]:
    """Everything `hwm info` shows, as plain JSON-ready values."""
    meta = recording.metadata
    rate = recording.sample_rate_hz
    info: dict[str, Any] = {
        "file": str(getattr(recording, "path", "")),
        "description": recording.description,
        "sample_rate_hz": rate,
        "n_samples": recording.n_samples,
        "duration_s": recording.duration_s,
        "source": meta.source,
        "simulated": meta.simulated,
        "operator": meta.operator,
        "notes": meta.notes,
        "software_version": meta.software_version,
        "test_properties": dict(meta.test_properties),
        "channels": [
            {
                "name": c.name,
                "physical_channel": c.physical_channel,
                "units": c.units,
                "range_v": c.range_v if math.isfinite(c.range_v) else None,  # TDMS: none
                "calibration": {
                    "scale": c.calibration.scale,
                    "offset": c.calibration.offset,
                    "units": c.calibration.units,
                    "date": c.calibration.date,
                    "sensor_model": c.calibration.sensor_model,
                    "serial": c.calibration.serial,
                },
            }
            for c in recording.channels
        ],
        "gaps": [
            {"first_index": g.first_index, "count": g.count, "start_s": g.first_index / rate}
            for g in recording.gaps
        ],
        "lost_samples": recording.lost_samples,
        "events": [
            {
                "sample_index": e.sample_index,
                "time_s": e.sample_index / rate,
                "kind": e.kind,
                "message": e.message,
            }
            for e in recording.events
        ],
    }
    # What the reader had to say about the file (a TDMS file read at its whole segments,
    # npTDMS's warnings): shown, never printed raw by the library.
    info["notices"] = list(getattr(recording, "notices", ()))
    info["truncated"] = bool(getattr(recording, "truncated", False))
    if isinstance(recording, Recording):
        info["format_version"] = recording.format_version
        info["start_time_utc"] = recording.start_time_utc
        info["complete"] = recording.complete
        state = file_state(recording)
        info["state"] = state.describe(recording.path)
        info["killed"] = state.killed
        info["sim_traces"] = list(recording.sim_trace_names)
    return info


def _print_info(info: dict[str, Any]) -> None:
    out = sys.stdout
    out.write(f"{info['file']}\n")
    if "format_version" in info:
        state = info["state"]
        if info["truncated"]:
            state += "; TRUNCATED, showing its intact samples only"
        out.write(f"  format      {info['format_version']}, {state}\n")
        out.write(f"  started     {info['start_time_utc']}\n")
    for notice in info["notices"]:
        out.write(f"  NOTE        {notice}\n")
    out.write(f"  duration    {info['duration_s']:.3f} s ({info['n_samples']} samples)\n")
    out.write(f"  rate        {info['sample_rate_hz']:g} S/s\n")
    # A simulated run says so once: the source text of a simulated card already does.
    simulated = info["simulated"] and "simulated" not in info["source"].lower()
    out.write(f"  source      {info['source']}{' (simulated)' if simulated else ''}\n")
    if info["operator"]:
        out.write(f"  operator    {info['operator']}\n")
    if info["notes"]:
        out.write(f"  notes       {info['notes']}\n")
    for key, value in info["test_properties"].items():
        out.write(f"  test        {key} = {value}\n")
    out.write(f"  channels    {len(info['channels'])}\n")
    for c in info["channels"]:
        cal = c["calibration"]
        sensor = " ".join(s for s in (cal["sensor_model"], cal["serial"]) if s)
        # A TDMS file does not say at which input range it was taken.
        span = c["range_v"]
        known = span is not None and math.isfinite(span)
        span_text = f"±{span:g} {c['units']}" if known else "range not in the file"
        out.write(
            f"    {c['name']:<12} {c['physical_channel']:<12} {span_text}  "
            f"({c['units']} − {cal['offset']:g}) × {cal['scale']:g} → {cal['units']}"
            f"{'  ' + sensor if sensor else ''}{'  cal ' + cal['date'] if cal['date'] else ''}\n"
        )
    if info.get("sim_traces"):
        names = info["sim_traces"]
        out.write(f"  sim traces  {len(names)}: {', '.join(names)}\n")
    out.write(f"  gaps        {len(info['gaps'])} ({info['lost_samples']} samples lost)\n")
    for g in info["gaps"]:
        out.write(
            f"    at {g['start_s']:.6f} s: {g['count']} samples from index {g['first_index']}\n"
        )
    out.write(f"  events      {len(info['events'])}\n")
    for e in info["events"]:
        out.write(f"    {e['time_s']:12.6f} s  {e['kind']:<14} {e['message']}\n")


def run_info(args: argparse.Namespace) -> int:
    with _opened(args) as recording:
        report = _verify(recording) if args.verify else None
        try:
            info = describe(recording)
        except RecordingFormatError as error:
            if report is None or report.intact:
                raise CommandError(str(error)) from None
            info = None  # the damage the check found keeps the rest from being shown
    if args.json:
        out = dict(info or {"file": args.file})
        if report is not None:
            out["verify"] = _verify_json(report)
        print_json(out)
    else:
        if info is not None:
            _print_info(info)
        else:
            sys.stdout.write(f"{args.file}\n")
        if report is not None:
            first, *rest = report.lines()
            sys.stdout.write(f"  verify      {first}\n")
            for line in rest:
                sys.stdout.write(f"    {line}\n")
    # A damaged file is a finding, not a mistake: exit 1, as a run that failed.
    return 1 if report is not None and not report.intact else 0


def _verify(recording: RecordingBase) -> VerifyReport:
    if not isinstance(recording, Recording):
        raise CommandError(
            f"--verify checks an HDF5 recording's chunk checksums; {_file_of(recording)} is a "
            "TDMS file, which stores none (import it to HDF5 to get them)"
        )
    return verify(recording)


def _file_of(recording: RecordingBase) -> str:
    return str(getattr(recording, "path", recording.description))


def _verify_json(report: VerifyReport) -> dict[str, Any]:
    return {
        "intact": report.intact,
        "datasets": report.datasets,
        "chunks": report.chunks,
        "checked_chunks": report.checked_chunks,
        "unchecked_datasets": list(report.unchecked),
        "damaged": [
            {
                "dataset": d.dataset,
                "chunk": d.chunk,
                "first_row": d.first_row,
                "stop_row": d.stop_row,
                "reason": d.reason,
            }
            for d in report.damaged
        ],
    }


def run_export(args: argparse.Namespace) -> int:
    if args.start is not None and args.end is not None and args.end < args.start:
        raise CommandError(f"--end {args.end} is before --start {args.start}")
    target = args.out or str(Path(args.file).with_suffix(".csv"))
    option = "-o" if args.out else ""
    if target != "-":
        try:  # refused before the file is even opened: the recording is never at risk
            check_output(target, reads=[args.file], force=args.force, option=option)
        except OutputFileError as error:
            raise CommandError(str(error)) from None
    with _opened(args) as recording:
        for notice in getattr(recording, "notices", ()):
            print(f"hwm export: note: {notice}", file=sys.stderr)
        start = args.start if args.start is not None else 0.0
        try:
            first, stop = recording.index_range(start, args.end)
        except ValueError as error:
            raise CommandError(str(error)) from None
        if stop == first:
            # An empty CSV is never what was meant: say why instead of writing a bare header.
            end = "the end" if args.end is None else f"{args.end:g} s"
            raise CommandError(
                f"no samples from {start:g} s to {end}: {args.file} is "
                f"{recording.duration_s:.3f} s long"
            )
        try:
            if target == "-":
                rows = export_csv(
                    recording, sys.stdout, start, args.end, args.units, sim=not args.no_model
                )
            else:
                with open_output(target, reads=[args.file], force=args.force, option=option) as out:
                    rows = export_csv(
                        recording, out, start, args.end, args.units, sim=not args.no_model
                    )
        except OutputFileError as error:
            raise CommandError(str(error)) from None
        except ValueError as error:
            raise CommandError(str(error)) from None
        except OSError as error:
            raise CommandError(f"cannot write {target}: {error}") from None
    if target != "-":
        n_sim = 0 if args.no_model else len(getattr(recording, "stored_sim_traces", ()))
        traces = f" + {n_sim} model traces" if n_sim else ""
        print(
            f"wrote {rows} rows × {len(recording.channels)} channels{traces} to {target}",
            file=sys.stderr,
        )
    return 0


def _add_file_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--salvage",
        action="store_true",
        help="open a truncated recording anyway, at the samples that are intact",
    )
    add_channel_map_argument(
        parser,
        metavar="NAME=TDMS_CHANNEL",
        help="for a TDMS file: which TDMS channel (Channel or Group/Channel) is rig channel "
        "NAME; repeat per channel (default: every channel under its own name)",
    )
    parser.add_argument(
        "--rate",
        type=number_type(above=0.0),
        metavar="HZ",
        help="for a TDMS file without wf_increment: its sample rate, S/s",
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    info = subparsers.add_parser(
        "info",
        help="show a recording's duration, channels, rate, gaps, events and calibration",
        description="Show what a recording (HDF5, or a TDMS file) holds, without loading it.",
    )
    info.add_argument("file", metavar="FILE")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument(
        "--verify",
        action="store_true",
        help="read every chunk and check its checksum: say whether the file is intact and which "
        "dataset and chunk are damaged (exit 1 when one is)",
    )
    _add_file_options(info)
    info.set_defaults(handler=run_info)

    export = subparsers.add_parser(
        "export",
        help="export a recording (or part of it) to CSV",
        description="Write a time column, one column per channel (engineering units by "
        "default) and one per model trace (the model's prediction of each channel, its energy "
        "and phase, the speed estimate and the drive's setpoint) as CSV; the header row names "
        "every column's unit.",
    )
    export.add_argument("file", metavar="FILE")
    export.add_argument(
        "--csv",
        action="store_true",
        help="write CSV (the only format, so the flag may be left out; it takes no file name: "
        "give that with -o)",
    )
    export.add_argument(
        "-o",
        "--out",
        metavar="OUT",
        help="CSV file to write (default: FILE with .csv beside it; '-' for standard output)",
    )
    export.add_argument(
        "--start", type=number_type(), metavar="S", help="first time, s (default 0)"
    )
    export.add_argument(
        "--end", type=number_type(), metavar="S", help="end time, s (default: the end)"
    )
    export.add_argument(
        "--units",
        choices=UNITS,
        default="engineering",
        help="the channels in engineering units (mm, N: the calibration stored with them; the "
        "default) or as read (volts); the model traces are always in their own units",
    )
    export.add_argument(
        "--no-model",
        action="store_true",
        help="leave out the model traces and the speed (only time and channels)",
    )
    export.add_argument(
        "--force",
        action="store_true",
        help="overwrite OUT if it exists (never the recording itself, nor any other recording)",
    )
    _add_file_options(export)
    export.set_defaults(handler=run_export)
