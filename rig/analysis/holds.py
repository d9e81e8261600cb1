"""The steady holds of a run, found from its revolutions: consecutive revolutions within the
steady tolerance of their median, a stray revolution or two not ending one, no slow ramp, at
least ``HOLD_MIN_RPM`` and as long as the steady window (``find_holds``), or shorter
(``find_short_holds``). The session's table and the fit quote these holds."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from rig.analysis.revolution import RevolutionFigures
from rig.analysis.revolution_log import RevolutionColumns
from rig.analysis.summary import Summary, summary_of

FloatArray = npt.NDArray[np.float64]
# Consecutive revolutions within this fraction of the stretch's median speed are "steady".
STEADY_SPEED_TOLERANCE = 0.015

# A steady hold: at least this fast, as long as the steady window, and not a slow ramp (its
# speed's trend over the hold within the steady tolerance of its median: ``_drift_rpm``).
HOLD_MIN_RPM = 60.0
# ... and its revolutions within the steady tolerance of its median, but for as many as the
# merging of stretches lets through (two that strayed between stretches) or a tenth of them:
# the top of a slow ramp up and down has no trend, but spans the tolerance several times.
HOLD_STRAYS = 2
HOLD_STRAY_FRACTION = 0.1
# A stretch that followed a slow ramp is cut again against the median of each piece's first
# revolutions (``_anchored_pieces``).
HOLD_ANCHOR_REVOLUTIONS = 5
# A hold like that but shorter than the steady window is reported as not compared
# (``find_short_holds``) once it lasts this fraction of the window and this many revolutions.
# Measured on the simulated card: the top of a profile that ramps up to 1000 rpm and straight
# down again at 50-100 rpm/s stays within the tolerance for 0.55-0.73 s (9-12 revolutions, a
# trend of 0.4-1.3 %: no ramp by the drift rule); a hold the profile gives 1 s or more lasts
# 1.05-1.5 s on the drum. Revolutions do not tell the two apart, time does. Three revolutions at
# least: with fewer the drift rule has no revolution between its first and last third.
SHORT_HOLD_MIN_WINDOW_FRACTION = 0.5
SHORT_HOLD_MIN_REVOLUTIONS = 3


@dataclass(frozen=True, slots=True)
class Hold:
    """One steady hold of a run: ``start_time_s`` to ``end_time_s``, ``revolutions`` turns at a
    median ``speed_rpm``; ``figures`` compares its last steady window, as the run's summary."""

    speed_rpm: float
    start_time_s: float
    end_time_s: float
    revolutions: int
    figures: Summary

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s

    def as_dict(self) -> dict[str, Any]:
        """The hold (``speed_rpm``, ``start_time_s``, ``end_time_s``, ``revolutions``,
        ``duration_s``) and the summary's figures over its compared window (``window_*``)."""
        figures = self.figures.as_dict()
        out: dict[str, Any] = {
            "speed_rpm": self.speed_rpm,
            "start_time_s": self.start_time_s,
            "end_time_s": self.end_time_s,
            "duration_s": self.duration_s,
            "revolutions": self.revolutions,
            "window_start_time_s": figures.pop("start_time_s"),
            "window_end_time_s": figures.pop("end_time_s"),
            "window_revolutions": figures.pop("revolutions"),
            "window_speed_rpm": figures.pop("speed_rpm"),
        }
        out.update(figures)
        return out

    def table(self) -> str:
        return (
            f"hold at {self.speed_rpm:.0f} rpm, {self.start_time_s:.1f}–{self.end_time_s:.1f} s "
            f"({self.duration_s:.1f} s, {self.revolutions} revolutions); compared: "
            + self.figures.table()
        )


@dataclass(frozen=True, slots=True)
class ShortHold:
    """A steady hold too short to compare (``find_short_holds``): ``revolutions`` turns at a
    median ``speed_rpm`` from ``start_time_s`` to ``end_time_s``; ``reason`` says why it was not
    compared."""

    speed_rpm: float
    start_time_s: float
    end_time_s: float
    revolutions: int
    reason: str

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def line(self) -> str:
        """One line for the text result, e.g. "hold at 800 rpm, 1.5 s (t 6.1–7.6 s): not
        compared, shorter than the 2.0 s steady window"."""
        return (
            f"hold at {self.speed_rpm:.0f} rpm, {self.duration_s:.1f} s "
            f"(t {self.start_time_s:.1f}–{self.end_time_s:.1f} s): not compared, {self.reason}"
        )


def median_of(values: Sequence[float]) -> float:
    """``np.median`` of a few numbers (the same value), without numpy's overhead per call."""
    ordered = sorted(values)
    half = len(ordered) // 2
    return ordered[half] if len(ordered) % 2 else (ordered[half - 1] + ordered[half]) / 2


def steady_bounds(columns: RevolutionColumns) -> list[tuple[int, int]]:
    """``steady_stretches`` as [first, stop) index ranges."""
    speed = columns.speed.tolist()
    starts = columns.start_index.tolist()
    ends = columns.end_index.tolist()
    out: list[tuple[int, int]] = []
    first = 0
    for i in range(1, len(speed)):
        reference = median_of(speed[max(first, i - 20) : i])
        contiguous = starts[i] == ends[i - 1]
        if contiguous and abs(speed[i] - reference) <= STEADY_SPEED_TOLERANCE * reference:
            continue
        out.append((first, i))
        first = i
    if speed:
        out.append((first, len(speed)))
    return out


def steady_stretches(revolutions: Sequence[RevolutionFigures]) -> list[list[RevolutionFigures]]:
    """Consecutive revolutions at a steady speed (within the tolerance of the median of the
    stretch's last 20)."""
    return [list(revolutions[a:b]) for a, b in steady_bounds(RevolutionColumns(revolutions))]


def tail_window(revs: Sequence[RevolutionFigures], window_s: float) -> list[RevolutionFigures]:
    """The revolutions of the last ``window_s`` of ``revs`` (one steady stretch)."""
    if not revs:
        return []
    end = revs[-1].end_time_s
    return [r for r in revs if r.end_time_s - r.duration_s >= end - window_s - 1e-9]


def tail_window_of(
    columns: RevolutionColumns, a: int, b: int, window_s: float
) -> npt.NDArray[np.intp]:
    """``tail_window`` of the stretch of revolutions [a, b): their indices."""
    keep = columns.start_time[a:b] >= columns.end_time[b - 1] - window_s - 1e-9
    return a + np.flatnonzero(keep)


def _merged_bounds(columns: RevolutionColumns) -> list[tuple[int, int]]:
    """Steady stretches, with stretches at the same speed joined across up to two revolutions
    that strayed (a revolution's mean speed jitters by about a percent with the speed estimate
    and the phase lock; one that strays a little further does not end a hold)."""
    speed = columns.speed.tolist()
    out: list[list[int]] = []
    between: list[int] = []  # the revolutions that strayed, since the last stretch
    for a, b in steady_bounds(columns):
        if out and b - a <= 2 and len(between) + b - a <= 2:
            between.extend(range(a, b))
            continue
        if out:
            last_a, last_b = out[-1]
            reference = median_of(speed[max(last_a, last_b - 20) : last_b])
            here = median_of(speed[a : min(b, a + 20)])
            near = all(
                abs(speed[i] - reference) <= 3 * STEADY_SPEED_TOLERANCE * reference for i in between
            )
            if near and abs(here - reference) <= STEADY_SPEED_TOLERANCE * reference:
                out[-1][1] = b  # the revolutions between and this stretch follow it
                between = []
                continue
            out.extend([i, i + 1] for i in between)
            between = []
        out.append([a, b])
    out.extend([i, i + 1] for i in between)
    return [(a, b) for a, b in out]


def _drift_rpm(speeds: Sequence[float], times_s: Sequence[float], duration_s: float) -> float:
    """How much the speed changes over ``duration_s`` along the line through the medians of
    the first and the last third of the revolutions (speed and mid time of each): a trend a
    stray revolution does not move, as it would move a least-squares line."""
    k = max(1, len(speeds) // 3)
    dt = median_of(times_s[-k:]) - median_of(times_s[:k])
    if dt <= 0.0:
        return 0.0
    return (median_of(speeds[-k:]) - median_of(speeds[:k])) / dt * duration_s


def _strayed(speeds: Sequence[float], median: float) -> int:
    """How many of ``speeds`` lie further than the steady tolerance from ``median``."""
    band = STEADY_SPEED_TOLERANCE * median
    return sum(abs(v - median) > band for v in speeds)


def _too_spread(speeds: Sequence[float]) -> bool:
    """More revolutions than a hold lets stray lie outside the tolerance of their median."""
    allowed = max(HOLD_STRAYS, HOLD_STRAY_FRACTION * len(speeds))
    return _strayed(speeds, median_of(speeds)) > allowed


def _anchored_pieces(speed: Sequence[float], a: int, b: int) -> list[tuple[int, int]]:
    """A stretch too spread for a hold (it followed a slow ramp: its reference is the median
    of its last revolutions) cut where a revolution strays the tolerance from the median of
    its piece's first ``HOLD_ANCHOR_REVOLUTIONS``, each piece with the revolutions at its ends
    that lie outside half the tolerance of the piece's median left out: a hold the ramp led
    into is one of the pieces, and a ramp's pieces keep its trend."""
    cuts: list[tuple[int, int]] = []
    first = a
    for i in range(a + 1, b):
        anchor = median_of(speed[first : min(first + HOLD_ANCHOR_REVOLUTIONS, i)])
        if abs(speed[i] - anchor) > STEADY_SPEED_TOLERANCE * anchor:
            cuts.append((first, i))
            first = i
    cuts.append((first, b))
    out: list[tuple[int, int]] = []
    for lo, hi in cuts:
        median = median_of(speed[lo:hi])
        # Half the tolerance: the ramp's revolutions on either side of a hold it led into go,
        # and both sides alike (one side's longer tail would read as a trend).
        band = 0.5 * STEADY_SPEED_TOLERANCE * median
        while lo < hi and abs(speed[lo] - median) > band:
            lo += 1
        while hi > lo and abs(speed[hi - 1] - median) > band:
            hi -= 1
        if hi > lo:
            out.append((lo, hi))
    return out


def _hold_candidates(columns: RevolutionColumns) -> list[tuple[int, int, float]]:
    """``_merged_bounds``, with a stretch too spread for a hold cut into anchored pieces; each
    with the trend it may have, as a fraction of its speed. A slow ramp's anchored piece spans
    about the tolerance, so its trend is about the tolerance too: among them a hold is told by
    a trend within half of it (a hold's is a few tenths of a percent)."""
    speed = columns.speed.tolist()
    out: list[tuple[int, int, float]] = []
    for a, b in _merged_bounds(columns):
        if _too_spread(speed[a:b]):
            out.extend(
                (lo, hi, 0.5 * STEADY_SPEED_TOLERANCE) for lo, hi in _anchored_pieces(speed, a, b)
            )
        else:
            out.append((a, b, STEADY_SPEED_TOLERANCE))
    return out


def _held_stretches(
    columns: RevolutionColumns, min_s: float
) -> list[tuple[int, int, float, float, float]]:
    """The stretches of ``_merged_bounds`` at ``HOLD_MIN_RPM`` or faster, lasting ``min_s`` or
    more and not a slow ramp, in time order: (first, stop, median speed, start and end time)."""
    out: list[tuple[int, int, float, float, float]] = []
    for a, b, trend_allowed in _hold_candidates(columns):
        speeds = columns.speed[a:b].tolist()
        median = median_of(speeds)
        start = float(columns.start_time[a])
        end = float(columns.end_time[b - 1])
        if median < HOLD_MIN_RPM or end - start < min_s:
            continue
        # A ramp slower than a stretch's tolerance is cut into stretches that each change the
        # speed by about twice the tolerance (a stretch ends once a revolution strays the
        # tolerance from the median of the last 20): their trend, not their ends, tells them
        # from a hold, whose trend stays well within the tolerance.
        middles = (columns.start_time[a:b] + columns.end_time[a:b]) / 2
        drift = _drift_rpm(speeds, middles.tolist(), end - start)
        if abs(drift) > trend_allowed * median:
            continue
        # The top of a slow ramp up and down has no trend between its thirds, but its speed
        # spans the tolerance several times over: a hold keeps its revolutions, all but a few
        # that strayed, within the tolerance of its own median.
        if _too_spread(speeds):
            continue
        out.append((a, b, median, start, end))
    return out


def _long_enough(steady_window_s: float) -> float:
    """How long a stretch must last to be compared: the window, less the part of a revolution
    that straddles the window's start."""
    return 0.95 * steady_window_s


def find_holds(revolutions: Sequence[RevolutionFigures], steady_window_s: float) -> list[Hold]:
    """Every steady hold of a run, in time order: consecutive revolutions at one speed (within
    ``STEADY_SPEED_TOLERANCE`` of its median; up to two revolutions that strayed do not end it),
    at ``HOLD_MIN_RPM`` or faster, lasting at least ``steady_window_s`` and not a slow ramp;
    each compared over its last ``steady_window_s``. Works on any revolutions: a live run's, or
    a replay's (``Session.revolutions()``)."""
    out: list[Hold] = []
    columns = RevolutionColumns(revolutions)
    for a, b, median, start, end in _held_stretches(columns, _long_enough(steady_window_s)):
        figures = summary_of(
            revolutions, tail_window_of(columns, a, b, steady_window_s), steady_window_s
        )
        if figures is not None:
            # The hold lasted the steady window even when the revolutions of its last window
            # cover a little less of it (one that straddles the window's start is left out).
            figures = dataclasses.replace(figures, steady=True)
            out.append(Hold(median, start, end, b - a, figures))
    return out


def find_short_holds(
    revolutions: Sequence[RevolutionFigures], steady_window_s: float
) -> list[ShortHold]:
    """The holds ``find_holds`` leaves out only for being shorter than ``steady_window_s``, in
    time order: steady, at ``HOLD_MIN_RPM`` or faster, not a slow ramp, lasting at least
    ``SHORT_HOLD_MIN_WINDOW_FRACTION`` of the window and ``SHORT_HOLD_MIN_REVOLUTIONS``
    revolutions (shorter is the top of a ramp up and down as often as a hold)."""
    columns = RevolutionColumns(revolutions)
    long_enough = _long_enough(steady_window_s)
    # "2.0 s" as the rig file's window usually reads, but all of a window such as 2.25 s.
    window = (
        f"{steady_window_s:.1f}" if (steady_window_s * 10).is_integer() else f"{steady_window_s:g}"
    )
    reason = f"shorter than the {window} s steady window"
    floor = SHORT_HOLD_MIN_WINDOW_FRACTION * steady_window_s
    return [
        ShortHold(median, start, end, b - a, reason)
        for a, b, median, start, end in _held_stretches(columns, floor)
        if end - start < long_enough and b - a >= SHORT_HOLD_MIN_REVOLUTIONS
    ]


def longest_hold(holds: Sequence[Hold]) -> Hold | None:
    """The hold with the most revolutions (ties: the later): the run's summary."""
    if not holds:
        return None
    return max(reversed(holds), key=lambda h: h.revolutions)
