"""`hwm recover`: a recording whose writer never closed it, made readable by every HDF5 tool."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from recordings import Recording, RecordingFormatError
from recordings.damaged import clear_status_flags
from recordings.recover import FileState, Recovered, file_state, write_recovered_copy
from rig.cli.support import print_json
from rig.output_files import OutputFileError, output_path
from rig.user_input import CommandError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "recover",
        help="make a recording whose writer was killed readable by every HDF5 tool",
        description="Check what a recording left open by a killed writer holds and write a "
        "closed, complete copy (FILE-recovered.h5 beside it, or -o OUT), which h5py, MATLAB, "
        "HDFView and h5dump open; or, with --in-place, clear its HDF5 status flags as "
        "`h5clear -s` does. The original is never changed without --in-place.",
    )
    p.add_argument("file", metavar="FILE")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "-o", "--out", metavar="OUT", help="the copy to write (default: FILE-recovered.h5)"
    )
    where.add_argument(
        "--in-place",
        action="store_true",
        help="clear FILE's status flags instead of writing a copy (it stays marked not complete)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def _open(path: str) -> Recording:
    try:
        # Salvage: a killed file may also be cut short (its disk filled) or have channels of
        # different lengths; the copy keeps what every channel has, as a reader sees it.
        return Recording.open(path, salvage=True)
    except (RecordingFormatError, ValueError) as error:
        raise CommandError(str(error)) from None
    except OSError as error:
        raise CommandError(f"{path}: {error}") from None


def _holds(recording: Recording) -> dict[str, Any]:
    return {
        "samples": recording.n_samples,
        "duration_s": recording.duration_s,
        "channels": list(recording.channel_names),
        "sim_traces": list(recording.sim_trace_names),
        "events": len(recording.events),
        "gaps": len(recording.gaps),
        "notices": list(recording.notices),
    }


def run(args: argparse.Namespace) -> int:
    source = Path(args.file)
    recording = _open(args.file)
    try:
        state = file_state(recording)
        holds = _holds(recording)
        truncated = recording.truncated
        _refuse_live(source, state)
        if state.complete and not state.marked_open and not truncated and not holds["notices"]:
            return _report(args, source, state, holds, "nothing to recover", None, None)
        if args.in_place:
            recording.close()
            try:
                clear_status_flags(source)
            except RecordingFormatError as error:
                raise CommandError(
                    f"{error}; write a recovered copy instead: hwm recover {source}"
                ) from None
            except OSError as error:
                raise CommandError(f"{source}: cannot clear its flags: {error}") from None
            return _report(args, source, state, holds, "flags cleared", None, None)
        target = Path(args.out) if args.out else source.with_name(f"{source.stem}-recovered.h5")
        try:
            with output_path(
                target, reads=[source], option="-o" if args.out else "", force_option=None
            ) as part:
                copied = write_recovered_copy(recording, part)
                _check_copy(part, copied)
        except OutputFileError as error:
            raise CommandError(str(error)) from None
        except RecordingFormatError as error:
            raise CommandError(str(error)) from None
        except OSError as error:
            raise CommandError(f"cannot write {target}: {error}") from None
        return _report(args, source, state, holds, "copied", target, copied)
    finally:
        recording.close()


def _refuse_live(source: Path, state: FileState) -> None:
    if state.writer_pids:
        pids = ", ".join(str(p) for p in state.writer_pids)
        raise CommandError(
            f"{source} is being written (process {pids} has it open): recover it once that run "
            "has ended"
        )


def _check_copy(path: Path, copied: Recovered) -> None:
    """The copy must open as a closed, complete recording with what was copied."""
    with Recording.open(path) as check:
        if not check.complete or check.n_samples != copied.samples or check.live:
            raise RecordingFormatError(
                f"the copy does not read back whole ({check.n_samples} of {copied.samples} "
                "samples); the original is unchanged"
            )


def _report(
    args: argparse.Namespace,
    source: Path,
    state: FileState,
    holds: dict[str, Any],
    action: str,
    target: Path | None,
    copied: Recovered | None,
) -> int:
    if args.json:
        print_json(
            {
                "file": str(source),
                "state": state.describe(source),
                "killed": state.killed,
                "complete": state.complete,
                "holds": holds,
                "action": action,
                "out": str(target) if target else None,
                "left_out": dict(copied.left_out) if copied else {},
                "not_saved": dict(copied.not_saved) if copied else {},
            }
        )
        return 0
    out = sys.stdout
    n, seconds = holds["samples"], holds["duration_s"]
    out.write(f"{source}: {state.describe(source).split(':')[0]}\n")
    out.write(
        f"  holds       {n} samples a channel ({seconds:.3f} s), {len(holds['channels'])} "
        f"channels, {len(holds['sim_traces'])} model traces, {holds['events']} events, "
        f"{holds['gaps']} gaps\n"
    )
    for notice in holds["notices"]:
        out.write(f"  NOTE        {notice}\n")
    if action == "nothing to recover":
        out.write("  nothing to recover: it is closed and complete\n")
    elif action == "flags cleared":
        out.write(
            "  cleared its HDF5 status flags in place: every HDF5 tool opens it now (it stays "
            "marked not complete: /complete = 0)\n"
        )
    elif copied is not None and target is not None:
        for name, rows in copied.left_out.items():
            out.write(f"  left out    {rows} rows of {name} past what every channel has\n")
        for name, why in copied.not_saved.items():
            out.write(f"  not saved   {name}: {why}\n")
        out.write(f"  wrote       {target}: closed and complete, opens with any HDF5 tool\n")
    return 0
