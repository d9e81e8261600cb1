"""`hwm fit`: the model of this rig, fitted to its own recordings (docs/fit.md)."""

from __future__ import annotations

import argparse
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from recordings import RecordingFormatError
from rig.cli.support import add_channel_map_argument, channel_map_dict, print_json
from rig.output_files import OutputFileError, check_output, open_output
from rig.user_input import CommandError

EXIT_UNDETERMINED = 1


def register(subparsers: Any) -> None:
    from rig.fit.parameters import DEFAULT_PARAMETERS, PARAMETER_NAMES

    p = subparsers.add_parser(
        "fit",
        help="fit the model's parameters (unbalance radius, damper law, ...) to recordings",
        description="Fit model parameters by least squares to the steady holds (and the "
        "spin-up) of one or more recordings: each channel's once-per-revolution amplitude and "
        "phase, measured against the model driven by the measured speed. Prints each value "
        "with its uncertainty, the correlation between them, the residual before and after "
        "per hold and a leave-one-hold-out prediction. Exit 0: determined; 1: not determined "
        "(the reason is printed); 2: bad input.",
    )
    p.add_argument(
        "files",
        nargs="+",
        metavar="FILE",
        help="recordings (HDF5 or TDMS), or a campaign's folder (its counted recordings, each "
        "with its own configuration)",
    )
    p.add_argument(
        "--params",
        default=",".join(DEFAULT_PARAMETERS),
        metavar="NAME,NAME,...",
        help=f"parameters to fit, from {', '.join(PARAMETER_NAMES)} "
        f"(default {','.join(DEFAULT_PARAMETERS)})",
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        help="rig file: the nominal model and the channels (default: each recording's own; "
        "a TDMS file: the bundled one)",
    )
    add_channel_map_argument(p)
    p.add_argument(
        "--save",
        metavar="FILE",
        help="write a rig file with the fitted values in [model] (use it with hwm acquire "
        "--config and hwm replay --config)",
    )
    p.add_argument("--force", action="store_true", help="--save may replace an existing file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from rig.fit import (
        FitInputError,
        FitOptions,
        FitParameterError,
        base_rig_config,
        fit,
        fitted_rig_text,
        load_recording,
        parse_parameter_list,
    )

    args.files = _with_folders_expanded(args.files)
    try:
        names = parse_parameter_list(args.params)
    except FitParameterError as error:
        raise CommandError(str(error)) from None
    reads = [*args.files, *([args.config] if args.config else [])]
    if args.save is not None:
        try:
            check_output(args.save, reads=reads, force=args.force, option="--save")
        except OutputFileError as error:
            raise CommandError(str(error)) from None
    try:
        mapping = channel_map_dict(args.map)
        recordings = [
            load_recording(f, config_path=args.config, channel_map=mapping) for f in args.files
        ]
        base = base_rig_config(args.files[0], args.config) if args.save is not None else None
        result = fit(recordings, FitOptions(parameters=names))
    except (FitInputError, RecordingFormatError) as error:
        # A recording read as it is fitted (a damaged chunk is met only when its samples are
        # read) is refused as any command refuses it: one line naming the file and the samples.
        raise CommandError(str(error)) from None
    saved = None
    if args.save is not None and result.determined:
        assert base is not None
        text = fitted_rig_text(base, result, args.files, datetime.now(UTC))
        try:
            with open_output(args.save, reads=reads, force=args.force, option="--save") as out:
                out.write(text)
        except OutputFileError as error:
            raise CommandError(str(error)) from None
        saved = args.save
    if args.json:
        data = result.as_dict()
        data["saved"] = saved
        print_json(data)
    else:
        print(_text(result, saved, args.save))
    return 0 if result.determined else EXIT_UNDETERMINED


def _with_folders_expanded(files: list[str]) -> list[str]:
    """A campaign folder stands for its counted recordings (rig.campaign.folder)."""
    from rig.campaign.folder import counted_recordings

    out: list[str] = []
    for name in files:
        path = Path(name)
        if not path.is_dir():
            out.append(name)
            continue
        found = counted_recordings(path)
        if not found:
            raise CommandError(f"{name}: a folder without a complete recording to fit")
        out.extend(str(p) for p in found)
    return out


def _number(value: float | None, digits: int = 6) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{digits}g}"


def _text(result: Any, saved: str | None, asked: str | None) -> str:
    lines = [f"hwm fit: {', '.join(result.files)}"]
    lines.append(f"{'parameter':24}{'nominal':>12}{'fitted':>12}{'± 1σ':>12}{'change':>10}")
    for p in result.parameters:
        change = (
            f"{(p.value / p.nominal - 1.0) * 100.0:+.2f} %"
            if p.value is not None and p.nominal
            else ""
        )
        lines.append(
            f"{p.name:24}{_number(p.nominal):>12}{_number(p.value):>12}"
            f"{_number(p.uncertainty, 2):>12}{change:>10}"
        )
    if result.determined and result.uncertainty_method == "bootstrap":
        inflation = result.uncertainty_inflation or 1.0
        scaled = f"; × {inflation:.2f} for the residual left" if inflation > 1.0 else ""
        lines.append(f"± 1σ: bootstrap (the damper switch's sampling, correlated noise{scaled})")
    if result.correlation is not None and len(result.parameters) > 1:
        lines.append("correlation")
        for name, row in zip(result.names, result.correlation, strict=True):
            lines.append(f"  {name:22}" + "".join(f"{v:>10.3f}" for v in row))
    if result.holds:
        lines.append(f"{'segment':40}{'speed':>10}{'residual before':>17}{'after':>9}")
        for h in result.holds:
            label = f"{h.kind} {h.start_s:.1f}–{h.end_s:.1f} s ({h.revolutions} rev)"
            after = "" if h.residual_after_pct is None else f"{h.residual_after_pct:8.2f}%"
            lines.append(
                f"{label:40}{h.speed_rpm:>6.0f} rpm{h.residual_before_pct:>16.2f}%{after:>9}"
            )
    for file, s in result.skipped:
        lines.append(f"left out: {file} {s.start_s:.1f}–{s.end_s:.1f} s: {s.reason}")
    if result.prediction is not None:
        lines.append(f"prediction ({result.prediction_note})")
        for h in result.prediction:
            lines.append(
                f"  {h.speed_rpm:6.0f} rpm hold {h.start_s:.1f}–{h.end_s:.1f} s: residual "
                f"{h.residual_nominal_pct:.2f} % with the nominal model, "
                f"{h.residual_predicted_pct:.2f} % predicted"
            )
    elif result.determined:
        lines.append(f"prediction: {result.prediction_note}")
    for note in result.notes:
        lines.append(f"note: {note}")
    if result.determined:
        lines.append(f"determined: {result.message}")
    else:
        lines.append(f"NOT DETERMINED: {result.message}")
    if saved is not None:
        lines.append(f"saved: {saved}")
    elif asked is not None:
        lines.append(f"not saved ({asked}): the fit is not determined")
    return "\n".join(lines)
