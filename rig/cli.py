"""The `hwm` command line: one parser, one sub-command per rig task."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from rig.cli_support import CommandError
from rig.commands import COMMAND_MODULES


def build_parser() -> argparse.ArgumentParser:
    from rig import __version__

    parser = argparse.ArgumentParser(
        prog="hwm",
        description="Horizontal washing-machine vibration rig: acquire, record, replay and compare "
        "with the 2-DOF friction-damper model.",
    )
    parser.add_argument("--version", action="version", version=f"hwm-rig {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"rig.commands.{name}")
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.handler(args)
    except CommandError as error:
        print(f"hwm {args.command}: error: {error.message}", file=sys.stderr)
        return error.exit_code
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: not an error of ours, and no traceback.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print(f"hwm {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
