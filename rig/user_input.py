"""What a user gives the program, read at its root: ``CommandError``, the one error type for a
user's mistake or an expected failure (one line, exit 2, at whichever layer it is found), and the
one parser of numbers for options and fields (finite, within limits, lists as ``600,800`` or
``10:45:5``). It imports nothing of the project, so the session, the live process and the
configuration raise and parse as the CLI does without importing it."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any


class CommandError(Exception):
    """A user mistake or an expected failure: reported as one clear line and exit code 2.

    Command modules convert their layer's own errors (bad parameter, bad file, bad configuration)
    into this, so the user never sees a traceback for something they can fix.
    """

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.message = message
        self.exit_code = exit_code


# -- numbers -------------------------------------------------------------------------------

# The largest count of values a list option (``--rpm 0:5000:1``) may expand to: more is a typo in
# a step, and it is refused before the list is built.
MAX_LIST_VALUES = 100_000

# The largest magnitude any number from a user may have, whatever it measures: no time, speed,
# rate, force or stiffness of the rig comes near it, and within it the products the commands form
# (seconds × samples per second, a count of samples) stay exact 64-bit integers. Larger is a typo
# (``--seconds 1e308`` overflowed to infinity on the way to a count of samples).
MAX_MAGNITUDE = 1e12


def number(
    text: str,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
    integer: bool = False,
    unit: str = "",
    why: str = "",
) -> float:
    """An option's number: finite, within the limits (``above``: strictly), whole if
    ``integer``; an ``argparse.ArgumentTypeError`` naming the value and the rule otherwise (argparse
    prefixes the option).

    Every number a user gives (options, profile rows) passes here, and none beyond
    ``MAX_MAGNITUDE`` either way passes, whatever the limits the caller sets."""
    given = text.strip()
    try:
        if not given.isascii():
            # Python reads other scripts' digits ("١٢" is 12); a rig file (TOML) does not, and
            # one number reads the same wherever it is written.
            raise ValueError(given)
        value = float(int(given)) if integer else float(given)
    except ValueError:
        kind = "a whole number" if integer else "a number"
        raise argparse.ArgumentTypeError(f"{short_text(text)!r} is not {kind}") from None
    except OverflowError:  # int() of a huge whole number does not fit a float
        value = math.inf
    suffix = f" {unit}" if unit else ""
    reason = f" ({why})" if why else ""
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{short_text(given)}: must be a finite number")
    if above is not None and not value > above:
        raise argparse.ArgumentTypeError(f"{given}: must be > {above:g}{suffix}{reason}")
    if minimum is not None and value < minimum:
        raise argparse.ArgumentTypeError(f"{given}: must be >= {minimum:g}{suffix}{reason}")
    if maximum is not None and value > maximum:
        raise argparse.ArgumentTypeError(f"{given}: must be <= {maximum:g}{suffix}{reason}")
    if abs(value) > MAX_MAGNITUDE:
        raise argparse.ArgumentTypeError(
            f"{short_text(given)}: must be within ±{MAX_MAGNITUDE:g}{suffix} (no quantity of the "
            "rig is larger)"
        )
    return value


def short_text(text: str) -> str:
    """A user's word as a message quotes it: cut in the middle when it is long."""
    return text if len(text) <= 40 else f"{text[:20]}…{text[-10:]}"


def number_type(**limits: Any) -> Callable[[str], float]:
    """``type=`` for argparse: ``number`` with these limits."""

    def parse(text: str) -> float:
        return number(text, **limits)

    parse.__name__ = "number"  # argparse names the type in some messages
    return parse


def whole_number_type(**limits: Any) -> Callable[[str], int]:
    """``type=`` for argparse: a whole number with these limits."""

    def parse(text: str) -> int:
        return int(number(text, integer=True, **limits))

    parse.__name__ = "whole number"
    return parse


def number_list(text: str, **limits: Any) -> list[float]:
    """``600,800`` → [600, 800]; ``10:45:5`` → 10, 15, …, 45 (the end included); each value
    within ``limits`` (as ``number``), at most ``MAX_LIST_VALUES`` values."""
    values: list[float] = []
    for part in text.split(","):
        part = part.strip()
        if ":" not in part:
            values.append(number(part, **limits))
            continue
        pieces = part.split(":")
        if len(pieces) != 3:
            raise argparse.ArgumentTypeError(
                f"{part!r}: expected START:STOP:STEP (e.g. 10:45:5) or numbers separated by commas"
            )
        start, stop = number(pieces[0], **limits), number(pieces[1], **limits)
        step = number(pieces[2], above=0.0)
        if stop < start:
            raise argparse.ArgumentTypeError(f"{part!r}: STOP must not be below START")
        steps = (stop - start) / step  # may be inf: checked before it becomes a count
        if not steps + 1 + len(values) <= MAX_LIST_VALUES:
            raise argparse.ArgumentTypeError(
                f"{part!r}: more than {MAX_LIST_VALUES:,} values (check the step)"
            )
        count = math.floor(steps + 1e-9) + 1
        values.extend(start + i * step for i in range(count))
    return values


def number_list_type(**limits: Any) -> Callable[[str], list[float]]:
    def parse(text: str) -> list[float]:
        return number_list(text, **limits)

    parse.__name__ = "list of numbers"
    return parse
