"""What each field of a recording's layout may hold (docs/recording-format.md is the contract),
checked once, when the reader opens a file.

A file is data from outside: a script, another program or a damaged disk may have written any
value into any attribute or table. Each check here takes one field as stored and returns it as the
reader uses it, or raises ``LayoutProblem`` naming the field and what it may hold, so no absurd
value (a rate of 1e-300 S/s, an event 4.6e14 s into a 4 s file, a garbage start time) reaches
the replay, the figures or the exports.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
import numpy.typing as npt

from recordings.damaged import Expected

# The rates a recording may have: the USB-6251 samples at up to 1.25 MS/s; a file at more than
# 10 MS/s, or at less than one sample in 1000 s, was not written by a card (and its durations,
# sample counts and replay pacing overflow or never end).
MIN_SAMPLE_RATE_HZ = 1e-3
MAX_SAMPLE_RATE_HZ = 1e7
# The largest sample index a file may name: well within 64-bit arithmetic on indices (an index
# times a few channels, plus a block) and more samples than any disk holds.
MAX_SAMPLE_INDEX = 2**62

# A channel or a model trace: the readings as stored, float32 (docs/recording-format.md); an
# integer dataset there is not a recording's (and NaN, the mark of a lost sample, has no integer).
READINGS = Expected("a 1-D dataset of floating-point readings", 1, "f")

_NAME = re.compile(r"^[^/\x00]+$")  # a dataset name within its group: no '/', no NUL


class LayoutProblem(ValueError):
    """One field of the file is not what the format says; ``field`` names it (an attribute or a
    dataset path) and the message says what it holds and what it may hold."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field} {problem}")
        self.field = field
        self.problem = problem


def readable_text(value: object) -> str:
    """An attribute's text as readable text: bytes that are not UTF-8 (which h5py hands back as
    a str holding lone surrogates, which no file or console can take) shown as U+FFFD."""
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    text = str(value)
    if any("\ud800" <= c <= "\udfff" for c in text):
        try:
            raw = text.encode("utf-8", "surrogateescape")
        except UnicodeEncodeError:  # a surrogate that stands for no byte
            raw = text.encode("utf-8", "surrogatepass")
        return raw.decode("utf-8", errors="replace")
    return text


def _shown(value: object) -> str:
    text = repr(value.item() if isinstance(value, np.generic) else value)
    return text if len(text) <= 60 else f"{text[:40]}…{text[-12:]}"


def _scalar(value: object, field: str) -> object:
    """A stored attribute as one value: a 1-element array (as MATLAB writes) is its element."""
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise LayoutProblem(field, f"holds {value.size} values, not one")
        value = value.reshape(-1)[0]
    return value


def _number(value: object, field: str) -> float:
    value = _scalar(value, field)
    if isinstance(value, bytes | str) or not isinstance(value, int | float | np.number):
        raise LayoutProblem(field, f"is {_shown(value)}, not a number")
    if isinstance(value, np.complexfloating | complex):
        raise LayoutProblem(field, f"is {_shown(value)}, not a real number")
    return float(value)


def sample_rate(value: object) -> float:
    field = "root attribute sample_rate_hz"
    rate = _number(value, field)
    if not (math.isfinite(rate) and MIN_SAMPLE_RATE_HZ <= rate <= MAX_SAMPLE_RATE_HZ):
        raise LayoutProblem(
            field,
            f"is {rate:g}, not a rate from {MIN_SAMPLE_RATE_HZ:g} to {MAX_SAMPLE_RATE_HZ:g} S/s",
        )
    return rate


def first_sample_index(value: object) -> int:
    field = "root attribute first_sample_index"
    number = _number(value, field)
    if not (math.isfinite(number) and number == int(number) and 0 <= number <= MAX_SAMPLE_INDEX):
        raise LayoutProblem(field, f"is {_shown(value)}, not a whole number from 0 to 2**62")
    return int(number)


def start_time(value: object) -> str:
    """The ISO 8601 start time, as stored (``...Z``, or with an offset)."""
    field = "root attribute start_time_utc"
    text = readable_text(_scalar(value, field)).strip()
    try:
        datetime.fromisoformat(text)
    except ValueError:
        raise LayoutProblem(
            field, f"is {_shown(text)}, not an ISO 8601 time (2026-12-14T17:17:45.882727Z)"
        ) from None
    return text


def name_list(value: object, field: str, *, allow_empty: bool) -> tuple[str, ...]:
    """A JSON list of distinct dataset names (``channel_names``, ``sim_trace_names``)."""
    text = readable_text(_scalar(value, field))
    try:
        names = json.loads(text)
    except (ValueError, RecursionError):
        raise LayoutProblem(field, f"is {_shown(text)}, not a JSON list of names") from None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise LayoutProblem(field, f"is {_shown(text)}, not a JSON list of names")
    if not names and not allow_empty:
        raise LayoutProblem(field, "is an empty list: a recording has at least one channel")
    bad = [n for n in names if not _NAME.match(n) or n in (".", "..")]
    if bad:
        raise LayoutProblem(field, f"names {_shown(bad[0])}, which is no dataset name")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise LayoutProblem(field, f"names {_shown(twice[0])} twice")
    return tuple(names)


def flag(value: object, field: str) -> bool:
    number = _number(value, field)
    if number not in (0.0, 1.0):
        raise LayoutProblem(field, f"is {_shown(value)}, not 0 or 1")
    return bool(number)


def finite_number(value: object, field: str, *, nan_allowed: bool = False) -> float:
    number = _number(value, field)
    if not math.isfinite(number) and not (nan_allowed and math.isnan(number)):
        allowed = "a finite number (or NaN)" if nan_allowed else "a finite number"
        raise LayoutProblem(field, f"is {number:g}, not {allowed}")
    return number


def text(value: object, field: str) -> str:
    value = _scalar(value, field)
    if not isinstance(value, str | bytes):
        raise LayoutProblem(field, f"is {_shown(value)}, not text")
    return readable_text(value)


def test_property(value: object, field: str) -> str | float:
    """A ``test.<property>``: text, or a finite number."""
    value = _scalar(value, field)
    if isinstance(value, str | bytes):
        return readable_text(value)
    return finite_number(value, field)


@dataclass(frozen=True, slots=True)
class SamplesSpan:
    """What a table row may point at: samples ``[0, n_samples]`` of the recording (the end
    itself included: an event or a gap at the very end)."""

    n_samples: int

    def outside(self, index: int) -> bool:
        return not 0 <= index <= self.n_samples


def event_rows(indices: npt.NDArray[Any], span: SamplesSpan | None) -> None:
    """``/events/sample_index``: each within the recording (``span``; None: only not negative,
    for a file still written, whose events may run ahead of its flushed samples)."""
    field = "/events/sample_index"
    for row, index in enumerate(indices):
        index = int(index)
        if index < 0 or index > MAX_SAMPLE_INDEX or (span is not None and span.outside(index)):
            limit = f"0 to {span.n_samples}" if span is not None else "0 or more"
            raise LayoutProblem(
                field, f"row {row} is {index}, not a sample of the recording ({limit})"
            )


def gap_rows(first: npt.NDArray[Any], count: npt.NDArray[Any], span: SamplesSpan | None) -> None:
    """``/gaps``: each gap starts within the recording (a gap may lie at its very end, samples
    lost after the last block), counts at least one sample, and no two gaps overlap."""
    rows = sorted(zip((int(a) for a in first), (int(c) for c in count), strict=True))
    previous_end = 0
    for row, (start, lost) in enumerate(rows):
        if start < 0 or start > MAX_SAMPLE_INDEX or (span is not None and span.outside(start)):
            limit = f"0 to {span.n_samples}" if span is not None else "0 or more"
            raise LayoutProblem(
                "/gaps/first_index", f"has {start}, not a sample of the recording ({limit})"
            )
        if not 0 < lost <= MAX_SAMPLE_INDEX:
            raise LayoutProblem(
                "/gaps/count", f"has {lost} for the gap at {start}, not a count of 1 or more"
            )
        if row and start < previous_end:
            raise LayoutProblem(
                "/gaps",
                f"has gaps that overlap (one ends at {previous_end}, one starts at {start})",
            )
        previous_end = start + lost


def longer_traces(lengths: Sequence[tuple[str, int]], n_samples: int) -> list[tuple[str, int]]:
    """The model traces longer than the channels: a trace is the model beside the samples, so a
    closed file's traces end where its channels do, or before."""
    return [(name, rows) for name, rows in lengths if rows > n_samples]


__all__ = [
    "MAX_SAMPLE_INDEX",
    "MAX_SAMPLE_RATE_HZ",
    "MIN_SAMPLE_RATE_HZ",
    "READINGS",
    "LayoutProblem",
    "SamplesSpan",
    "event_rows",
    "finite_number",
    "first_sample_index",
    "flag",
    "gap_rows",
    "longer_traces",
    "name_list",
    "readable_text",
    "sample_rate",
    "start_time",
    "test_property",
    "text",
]
