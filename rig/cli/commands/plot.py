"""`hwm plot`: PNG figures of a recording, measured over the model, without a window."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rig.cli.support import add_channel_map_argument, channel_map_dict, print_json
from rig.config import ConfigError
from rig.output_files import OutputFileError, missing_folder
from rig.replay.opening import CALIBRATION_CHOICES, ReplayError
from rig.user_input import CommandError, number_type

_seconds = number_type(minimum=0.0, unit="s")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plot",
        help="PNG figures of a recording: measured over the model",
        description="Write PNG figures of a recording (HDF5, or TDMS with --config/--map): x and "
        "y against time, the orbit at each steady hold, the load cells, amplitude and E_d per "
        "revolution against speed, and the spectrum of x and y with the spin orders marked. "
        "Measured solid, model dashed. A recording that stores its run's model traces and "
        "result is drawn from them; any other file is replayed through the session first, as "
        "`hwm replay` does. Prints the paths it wrote.",
    )
    p.add_argument("file", metavar="FILE")
    p.add_argument("--out", metavar="DIR", default=".", help="folder for the PNGs (default: here)")
    p.add_argument("--start", type=_seconds, metavar="S", help="window start, s (default: 0)")
    p.add_argument("--end", type=_seconds, metavar="S", help="window end, s (default: the end)")
    p.add_argument("--config", metavar="FILE", help="rig file for a TDMS file or to override")
    add_channel_map_argument(p)
    p.add_argument("--calibration", choices=CALIBRATION_CHOICES, default=None)
    p.add_argument(
        "--salvage",
        action="store_true",
        help="plot a truncated or damaged recording anyway, at the samples that are intact",
    )
    p.add_argument("--json", action="store_true", help="print the paths as one JSON object")
    p.set_defaults(handler=run)


def _check_out_folder(out: Path) -> None:
    """Refuse a folder for the figures that cannot be made or written, before the work: made
    only once there are figures to write (a run that fails leaves no empty folder behind)."""
    problem = missing_folder(out, may_be_made=True)
    if problem is not None:
        raise CommandError(f"--out {out}: {problem}")


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    _check_out_folder(out)
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise CommandError(f"--end {args.end:g}: must be after --start {args.start:g}")
    # Imported here: matplotlib and the session are not needed by `hwm --help`.
    import matplotlib

    matplotlib.use("Agg")
    from rig.cli.model_compile import compile_model_first
    from rig.figures.run_figures import write_figures
    from rig.replay.stored_run import run_for_figures

    try:
        run_data = run_for_figures(
            args.file,
            config_path=args.config,
            channel_map=channel_map_dict(args.map),
            calibration=args.calibration,
            start_s=args.start,
            end_s=args.end,
            before_replay=compile_model_first,
            salvage=args.salvage,
        )
    except (ReplayError, ConfigError) as error:
        raise CommandError(str(error)) from None
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CommandError(f"--out {out}: cannot create the folder ({error.strerror})") from None
    try:
        paths, notes = write_figures(run_data, out, Path(args.file).stem, reads=[Path(args.file)])
    except OutputFileError as error:
        raise CommandError(str(error)) from None
    if args.json:
        print_json(
            {
                "file": args.file,
                "window_s": list(run_data.window_s),
                "simulated": run_data.simulated,
                "figures": [str(p) for p in paths],
                "notes": notes,
                "notices": list(run_data.notices),
                "drawn_from": run_data.origin,
                "replayed_because": run_data.replayed_because,
                "replay_ok": not run_data.error,
            }
        )
    else:
        for notice in run_data.notices:
            print(f"note: {notice}")
        for note in notes:
            print(f"note: {note}")
        for path in paths:
            print(path)
    if run_data.error:
        from rig.session import RECORDING_UNREADABLE  # only then: a stored run needs no session

        if run_data.error.startswith(RECORDING_UNREADABLE):
            detail = run_data.error.removeprefix(RECORDING_UNREADABLE).lstrip(": ")
            print(f"hwm plot: error: {detail}", file=sys.stderr)
            return 2
        print(f"hwm plot: the replay failed: {run_data.error}", file=sys.stderr)
        return 1
    return 0
