"""`hwm gui`: the operator's window, live on the rig (or the simulated card) or over a recording."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import MutableMapping
from pathlib import Path
from typing import Any

from rig.cli.support import add_channel_map_argument, channel_map_dict
from rig.user_input import CommandError, number_type, whole_number_type

_number = number_type(minimum=0.0)
_seconds = number_type(above=0.0, unit="s")

# The options of a live run (option, argparse dest): given with --replay they would be ignored.
LIVE_ONLY = (
    ("--device", "device"),
    ("--rpm", "rpm"),
    ("--profile", "profile"),
    ("--seconds", "seconds"),
    ("--out", "out"),
    ("--operator", "operator"),
    ("--notes", "notes"),
    ("--seed", "seed"),
    ("--calibration-dir", "calibration_dir"),
    ("--view", "view"),
)
# The live window's views (its tabs), by the names --view takes: gui.live_window.VIEWS's, which
# a test holds equal (rig never imports gui).
LIVE_VIEWS = ("traces", "revolutions")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "gui",
        help="the operator's window: live plots, controls and alarms, or a recording replayed",
        description="Open the window. Live: choose the card and rig file, start and stop, record, "
        "set the speed or run a profile, watch measured against model; with --rpm or --profile "
        "the run starts at once. --replay FILE opens a recording (HDF5 or TDMS) instead.",
    )
    p.add_argument("--device", default=None, help="'sim' (the default) or an NI device, Dev1")
    p.add_argument("--config", metavar="FILE", help="rig file (default: the bundled paper rig)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--rpm", type=_number, help="start at once: ramp to N rpm and hold")
    speed.add_argument("--profile", metavar="FILE", help="start at once with this spin profile")
    p.add_argument("--seconds", type=_seconds, help="run length (default: until stopped)")
    p.add_argument("--out", metavar="FILE", help="record the run to this file")
    p.add_argument("--operator", default=None, help="who runs the test (recorded)")
    p.add_argument("--notes", default=None, help="free text (recorded)")
    p.add_argument(
        "--seed", type=whole_number_type(minimum=0), default=None, help="simulated card: noise seed"
    )
    p.add_argument("--calibration-dir", metavar="DIR", default=None)
    p.add_argument("--replay", metavar="FILE", help="open a recording instead of the rig")
    add_channel_map_argument(p, metavar="NAME=TDMS_CHANNEL")
    p.add_argument(
        "--salvage",
        action="store_true",
        help="with --replay: open a truncated or damaged recording at the samples that are intact",
    )
    p.add_argument(
        "--screenshot",
        metavar="FILE",
        help="save the window as PNG, then quit: after --quit-after S seconds, or without it when "
        "the first full frame is drawn (live: every plot over the whole time window and a "
        "revolution compared, with --view revolutions the revolutions it shows, or the run "
        "ended; replay: the first window at full resolution)",
    )
    p.add_argument(
        "--view",
        choices=LIVE_VIEWS,
        default=None,
        help="live: the view the window opens on, 'traces' (the default: the time plots, "
        "orbit, E_d and run-up) or 'revolutions' (the last revolutions, phase-aligned); with "
        "--screenshot, the picture is of that view",
    )
    p.add_argument(
        "--quit-after",
        type=_seconds,
        metavar="S",
        help="close after S seconds (with --screenshot: take it then)",
    )
    p.set_defaults(handler=run)


def choose_display(environ: MutableMapping[str, str], platform: str, screenshot: bool) -> None:
    """Make sure Qt has somewhere to draw before it starts: without a screen Qt aborts the
    process (exit 134, a page of plugin names) instead of saying what is wrong. A screenshot
    needs no screen, so it is drawn offscreen."""
    if not platform.startswith("linux") or environ.get("QT_QPA_PLATFORM"):
        return
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return
    if screenshot:
        environ["QT_QPA_PLATFORM"] = "offscreen"
        return
    raise CommandError(
        "no screen to open the window on (neither DISPLAY nor WAYLAND_DISPLAY is set): run it "
        "on the desktop, or save a picture with --screenshot FILE --quit-after S"
    )


def run(args: argparse.Namespace) -> int:
    choose_display(os.environ, sys.platform, screenshot=args.screenshot is not None)
    if args.replay is not None:
        check_replay_file(Path(args.replay))
    if args.screenshot is not None:
        check_screenshot(Path(args.screenshot), args.replay)
    if args.out is not None and Path(args.out).exists():
        raise CommandError(f"{args.out} already exists; a recording is never overwritten")
    if args.seed is not None and args.seed < 0:
        raise CommandError(f"--seed {args.seed}: must be an integer >= 0")
    mapping = channel_map_dict(args.map)
    if args.replay is not None:
        refused = [option for option, dest in LIVE_ONLY if getattr(args, dest) is not None]
        if refused:
            raise CommandError(
                f"{', '.join(refused)}: for a live run, not with --replay (a replay plays the "
                "recording as it was made)"
            )
        return _replay(args, mapping)
    if args.map is not None:
        raise CommandError("--map names the channels of a TDMS file: give it with --replay FILE")
    if args.salvage:
        raise CommandError("--salvage opens a damaged recording: give it with --replay FILE")
    from rig.cli.model_compile import compile_model_first
    from rig.session.live_run import LiveRequest, LiveRunError, check_request

    request = LiveRequest(
        device=args.device or "sim",
        config_path=args.config,
        rpm=args.rpm,
        profile_path=args.profile,
        seconds=args.seconds,
        record=Path(args.out) if args.out else None,
        operator=args.operator or "",
        notes=args.notes or "",
        seed=args.seed,
        calibration_dir=args.calibration_dir,
    )
    try:
        # Every choice of the command line checked now (the rig file, the speed or profile, the
        # length, the calibration), as one line: the window would say it only at Start, under
        # a screenshot that exits 0.
        check_request(request)
    except LiveRunError as error:
        raise CommandError(str(error)) from None
    compile_model_first()  # the run's process would otherwise compile it without a word
    # The window is loaded by name: rig never imports gui (the layers), and no other command
    # pays for Qt.
    app = importlib.import_module("gui.app")
    code: int = app.run_live(
        request,
        start=args.rpm is not None or args.profile is not None,
        screenshot=Path(args.screenshot) if args.screenshot else None,
        quit_after_s=args.quit_after,
        view=args.view or LIVE_VIEWS[0],
    )
    return code


def check_replay_file(path: Path) -> None:
    """Refuse a path that is no file before any window opens (missing, or a folder);
    what is wrong with a file's content the window says, as the opener words it (File → Open
    is there to choose another). Raises CommandError."""
    if not path.exists():
        raise CommandError(f"{path}: no such file")
    if path.is_dir():
        raise CommandError(f"--replay {path} is a folder; give a recording (HDF5 or TDMS)")


def check_screenshot(path: Path, replay: str | None) -> None:
    """Refuse a screenshot that could not be written before the window runs for S seconds:
    a folder, a missing folder, a recording (never overwritten), a folder not writable. Raises
    CommandError."""
    import tempfile

    from rig.output_files import OutputFileError, check_output

    try:
        real = check_output(
            path,
            reads=[replay] if replay else [],
            force=True,
            option="--screenshot",
            force_option=None,
        )
        with tempfile.TemporaryFile(dir=real.parent):
            pass
    except OutputFileError as error:
        raise CommandError(str(error)) from None
    except OSError as error:
        raise CommandError(
            f"--screenshot {path}: cannot write in {real.parent} ({error.strerror or error})"
        ) from None


def _replay(args: argparse.Namespace, mapping: dict[str, str] | None) -> int:
    """The replay window. Its first frame needs Qt, the file and the overview, nothing of the
    live run, the rig file or the model: those load when Play is first pressed (the model is
    compiled then if it must be, said in the window). A rig file given is checked now, so that
    a bad one is one line here rather than a refusal at Play."""
    if args.config is not None:
        from rig.config import ConfigError, load_config

        try:
            load_config(Path(args.config))
        except ConfigError as error:
            raise CommandError(str(error)) from None
    app = importlib.import_module("gui.app")
    code: int = app.run_replay(
        args.replay,
        config_path=args.config,
        channel_map=mapping,
        salvage=args.salvage,
        screenshot=Path(args.screenshot) if args.screenshot else None,
        quit_after_s=args.quit_after,
    )
    return code
