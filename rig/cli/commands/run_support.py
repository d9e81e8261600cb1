"""What `hwm acquire`, `hwm replay` and `hwm calibrate` share: loading the rig file and the
calibration as a user error (exit 2) when they are wrong, watching a run, and reporting it (a card
is opened by ``rig.session.device``)."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rig.calibration.history import Calibration, CalibrationError, CalibrationHistory
from rig.cli.commands import command_named
from rig.config import ConfigError, RigConfig, load_config
from rig.session import RunResult, Session, Snapshot
from rig.system import stop_signals
from rig.system.stop_signals import StopRequested, StopSignals
from rig.user_input import CommandError


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config", metavar="FILE", default=None, help="rig file (default: the bundled paper rig)"
    )


def add_calibration_dir_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--calibration-dir",
        metavar="DIR",
        default=None,
        help="calibration history directory (default: the rig file's, else $HWM_CALIBRATION_DIR, "
        "else the user's data folder: on Linux ~/.local/share/hwm-rig/calibration, on Windows "
        "%%LOCALAPPDATA%%\\hwm-rig\\calibration)",
    )


def config_from_args(args: argparse.Namespace) -> RigConfig:
    try:
        # A --rate replaces the file's own before the card's limits are checked.
        return load_config(args.config, sample_rate_hz=getattr(args, "rate", None))
    except ConfigError as error:
        raise CommandError(str(error)) from None


def history_for(config: RigConfig, args: argparse.Namespace) -> CalibrationHistory:
    directory = getattr(args, "calibration_dir", None)
    folder = Path(directory) if directory else config.calibration_dir()
    # A history whose last line was cut short is read without it: say so, once per read.
    return CalibrationHistory(
        folder, notify=lambda notice: print(f"hwm: note: {notice}", file=sys.stderr)
    )


def calibration_in_force(config: RigConfig, args: argparse.Namespace) -> Calibration:
    try:
        # Only this card's calibrations: a tare on the simulated card is not the real rig's zero.
        return history_for(config, args).in_force(config, getattr(args, "device", None))
    except CalibrationError as error:
        raise CommandError(str(error)) from None


# After Ctrl-C (or a termination signal) the run ends within a block and the recording's close;
# past this the CLI ends it itself (outputs safe, the run failed with the reason). A second
# interrupt shortens the wait to HURRY_TIMEOUT_S, never below what a normal stop needs: the
# recorder must be let close its file (it owns h5py; an interpreter that exits while the writer
# holds h5py's lock hangs in its finalisation, the file left open).
STOP_TIMEOUT_S = 30.0
HURRY_TIMEOUT_S = 10.0
JOIN_S = 2.0
INTERRUPT = "stopped by the operator (interrupt)"


def watch(
    session: Session,
    *,
    label: str,
    quiet: bool,
    poll_s: float = 0.25,
    stop_timeout_s: float = STOP_TIMEOUT_S,
    now: Callable[[], float] = time.monotonic,
    stops: StopSignals | None = None,
) -> None:
    """Live progress on stderr until the run ends. Ctrl-C stops the run cleanly (drained, safe
    state, recording closed, the end event "run stopped by the operator (interrupt)") and is
    re-raised once it has; a termination signal or console event
    (``rig.system.stop_signals``) does the same with its own reason and raises
    ``StopRequested``. ``session.result`` is then the partial run's.

    Nothing here waits without a limit: a session thread that stops responding is abandoned
    (``Session.abandon``: outputs safe, the run failed with the reason), as is one that does not
    end within ``stop_timeout_s`` of a stop (``HURRY_TIMEOUT_S`` of a second interrupt)."""
    stops = stops if stops is not None else stop_signals.active()
    expected = session.samples_expected
    rate = session.rate
    interactive = sys.stderr.isatty()
    last_line = -math.inf
    # The first line as soon as the run has started, not a poll later: the command should say
    # at once that it is running.
    wait_s = 0.0
    try:
        while not session.wait(wait_s):
            wait_s = poll_s
            stops.raise_if_requested()  # a console event, recorded on its own thread
            stuck = session.unresponsive()
            if stuck is not None:
                session.abandon(stuck)
                break
            if quiet:
                continue
            snap = session.snapshot()
            moment = now()
            if not interactive and moment - last_line < 2.0:
                continue
            last_line = moment
            line = progress_line(snap, expected, rate, label)
            if interactive:
                sys.stderr.write("\r" + line[:160].ljust(120))
            else:
                sys.stderr.write(line + "\n")
            sys.stderr.flush()
    except (KeyboardInterrupt, StopRequested) as stop:
        reason = stop.reason if isinstance(stop, StopRequested) else INTERRUPT
        _stop_and_wait(session, reason, stops, poll_s, stop_timeout_s, now)
        if interactive and not quiet:
            sys.stderr.write("\n")
        raise
    if not quiet:  # the end of the run, also in a log (where lines come every 2 s)
        final = progress_line(session.snapshot(), expected, rate, label)
        sys.stderr.write(("\r" + final[:160] if interactive else final) + "\n")
        sys.stderr.flush()


def _stop_and_wait(
    session: Session,
    reason: str,
    stops: StopSignals,
    poll_s: float,
    timeout_s: float,
    now: Callable[[], float],
) -> None:
    """Stop the run and wait for its end: the session's own (the recording closed by its
    writer), or the CLI's within ``timeout_s``. A further Ctrl-C or signal meanwhile raises
    nothing (``StopSignals.stopping``): it shortens the wait to ``HURRY_TIMEOUT_S``."""
    hurried = False
    with stops.stopping():
        session.stop(reason)
        deadline = now() + timeout_s
        while True:
            try:
                if session.wait(poll_s):
                    return
            except (KeyboardInterrupt, StopRequested):
                # Raised before the handlers were quiet (a second Ctrl-C right after the
                # first): a hurry like any later one.
                hurried = True
            if (hurried or stops.hurried) and deadline - now() > HURRY_TIMEOUT_S:
                hurried = True
                deadline = now() + HURRY_TIMEOUT_S
                sys.stderr.write(
                    f"\nhwm: stopping: the recording is being closed (at most "
                    f"{HURRY_TIMEOUT_S:g} s more)\n"
                )
                sys.stderr.flush()
            if now() >= deadline:
                hurry = ", after a second interrupt" if hurried or stops.hurried else ""
                waited = HURRY_TIMEOUT_S if hurry else timeout_s
                session.abandon(f"{reason}; the session did not end within {waited:g} s{hurry}")
                return


def leave_now_if_abandoned(session: Session, code: int) -> int:
    """``code``, once the run's threads have ended. A run abandoned with its session thread
    still stuck (in a driver or a disk) may hold h5py's lock: the interpreter's exit would wait
    on it for ever, so the process ends here, its output flushed; the recording is left to
    ``hwm recover``."""
    # The session thread ends right after it has published the result (and closed the file).
    if session.join(JOIN_S):
        return code
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    with contextlib.suppress(Exception):
        sys.stderr.flush()
    os._exit(code)


def progress_line(snap: Snapshot, expected: int | None, rate: float, label: str) -> str:
    total = f"/{expected / rate:.1f}" if expected else ""
    parts = [
        f"{label} {snap.time_s:6.1f}{total} s",
        f"{snap.speed_rpm:5.0f} rpm ({snap.speed_source or '-'})",
    ]
    rev = snap.last_revolution
    if rev is not None:
        parts.append(
            f"x {rev.amplitude_x_measured_mm:.2f}/{rev.amplitude_x_model_mm:.2f} mm "
            f"y {rev.amplitude_y_measured_mm:.2f}/{rev.amplitude_y_model_mm:.2f} mm (meas/model)"
        )
    if snap.worst_alarm != "normal":
        parts.append(f"alarm: {snap.worst_alarm}")
    if snap.interlock_tripped:
        parts.append("INTERLOCK TRIPPED")
    if snap.samples_lost:
        parts.append(f"lost {snap.samples_lost}")
    return "  ".join(parts)


def trip_line(result: RunResult) -> str:
    """``INTERLOCK TRIPPED at 1.81 s: <rule>: CRITICAL (<quantity> = <value>, …)``, or ""."""
    if not result.trips:
        return ""
    first = result.trips[0]
    more = f" ({len(result.trips)} trips in all)" if len(result.trips) > 1 else ""
    return (
        f"INTERLOCK TRIPPED at {first.time_s:.2f} s: {first.reason}{more}; the drive was stopped "
        "(enable off, setpoint 0) and the run-down recorded"
    )


def interlock_json(result: RunResult) -> dict[str, Any] | None:
    """The interlock trips of a run, for ``--json`` (None when it never tripped)."""
    if not result.trips:
        return None
    first = result.trips[0]
    return {
        "tripped": True,
        "sample_index": first.sample_index,
        "time_s": first.time_s,
        "reason": first.reason,
        "trips": [
            {"sample_index": t.sample_index, "time_s": t.time_s, "reason": t.reason}
            for t in result.trips
        ],
    }


def result_json(
    result: RunResult, extra: dict[str, Any], *, trip_fails: bool = False
) -> dict[str, Any]:
    """The run's one JSON object: counts, amplitudes measured and modelled, the rest.

    ``trip_fails`` (``hwm acquire``): a run the interlock tripped is ``"ok": false`` with
    ``"state": "tripped"`` (it completed, recording the run-down; ``interlock`` says why)."""
    s = result.summary
    amplitudes: dict[str, Any] = {}
    if s is not None:
        amplitudes = {
            "x": {
                "measured_mm": s.amplitude_x_measured_mm,
                "model_mm": s.amplitude_x_model_mm,
                "error_pct": s.error_x_pct,
            },
            "y": {
                "measured_mm": s.amplitude_y_measured_mm,
                "model_mm": s.amplitude_y_model_mm,
                "error_pct": s.error_y_pct,
            },
        }
    ok, state = result.ok, str(result.state)
    if trip_fails and result.interlock_tripped and state == "finished":
        ok, state = False, "tripped"
    out: dict[str, Any] = {
        **extra,
        "ok": ok,
        "state": state,
        "stopped": result.stopped or None,
        "error": result.error,
        "samples_per_channel": result.samples_per_channel,
        "samples_expected": result.samples_expected,
        "samples_lost": result.samples_lost,
        "gaps": [list(g) for g in result.gaps],
        "revolutions": result.revolutions,
        "speed_sources": list(result.speed_sources),
        "amplitudes": amplitudes,
        "summary": s.as_dict() if s is not None else None,
        "holds": [h.as_dict() for h in result.holds],
        "short_holds": [h.as_dict() for h in result.short_holds],
        "alarms": [{"name": a.name, "raised": a.raised, "worst": a.worst} for a in result.alarms],
        "run_up": [point.as_dict() for point in result.run_up],
        "interlock": interlock_json(result),
        "recordings": list(result.recordings),
        "events": [
            {"sample_index": e.sample_index, "kind": e.kind, "message": e.message}
            for e in result.events
        ],
    }
    return out


def next_steps(result: RunResult) -> str:
    """What to do with the recording next (empty without one)."""
    if not result.recordings:
        return ""
    path = result.recordings[0]
    quoted = f'"{path}"' if " " in path else path
    more = f" (and {len(result.recordings) - 1} more windows)" if len(result.recordings) > 1 else ""
    steps = [f"hwm info {quoted}", f"hwm plot {quoted}"]
    if command_named("gui") is not None:
        steps.append(f"hwm gui --replay {quoted}")
    steps.append(f"hwm replay {quoted}")
    return "next: " + "  ·  ".join(steps) + more


def _hold_lines(result: RunResult) -> list[str]:
    """A table per compared hold and a line per hold too short to compare, in the order the
    run held them; a blank line before each table and before each run of short lines."""
    count = len(result.holds)
    held = [
        (h.start_time_s, True, f"hold {n} of {count}: " + h.table())
        for n, h in enumerate(result.holds, 1)
    ]
    held.extend((h.start_time_s, False, h.line()) for h in result.short_holds)
    lines: list[str] = []
    after_table = True
    for _, table, text in sorted(held, key=lambda item: item[0]):
        if table or after_table:
            lines.append("")
        lines.append(text)
        after_table = table
    return lines


def result_text(result: RunResult, header: str = "") -> str:
    """The result as text; ``header`` first when given (``hwm acquire`` prints its own before
    the run)."""
    lines = [header] if header else []
    tripped = trip_line(result)
    if result.stopped:
        lines.append(f"run {result.stopped}")
    expected = f" of {result.samples_expected}" if result.samples_expected is not None else ""
    lines.append(
        f"samples per channel: {result.samples_per_channel}{expected}, lost: "
        f"{result.samples_lost}, revolutions: {result.revolutions}, speed from: "
        f"{', '.join(result.speed_sources) or '-'}"
    )
    for path in result.recordings:
        lines.append(f"recording: {path}")
    if result.alarms:
        counts = ", ".join(
            f"{a.name} {a.raised}× (worst {a.worst.upper() if a.worst == 'critical' else a.worst})"
            for a in result.alarms
        )
        lines.append(f"alarms: {counts}")
    summary = result.summary
    lines.extend(_hold_lines(result))
    # The hold the summary is: by its number too, as two holds may be at one speed.
    which = next((i for i, h in enumerate(result.holds, 1) if h.figures == summary), None)
    if summary is not None and which is not None:
        speed = f"{summary.speed_rpm:.0f} rpm"
        lines.append("")
        lines.append(
            f"summary: the hold at {speed} (hold {which}, the one with the most revolutions)"
        )
    elif summary is not None:
        lines.append("")
        lines.append(
            "no steady hold (no speed was held for the steady window: a ramp, or a hold too "
            "short); over the last window of the longest stretch at one speed instead:"
        )
        lines.append(summary.table())
    else:
        lines.append("no steady revolutions to compare (the drum never reached a steady speed)")
    if result.run_up:
        top = max(result.run_up, key=lambda p: p.amplitude_x_measured_mm)
        lines.append(
            f"run-up: {len(result.run_up)} speeds from {result.run_up[0].speed_rpm:.0f} to "
            f"{result.run_up[-1].speed_rpm:.0f} rpm; largest x {top.amplitude_x_measured_mm:.2f} "
            f"mm measured ({top.amplitude_x_model_mm:.2f} mm model) at {top.speed_rpm:.0f} rpm "
            "(the curve: --json run_up)"
        )
    if result.error:
        lines.append("")
        lines.append(f"RUN FAILED: {result.error} (the rig was put in its safe state)")
    elif tripped:
        lines.append("")
        lines.append(tripped)
    return "\n".join(lines)
