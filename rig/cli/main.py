"""The `hwm` command line: one parser, one sub-command per rig task."""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from rig.cli.commands import COMMANDS, command_named
from rig.cli.console_text import make_output_safe
from rig.cli.model_compile import compile_model_first
from rig.cli.support import OneLineParser
from rig.system import stop_signals
from rig.system.stop_signals import StopRequested
from rig.user_input import CommandError


class _VersionAction(argparse.Action):
    """--version, with the version looked up only when asked (importlib.metadata is not free)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> None:
        from rig import __version__

        sys.stdout.write(f"hwm-rig {__version__}\n")
        parser.exit()


class _Subcommands:
    """What a command module's ``register`` gets: argparse's sub-parsers, with each command's
    one-line help taken from ``rig.cli.commands.COMMANDS`` so that line lives in one place."""

    def __init__(self, action: Any) -> None:
        self._action = action

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        command = command_named(name)
        if command is not None:
            kwargs["help"] = command.summary
        parser: argparse.ArgumentParser = self._action.add_parser(name, **kwargs)
        return parser


def _top_parser() -> tuple[argparse.ArgumentParser, Any]:
    parser = OneLineParser(
        prog="hwm",
        description="Horizontal washing-machine vibration rig: run the rig and record it, replay "
        "a recording, and compare both with the 2-DOF friction-damper model.",
        epilog="`hwm COMMAND --help` shows what a command does, its options and their defaults.",
    )
    parser.add_argument("--version", action=_VersionAction)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    return parser, subparsers


def _parser(modules: set[str]) -> argparse.ArgumentParser:
    """The `hwm` parser with the commands of ``modules`` registered by their module and every
    other command a placeholder (its name and summary, for `hwm --help` and the list of choices)."""
    parser, subparsers = _top_parser()
    imported: set[str] = set()
    for entry in COMMANDS:
        if entry.module not in modules:
            subparsers.add_parser(entry.name, help=entry.summary, add_help=False)
        elif entry.module not in imported:
            importlib.import_module(f"rig.cli.commands.{entry.module}").register(
                _Subcommands(subparsers)
            )
            imported.add(entry.module)
    return parser


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The `hwm` parser: every command's module imported, or with ``command`` only its own."""
    if command is None:
        return _parser({entry.module for entry in COMMANDS})
    wanted = command_named(command)
    if wanted is None:
        raise ValueError(f"no command {command!r}")
    return _parser({wanted.module})


def _command_in(argv: Sequence[str]) -> str | None:
    """The command named on the line: `hwm`'s own options take no value, so it is the first
    word that is not an option. None when there is none or it is no command."""
    first = next((word for word in argv if not word.startswith("-")), None)
    return first if first is not None and command_named(first) is not None else None


def _innermost(
    parser: argparse.ArgumentParser, args: argparse.Namespace
) -> argparse.ArgumentParser:
    """The (sub-)command parser the arguments were for, so an error names ``hwm calibrate tare``,
    not ``hwm``."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            chosen = getattr(args, action.dest, None)
            if chosen in action.choices:
                return _innermost(action.choices[chosen], args)
    return parser


def _output_hint(parser: argparse.ArgumentParser, extra: Sequence[str]) -> str:
    """A stray word where a command takes its output file as an option (``--csv out.csv``
    for ``-o out.csv``): say which option names it."""
    if not any(not word.startswith("-") for word in extra):
        return ""
    for action in parser._actions:
        if "-o" in action.option_strings:
            name = "/".join(action.option_strings)
            return f"; an output file is given with {name} {action.metavar or 'FILE'}"
    return ""


# What numpy says as it meets NaN or an infinity in the data (and nothing else: any other warning
# still shows, and fails the tests).
_NUMPY_ON_NAN = (
    r"(invalid value|divide by zero|overflow|underflow) encountered|Mean of empty slice|"
    r"All-NaN (slice|axis) encountered|Degrees of freedom <= 0"
)


def main(argv: Sequence[str] | None = None) -> int:
    make_output_safe()  # a cp1252 console redirected to a file must not crash on "θ"
    words = list(sys.argv[1:] if argv is None else argv)
    command = _command_in(words)
    # With no command named, a parser of placeholders is enough: it prints the help, the
    # version or the error, and imports no command module.
    parser = build_parser(command) if command is not None else _parser(set())
    args, extra = parser.parse_known_args(words)
    if extra:
        command_parser = _innermost(parser, args)
        hint = _output_hint(command_parser, extra)
        command_parser.error(f"unrecognized arguments: {' '.join(extra)}{hint}")
    entry = command_named(args.command)
    try:
        # SIGTERM, SIGHUP, Ctrl-Break, the console closing: a run ends as by Stop, exit 1.
        with stop_signals.installed(), warnings.catch_warnings():
            # What numpy says of a NaN or an infinity in a user's data (an all-NaN channel, an
            # inf reading) is no message for the user: the figures it concerns show as NaN or
            # empty, which is what the data holds. Every thread of the command is covered.
            warnings.filterwarnings("ignore", _NUMPY_ON_NAN, RuntimeWarning)
            if entry is not None and entry.runs_model:
                compile_model_first()
            code = args.handler(args)
    except StopRequested as stop:
        print(f"hwm {args.command}: {stop.reason}", file=sys.stderr)
        return stop.exit_code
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
    except OSError as error:
        # A name the filesystem refuses, wherever a command opens it: the user's to fix.
        if error.errno != errno.ENAMETOOLONG:
            raise
        name = str(error.filename or "")
        short = name if len(name) <= 80 else f"{name[:40]}…{name[-30:]}"
        print(
            f"hwm {args.command}: error: {short}: the file name is too long for the filesystem",
            file=sys.stderr,
        )
        return 2
    except ValueError as error:
        if "embedded null" not in str(error):
            raise
        print(
            f"hwm {args.command}: error: a file name cannot contain a NUL character",
            file=sys.stderr,
        )
        return 2
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
