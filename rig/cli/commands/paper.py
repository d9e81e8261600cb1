"""`hwm paper`: run the paper's whole study with our model and write its report (Markdown + PNG)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rig.cli.progress import progress_bar
from rig.output_files import OutputFileError, is_recording_file
from rig.user_input import CommandError, number_type

DEFAULT_OUT_DIR = Path("paper-report")


_duration = number_type(
    above=0.0, maximum=600.0, unit="s", why="per run: 108 runs of 600 s are minutes of work"
)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "paper",
        help="reproduce the paper's studies with the model and write a Markdown + PNG report",
        description="Run the paper's whole study (θD 10°–45° in 1° steps and six damper "
        "configurations, at 600 and 800 rpm) and write report.md with Table 2 side by side "
        "(measured, the paper's two models, ours), dissipated-energy and orbit figures "
        "(Figs. 8–13), and a discussion of which of the paper's claims the model confirms.",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT_DIR,
        metavar="DIR",
        help=f"folder for report.md and the figures (default ./{DEFAULT_OUT_DIR}; created)",
    )
    parser.add_argument(
        "--duration",
        type=_duration,
        default=10.0,
        metavar="S",
        help="seconds simulated per run, from rest (default 10, as the paper)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(handler=run)


def _check_out_dir(out: Path, names: list[str]) -> None:
    """Refuse an unusable folder before spending time on the study: not a folder, or holding a
    recording under a name the report writes (a report of an earlier run there is replaced)."""
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {out}: exists and is not a folder")
    parent = next((p for p in [out, *out.parents] if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise CommandError(f"--out {out}: {parent} is a file, not a folder")
    for name in names:
        if is_recording_file(out / name):
            raise CommandError(
                f"--out {out}: {name} there is a recording, and a recording is never "
                "overwritten; give another folder"
            )


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    # Imported here: the report pulls in matplotlib, which every other `hwm` command can do without.
    from rig.figures.paper_report import (
        SETTLED_DURATION_S,
        StudySpec,
        run_paper_study,
        write_paper_report,
    )
    from rig.figures.paper_report.markdown import report_file_names

    spec = StudySpec(duration_s=args.duration)
    _check_out_dir(out, report_file_names(spec))

    if args.duration < SETTLED_DURATION_S:
        print(
            f"hwm paper: note: runs of {args.duration:g} s end before the start-up transient has "
            f"died out (about {SETTLED_DURATION_S:g} s): the amplitudes and verdicts of this "
            "report are not steady-state figures",
            file=sys.stderr,
        )
    with progress_bar(spec.n_runs, "paper study", "run", enabled=not args.no_progress) as bar:
        study = run_paper_study(spec, on_done=bar.update)
    if not args.no_progress:
        # Drawing the figures takes longer than the study itself; say so instead of going quiet.
        print(f"writing the report and figures into {out} ...", file=sys.stderr, flush=True)
    try:
        report = write_paper_report(study, out)
    except OutputFileError as error:
        raise CommandError(f"--out {out}: {error}") from None
    except OSError as error:
        raise CommandError(f"--out {out}: cannot write the report: {error.strerror}") from None
    ours = study.mae_pct("ours")
    linear = study.mae_pct("paper linear")
    nonlinear = study.mae_pct("paper nonlinear")
    print(f"report: {report}")
    print(
        f"Table 2 mean absolute error: ours {ours:.1f} % "
        f"(paper's linear model {linear:.1f} %, nonlinear {nonlinear:.1f} %)"
    )
    for p in study.radius_cross_speed:
        print(
            f"Table 2 with r fitted at {p.fit_rpm:g} rpm ({p.radius_m:.4f} m): {p.predict_rpm:g} "
            f"rpm predicted with a mean error of {p.mean_abs_error_pct:.1f} % "
            f"(x {p.predicted_errors_pct['x']:+.1f} %, y {p.predicted_errors_pct['y']:+.1f} %; "
            f"the paper's models {linear:.1f} % and {nonlinear:.1f} %, nothing held out)"
        )
    base_angle = spec.base.theta_d_deg
    for rpm in spec.speeds_rpm:
        steady = dict(study.theta_sweep(rpm))[base_angle]
        print(
            f"dissipated energy over the {spec.duration_s:g} s run, {spec.base.configuration} "
            f"θD={base_angle:g}°, {rpm:g} rpm: {steady.dissipated_energy_j:.0f} J "
            f"(steady spin {steady.dissipation_power_w:.0f} W)"
        )
    print(f"{len(study.steady) + len(study.orbits)} runs in {study.elapsed_s:.2f} s")
    sys.stdout.flush()
    return 0
