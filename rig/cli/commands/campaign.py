"""`hwm campaign`: a plan of runs on the rig, one recording each, a catalog and a report."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import Any

from rig.cli.commands.run_support import (
    add_calibration_dir_argument,
    add_config_argument,
    config_from_args,
    history_for,
    watch,
)
from rig.cli.support import print_json
from rig.user_input import CommandError, number_type, whole_number_type

HELP_WIDTH = 79
EXIT_FAILED = 1
EXIT_TRIPPED = 3
EXIT_INTERRUPTED = 130


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "campaign",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "A test campaign: the runs of a plan (TOML: damper configurations, θD, speeds; "
            "docs/campaigns.md), each recorded into one folder with the model of its own "
            "configuration beside it, a catalog of the folder (catalog.sqlite) and a report "
            "(report.md with figures).",
            HELP_WIDTH,
        ),
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    run = actions.add_parser(
        "run",
        help="run a plan's runs into a folder, saying before each what to change on the rig",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=textwrap.fill(
            "Run the plan's runs in order. Before each it says what to change on the rig (the "
            "dampers to fit, their θD, which cells stay on) and waits for Enter (s: skip the "
            "run, q: stop the campaign); --yes does not wait. Each run is recorded as "
            "DIR/<run>.h5 and indexed in DIR/catalog.sqlite; DIR/report.md is written at the "
            "end. Ctrl-C stops the current run cleanly and the campaign after it; --resume "
            "skips the runs whose recordings are complete and runs a cut one again (its "
            "recording kept as <run>.cut-N.h5, never counted).",
            HELP_WIDTH,
        )
        + "\n\n"
        + textwrap.fill(
            "Exit status: 0 every run done; 1 a run failed (the campaign stopped after it); 2 "
            "bad input (nothing was run); 3 a run's interlock tripped (the campaign stopped "
            "after it); 130 stopped by Ctrl-C or q.",
            HELP_WIDTH,
        ),
    )
    run.add_argument("plan", metavar="PLAN", help="the campaign's plan (TOML)")
    run.add_argument(
        "--device",
        default="sim",
        help="'sim' for the simulated USB-6251 (the default), or an NI device name such as Dev1",
    )
    run.add_argument("--out", metavar="DIR", required=True, help="the campaign's folder")
    add_config_argument(run)
    run.add_argument(
        "--rate",
        type=number_type(above=0.0, unit="S/s"),
        metavar="S/s",
        help="samples per second per channel (default: the rig file's)",
    )
    run.add_argument(
        "--fast",
        action="store_true",
        help="simulated card: run as fast as possible instead of in real time",
    )
    run.add_argument("--yes", action="store_true", help="do not wait for Enter before a run")
    run.add_argument(
        "--resume",
        action="store_true",
        help="continue a campaign in DIR: skip its complete runs, run its cut one again",
    )
    run.add_argument(
        "--seed", type=whole_number_type(minimum=0), metavar="N", help="simulated card: noise seed"
    )
    run.add_argument(
        "--gui",
        action="store_true",
        help="the campaign view: the runs with their state, the next run's instructions, "
        "start, skip, repeat (docs/campaigns.md)",
    )
    run.add_argument(
        "--screenshot", metavar="FILE", help="--gui: save the window as PNG and quit (docs)"
    )
    run.add_argument(
        "--quit-after",
        type=number_type(above=0.0),
        metavar="S",
        help="--gui: close the window after S seconds (with --screenshot: grab it first)",
    )
    add_calibration_dir_argument(run)
    run.set_defaults(handler=_run)

    check = actions.add_parser(
        "check", help="validate a plan against the rig file and list its runs; runs nothing"
    )
    check.add_argument("plan", metavar="PLAN")
    check.add_argument("--device", default="sim")
    add_config_argument(check)
    check.add_argument("--json", action="store_true", help="print the runs as JSON")
    check.set_defaults(handler=_check)

    report = actions.add_parser("report", help="write DIR/report.md again from DIR's recordings")
    report.add_argument("folder", metavar="DIR")
    report.set_defaults(handler=_report)


def _note(text: str) -> None:
    print(f"hwm campaign: note: {text}", file=sys.stderr)


def _campaign(args: argparse.Namespace, folder: Path) -> Any:
    from rig.campaign import PlanError, load_plan
    from rig.campaign.runner import Campaign, CampaignError

    try:
        plan = load_plan(args.plan)
    except PlanError as error:
        raise CommandError(str(error)) from None
    config = config_from_args(args)
    if getattr(args, "rate", None) is not None:
        config = config.with_rate(args.rate)
    try:
        return Campaign(
            plan,
            config,
            folder,
            device=args.device,
            fast=getattr(args, "fast", False),
            seed=getattr(args, "seed", None),
            calibration=history_for(config, args) if hasattr(args, "calibration_dir") else None,
            notify=_note,
        )
    except CampaignError as error:
        raise CommandError(str(error)) from None


def _check(args: argparse.Namespace) -> int:
    from rig.campaign.configure import instructions

    campaign = _campaign(args, Path("."))
    if args.json:
        print_json(
            {
                "campaign": campaign.plan.name,
                "runs": [
                    {
                        "name": r.run.name,
                        "file": r.run.file_name,
                        "dampers": r.configuration,
                        "theta_d_deg": r.theta_d_deg,
                        "speeds": r.run.speeds_text(),
                        "seconds": r.run.seconds,
                        "cells": [c.channel for c in r.cells],
                    }
                    for r in campaign.rigs
                ],
            }
        )
        return 0
    n = len(campaign.rigs)
    print(f"campaign {campaign.plan.name!r}: {n} run{'s' if n != 1 else ''}, the plan is valid")
    previous = None
    for rig in campaign.rigs:
        print(instructions(rig, previous, f"run {rig.run.index + 1} of {len(campaign.rigs)}"))
        previous = rig
    return 0


def _ask(prompt: str) -> str:
    try:
        return input(prompt).strip().lower()
    except EOFError:
        raise CommandError(
            "the input ended while waiting for Enter (give --yes to run without waiting)"
        ) from None


def _report(args: argparse.Namespace) -> int:
    from rig.campaign.catalog import Catalog, CatalogError
    from rig.campaign.report import write_report

    folder = Path(args.folder)
    if not folder.is_dir():
        raise CommandError(f"{folder}: no such folder")
    try:
        path = write_report(folder, Catalog(folder, notify=_note))
    except CatalogError as error:
        raise CommandError(str(error)) from None
    print(f"report: {path}")
    return 0


def _hold_line(hold: Any) -> str:
    f = hold.figures
    return (
        f"  hold at {hold.speed_rpm:.0f} rpm: x {f.amplitude_x_measured_mm:.2f}/"
        f"{f.amplitude_x_model_mm:.2f} mm, y {f.amplitude_y_measured_mm:.2f}/"
        f"{f.amplitude_y_model_mm:.2f} mm, energy {f.energy_per_rev_measured_j:.2f}/"
        f"{f.energy_per_rev_model_j:.2f} J per revolution (measured/model)"
    )


def _run(args: argparse.Namespace) -> int:
    from rig.campaign.catalog import CatalogError
    from rig.campaign.folder import FolderError
    from rig.campaign.report import write_report
    from rig.campaign.runner import CampaignError

    folder = Path(args.out)
    campaign = _campaign(args, folder)
    try:
        campaign.open()
    except FolderError as error:
        raise CommandError(str(error)) from None
    try:
        if args.gui:
            return _window(args, campaign)
        return _run_open(args, campaign, write_report)
    except (FolderError, CampaignError, CatalogError) as error:
        raise CommandError(str(error)) from None
    finally:
        campaign.close()


def _window(args: argparse.Namespace, campaign: Any) -> int:
    """The campaign view: loaded by name, as `hwm gui` loads its window (rig imports no gui)."""
    import importlib

    app = importlib.import_module("gui.app")
    screenshot = Path(args.screenshot) if args.screenshot else None
    try:
        code: int = app.run_campaign(campaign, screenshot=screenshot, quit_after_s=args.quit_after)
    finally:
        campaign.close()
    return code


def _run_open(args: argparse.Namespace, campaign: Any, write_report: Any) -> int:
    states = campaign.states()
    plan = campaign.plan
    done = [s for s in states if s.state == "done"]
    cut = [s for s in states if s.state == "cut"]
    if (done or cut) and not args.resume:
        raise CommandError(
            f"--out {campaign.folder.path}: holds {len(done)} done and {len(cut)} cut runs of "
            f"campaign {plan.name!r} already; --resume continues it"
        )
    print(
        f"hwm campaign: {plan.name!r}, {len(states)} runs into {campaign.folder.path} on "
        f"{'the simulated card' if args.device == 'sim' else args.device}"
        + (f" ({len(done)} done, skipped)" if done else ""),
        flush=True,
    )
    previous = None
    code = 0
    for status in states:
        rig = status.rig
        if status.state == "done":
            previous = rig
            continue
        print("")
        print(campaign.instructions(rig, previous), flush=True)
        if not args.yes:
            try:
                answer = _ask("  then press Enter (s Enter: skip this run, q Enter: stop) ")
            except KeyboardInterrupt:
                print("\nhwm campaign: stopped before the run", file=sys.stderr)
                code = EXIT_INTERRUPTED
                break
            if answer.startswith("q"):
                code = EXIT_INTERRUPTED
                break
            if answer.startswith("s"):
                print(f"  skipped {rig.run.name!r} (still to do: --resume runs it)")
                continue
        campaign.prepare(rig.run)
        session = campaign.session_for(rig)
        session.start()
        interrupted = False
        try:
            watch(session, label=rig.run.name, quiet=False)
        except KeyboardInterrupt:
            interrupted = True
        result = session.result
        assert result is not None
        campaign.finished(rig, result)
        for hold in result.holds:
            print(_hold_line(hold))
        if interrupted:
            print(
                f"hwm campaign: stopped during {rig.run.name!r}: its recording is cut "
                "(kept, not counted); --resume runs it again",
                file=sys.stderr,
            )
            code = EXIT_INTERRUPTED
            break
        if result.error:
            print(
                f"hwm campaign: RUN FAILED: {rig.run.name!r}: {result.error} (the rig was put "
                "in its safe state); the campaign stops here, --resume runs it again",
                file=sys.stderr,
            )
            code = EXIT_FAILED
            break
        if result.interlock_tripped:
            print(
                f"hwm campaign: INTERLOCK TRIPPED in {rig.run.name!r}: the campaign stops "
                "here (the run is recorded, with its run-down)",
                file=sys.stderr,
            )
            code = EXIT_TRIPPED
            break
        previous = rig
    report = write_report(campaign.folder.path, campaign.catalog)
    left = [s for s in campaign.states() if s.state != "done"]
    print("")
    print(f"report: {report}")
    print(
        "campaign complete: every run is done"
        if not left
        else f"{len(left)} runs still to do ({', '.join(s.run.name for s in left[:4])}"
        + ("…" if len(left) > 4 else "")
        + "): hwm campaign run ... --resume"
    )
    return code
