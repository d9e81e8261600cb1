"""`hwm sim` (one run of the model) and `hwm sweep` (a grid of runs on every core)."""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import textwrap
from typing import Any

from rig.cli.progress import progress_bar
from rig.cli.support import print_json
from rig.config.model_params import add_model_arguments, parameters_from_args
from rig.output_files import OutputFileError, open_output
from rig.user_input import CommandError, number_list_type, number_type, whole_number_type
from sim import ParameterError, RampProfile, grid_cases, run_sweep, simulate
from sim.metrics import STABLE_DRIFT_FRACTION, STABLE_REPEATABILITY
from sim.parameters import parse_configuration
from sim.speed import MAX_RPM

# More runs than this is a typo in a range (a step of 0.001), not a study.
MAX_SWEEP_RUNS = 20_000


_rpm = number_type(minimum=0.0, maximum=MAX_RPM, unit="rpm", why="the model's speed range")
_number_list = number_list_type()
_seconds = number_type(above=0.0, unit="s")
_number = number_type()


def _configurations(text: str) -> list[str]:
    configs = [c.strip().upper() for c in text.split(",") if c.strip()]
    try:
        for config in configs:
            parse_configuration(config)
    except ParameterError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return configs


# The help's description and epilog keep their own lines (RawDescriptionHelpFormatter): a table
# of what each figure means would be run together into one paragraph otherwise.
HELP_WIDTH = 79
FIGURES_EPILOG = f"""\
what the figures are (over the steady-state window, the last --window seconds):
  amplitude x, y (mm)   half the peak-to-peak displacement (the paper's Table 2)
  mean position (mm)    the tub's mean position; drift (mm/s): how fast it moves
  orbit repeatability   the RMS distance between successive revolutions' orbits
                        (x-y paths sampled at the same drum phases), over the
                        amplitude: 0 repeats exactly, 0.05 means 5 % apart
  stable                repeatability <= {STABLE_REPEATABILITY:.0%} and the mean drifting by less
                        than {STABLE_DRIFT_FRACTION:.0%} of the amplitude over the window
  dissipated (J)        energy the dampers dissipate over the whole run from
                        rest, sum of the integral of F(v)*v (a live run reports
                        it per revolution instead); its power (W) at the end
  piston speed (m/s)    the fastest damper piston; beyond the damper law's
                        fitted range it is flagged"""


def register(subparsers: Any) -> None:
    sim_parser = subparsers.add_parser(
        "sim",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Run the model of the tub alone, from rest, at a constant spin speed (or a ramp), "
            "and print its steady-state figures: amplitude, mean position and drift, orbit "
            "repeatability, dissipated energy and the fastest piston speed.",
            HELP_WIDTH,
        ),
        epilog=FIGURES_EPILOG,
    )
    sim_parser.add_argument("--rpm", type=_rpm, default=600.0, help="drum speed, rpm (default 600)")
    sim_parser.add_argument(
        "--dampers",
        default="1R2L",
        help="damper configuration: nR dampers on the right, nL on the left (default 1R2L)",
    )
    sim_parser.add_argument(
        "--theta-d",
        type=_number,
        default=33.0,
        help="damper inclination θD from vertical, degrees (default 33)",
    )
    sim_parser.add_argument(
        "--duration", type=_seconds, default=10.0, help="seconds from rest (default 10)"
    )
    sim_parser.add_argument(
        "--ramp",
        type=_seconds,
        default=None,
        metavar="S",
        help="spin up from rest to --rpm over S seconds, then hold (default: at speed from t = 0)",
    )
    sim_parser.add_argument(
        "--window",
        type=_seconds,
        default=2.0,
        metavar="S",
        help="steady-state window: the figures are taken over the last S seconds (default 2)",
    )
    sim_parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(sim_parser)
    sim_parser.set_defaults(handler=run_sim)

    sweep_parser = subparsers.add_parser(
        "sweep",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Run the model for every combination of --theta-d × --dampers × --rpm, on every "
            "core, each run from rest, and print one row of steady-state figures per run.",
            HELP_WIDTH,
        ),
        epilog=FIGURES_EPILOG.replace("the last --window seconds", "the last 2 s of each run"),
    )
    sweep_parser.add_argument(
        "--theta-d",
        type=_number_list,
        default=[33.0],
        metavar="LIST",
        help="damper inclinations θD, degrees: 30,33,35 or START:STOP:STEP such as 10:45:5, the "
        "end included (default 33)",
    )
    sweep_parser.add_argument(
        "--dampers",
        type=_configurations,
        default=["1R2L"],
        metavar="LIST",
        help="damper configurations nRnL, comma-separated such as 1R1L,1R2L (default 1R2L)",
    )
    sweep_parser.add_argument(
        "--rpm",
        type=_number_list,
        default=[600.0],
        metavar="LIST",
        help="drum speeds, rpm: 600,800 or START:STOP:STEP (default 600)",
    )
    sweep_parser.add_argument(
        "--duration", type=_seconds, default=10.0, help="seconds per run, from rest (default 10)"
    )
    sweep_parser.add_argument(
        "--workers",
        type=whole_number_type(minimum=1),
        default=None,
        help="threads (default: one per core)",
    )
    output = sweep_parser.add_mutually_exclusive_group()
    output.add_argument(
        "--csv",
        metavar="FILE",
        help="write the rows as CSV, one column per figure with its unit in its name ('-' for "
        "stdout; default: a table on stdout)",
    )
    output.add_argument("--json", action="store_true", help="print the rows as a JSON list")
    sweep_parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar on stderr (default: shown)"
    )
    add_model_arguments(sweep_parser)
    sweep_parser.set_defaults(handler=run_sweep_command)


def _run_notes(args: argparse.Namespace) -> list[str]:
    """What makes the figures less than steady-state figures, said next to them."""
    notes = []
    start = args.duration - args.window
    if args.ramp is not None and args.ramp > start:
        reached = args.rpm * min(1.0, args.duration / args.ramp)
        notes.append(
            f"the ramp ends at {args.ramp:g} s, inside the {args.window:g} s window (the drum is "
            f"at {reached:.0f} rpm at the end): these are not steady-state figures"
        )
    elif start < 3.0:
        notes.append(
            f"the window starts at {start:g} s, before the start-up transient has died out "
            "(about 3 s): these are not steady-state figures"
        )
    return notes


def run_sim(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.window) and 0 < args.window <= args.duration):
        raise CommandError(
            f"--window {args.window:g} s: must be > 0 and no longer than the run "
            f"(--duration {args.duration:g} s)"
        )
    if args.ramp is not None and not (math.isfinite(args.ramp) and args.ramp > 0):
        raise CommandError(f"--ramp {args.ramp:g} s: must be a number of seconds > 0")
    try:
        params = parameters_from_args(args, args.dampers.strip().upper(), args.theta_d)
        speed = (
            RampProfile(times_s=(0.0, args.ramp), rpm=(0.0, args.rpm))
            if args.ramp is not None
            else args.rpm
        )
        result = simulate(params, speed, args.duration, window_s=args.window)
    except ParameterError as error:
        raise CommandError(str(error)) from None
    figures: dict[str, Any] = {
        "rpm": args.rpm,
        "configuration": params.configuration,
        "theta_d_deg": params.theta_d_deg,
        "duration_s": args.duration,
        **result.steady.report(),
        "fit_limit_m_s": params.damper_law.valid_speed_m_s,
        "step_s": result.step_s,
        "notes": _run_notes(args),
        "parameters": params.as_dict(),
    }
    if args.json:
        print_json(figures)
        return 0
    s = result.steady
    lines = [
        f"Model: {params.configuration} at θD = {params.theta_d_deg:g}°, {args.rpm:g} rpm, "
        f"{args.duration:g} s (r = {params.unbalance_radius_m:g} m, m = "
        f"{params.unbalance_mass_kg:g} kg, M = {params.tub_mass_kg:g} kg)",
        f"  amplitude      x {s.amplitude_x_m * 1e3:7.3f} mm   y {s.amplitude_y_m * 1e3:7.3f} mm"
        f"   (half peak-to-peak, last {s.window_s:g} s)",
        f"  mean position  x {s.mean_x_m * 1e3:7.3f} mm   y {s.mean_y_m * 1e3:7.3f} mm",
        f"  drift          x {s.drift_x_m_s * 1e3:7.4f} mm/s y {s.drift_y_m_s * 1e3:7.4f} mm/s",
        f"  orbit          repeatability {s.orbit_repeatability:.2e} over {s.revolutions} "
        f"revolutions: {'stable' if s.orbit_stable else 'NOT stable'}",
        f"  dissipated     {s.dissipated_energy_j:.1f} J over the {args.duration:g} s run "
        f"({s.dissipation_power_w:.1f} W at the end)",
        f"  piston speed   max {s.max_piston_speed_m_s:.3f} m/s"
        + (
            f"  WARNING: beyond the damper law's fitted range "
            f"({params.damper_law.valid_speed_m_s:.2f} m/s)"
            if s.beyond_fit_range
            else f" (law fitted up to {params.damper_law.valid_speed_m_s:.2f} m/s)"
        ),
    ]
    lines += [f"  note: {note}" for note in figures["notes"]]
    print("\n".join(lines))
    return 0


SWEEP_COLUMNS = (
    "configuration",
    "theta_d_deg",
    "rpm",
    "amplitude_x_mm",
    "amplitude_y_mm",
    "mean_x_mm",
    "mean_y_mm",
    "drift_x_mm_s",
    "drift_y_mm_s",
    "orbit_repeatability",
    "orbit_stable",
    "dissipated_energy_j",
    "max_piston_speed_m_s",
    "beyond_fit_range",
)


def run_sweep_command(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise CommandError(f"--duration {args.duration!r}: must be a number of seconds > 0")
    if args.workers is not None and args.workers < 1:
        raise CommandError(f"--workers {args.workers}: must be >= 1")
    for value in args.rpm:
        if not 0 <= value <= MAX_RPM:
            raise CommandError(f"--rpm {value:g}: spin speeds must be from 0 to {MAX_RPM:g} rpm")
    runs = len(args.theta_d) * len(args.dampers) * len(args.rpm)
    if runs > MAX_SWEEP_RUNS:
        raise CommandError(
            f"{runs:,} runs ({len(args.dampers)} configurations × {len(args.theta_d)} θD × "
            f"{len(args.rpm)} speeds): at most {MAX_SWEEP_RUNS:,} in one sweep; check the steps"
        )
    try:
        base = parameters_from_args(args, args.dampers[0], args.theta_d[0])
        cases = grid_cases(
            base,
            theta_d_deg=args.theta_d,
            configurations=args.dampers,
            rpm=args.rpm,
            duration_s=args.duration,
        )
        with progress_bar(len(cases), "sweep", "run", enabled=not args.no_progress) as bar:
            points = run_sweep(cases, workers=args.workers, on_done=bar.update)
    except ParameterError as error:
        raise CommandError(str(error)) from None
    rows = [
        {
            "configuration": p.case.params.configuration,
            "theta_d_deg": p.case.params.theta_d_deg,
            "rpm": p.case.rpm,
            **{k: v for k, v in p.steady.report().items() if k in SWEEP_COLUMNS},
        }
        for p in points
    ]
    if args.json:
        print_json(rows)
        return 0
    if args.csv is not None:
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=SWEEP_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        if args.csv == "-":
            sys.stdout.write(buffer.getvalue())
        else:
            try:
                # As before, an existing CSV is replaced; a recording never is.
                with open_output(args.csv, force=True, option="--csv", force_option=None) as handle:
                    handle.write(buffer.getvalue())
            except OutputFileError as error:
                raise CommandError(str(error)) from None
            except OSError as error:
                raise CommandError(f"--csv {args.csv}: cannot write ({error.strerror})") from None
            print(f"wrote {len(rows)} rows to {args.csv}", file=sys.stderr)
        return 0
    print(
        f"{'config':7} {'θD (°)':>6} {'rpm':>6} {'x (mm)':>7} {'y (mm)':>7} "
        f"{'dissipated (J)':>14} {'repeatability':>13}  stable"
    )
    for row in rows:
        print(
            f"{row['configuration']:7} {row['theta_d_deg']:6.1f} {row['rpm']:6.0f} "
            f"{row['amplitude_x_mm']:7.3f} {row['amplitude_y_mm']:7.3f} "
            f"{row['dissipated_energy_j']:14.1f} {row['orbit_repeatability']:13.2e}  "
            f"{'yes' if row['orbit_stable'] else 'NO'}"
        )
    return 0
