"""What every `hwm` sub-command shares: the parser whose errors are one line, NAME=VALUE pairs
for options, and JSON output. The user-error type and the parser of numbers are below the CLI,
in ``rig.user_input``, so that the layers under it raise and parse the same way."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, NoReturn

from rig.user_input import CommandError


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a mistake on the command line is one line (no usage block) that points to
    ``--help``; exit 2 as argparse's own."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


# -- NAME=VALUE pairs -------------------------------------------------------------------------


def name_value(text: str, value_name: str, example: str) -> tuple[str, str]:
    """``NAME=VALUE`` → (name, value), both non-empty; the message shows ``example``."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME={value_name}, e.g. {example}")
    return name.strip(), value.strip()


def channel_map(text: str) -> tuple[str, str]:
    """``--map NAME=TDMS_CHANNEL``: which channel of a TDMS file (``Channel`` or
    ``Group/Channel``) is the rig's channel NAME."""
    return name_value(text, "TDMS_CHANNEL", "lvdt_x=Dev1_ai0 or lvdt_x=Group/Dev1_ai0")


def add_channel_map_argument(
    parser: argparse.ArgumentParser,
    *,
    metavar: str = "NAME=CHANNEL",
    help: str = "TDMS: which TDMS channel holds rig channel NAME (repeat)",
) -> None:
    """``--map NAME=TDMS_CHANNEL``, repeated (``channel_map`` each; ``channel_map_dict`` of the
    list), for the commands that read a TDMS file."""
    parser.add_argument(
        "--map", type=channel_map, action="append", default=None, metavar=metavar, help=help
    )


def channel_map_dict(pairs: list[tuple[str, str]] | None) -> dict[str, str] | None:
    """The ``--map`` options as one mapping; a rig channel named twice is a mistake."""
    if not pairs:
        return None
    mapping: dict[str, str] = {}
    for name, channel in pairs:
        if name in mapping and mapping[name] != channel:
            raise CommandError(
                f"--map {name}={channel}: {name} is already mapped to {mapping[name]!r}"
            )
        mapping[name] = channel
    return mapping


# -- output -----------------------------------------------------------------------------------


def _json_safe(value: Any) -> Any:
    """Replace non-finite floats by None: strict JSON has no NaN or Infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return _json_safe(value.item())
    return value


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout, strict (no NaN), for scripts that parse it."""
    sys.stdout.write(json.dumps(_json_safe(obj), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()
