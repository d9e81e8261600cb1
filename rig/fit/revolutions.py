"""Revolutions of the drum, the steady holds and the spin-up among them, and each revolution's
once-per-revolution component of every signal.

The drum angle φ(t) is the measured speed integrated (trapezoidal, as the model integrates it:
ω linear between samples). A revolution is one turn of φ. In each, every signal s is fitted as
s ≈ m + a cos φ + b sin φ by least squares over the revolution's samples (exact for any spacing
of the samples in φ, so also during a ramp), and its complex amplitude is A = a − i b
(s ≈ m + Re(A e^{iφ})).

The rig has no drum-angle reference: φ starts wherever the recording starts, and a speed
measured a little off drifts it. So a revolution's amplitudes are turned by the angle of its own
forward orbit, A_x + i A_y (the tub's whirl with the unbalance): what remains, each channel's
amplitude and its phase relative to that orbit, does not depend on where φ started, and the
measured and model revolutions compare without a phase to guess.

A hold is one of the live comparison's steady holds (``rig.analysis.holds.find_holds``, the
same rule as the session's per-hold comparison, docs/session.md) at ``min_hold_rpm`` or faster; its
first ``settle_s`` are left out (the free vibration the ramp excited), and what remains must last
``min_hold_s``.
The spin-up is the rising revolutions above ``spin_up_min_rpm`` outside the holds, in bins of
``spin_up_bin_revolutions``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from rig.analysis.holds import find_holds, steady_stretches
from rig.analysis.revolution import RevolutionFigures
from sim import RPM_PER_RAD_S

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
IntArray = npt.NDArray[np.int64]
TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class SegmentRules:
    """How holds and the spin-up are found (see the module doc)."""

    settle_s: float = 2.0
    min_hold_s: float = 1.0
    min_hold_rpm: float = 200.0
    spin_up: bool = True
    spin_up_min_rpm: float = 250.0
    spin_up_bin_revolutions: int = 8


@dataclass(frozen=True, slots=True)
class Segment:
    """Revolutions ``first``…``last`` (inclusive) of one recording, a hold or a spin-up bin."""

    kind: Literal["hold", "spin-up"]
    first: int
    last: int
    start_s: float
    end_s: float
    speed_rpm: float

    @property
    def revolutions(self) -> int:
        return self.last - self.first + 1


@dataclass(frozen=True, slots=True)
class SkippedStretch:
    """A steady stretch too short (or too slow) to be a hold, and why."""

    start_s: float
    end_s: float
    speed_rpm: float
    reason: str


def drum_phase(times_s: FloatArray, omega_rad_s: FloatArray) -> FloatArray:
    """φ(t) from 0 at the first sample: the speed integrated with ω linear between samples."""
    steps = 0.5 * (omega_rad_s[1:] + omega_rad_s[:-1]) * np.diff(times_s)
    return np.concatenate(([0.0], np.cumsum(steps)))


class Revolutions:
    """The whole revolutions of φ over a recording's samples, and the per-revolution
    least-squares basis (1, cos φ, sin φ), each sample weighted by the turn it stands for,
    shared by the measured and the model signals."""

    def __init__(self, times_s: FloatArray, omega_rad_s: FloatArray) -> None:
        phase_rad = drum_phase(times_s, omega_rad_s)
        self.phase_rad = phase_rad
        turn = np.floor(phase_rad / TWO_PI)
        starts = np.flatnonzero(np.diff(turn)) + 1
        self.bounds: IntArray = starts.astype(np.int64)  # revolution r: [bounds[r], bounds[r+1])
        self.count = max(0, self.bounds.size - 1)
        self.times_s = times_s
        if self.count == 0:
            self.start_s = np.zeros(0)
            self.end_s = np.zeros(0)
            self.rpm = np.zeros(0)
            self._inverse = np.zeros((0, 3, 3), dtype=np.float64)
            return
        b = self.bounds
        self.start_s = times_s[b[:-1]]
        self.end_s = times_s[b[1:] - 1]
        span = slice(int(b[0]), int(b[-1]))
        starts_in_span = b[:-1] - b[0]
        counts = np.diff(b).astype(np.float64)
        self.rpm = np.add.reduceat(omega_rad_s[span], starts_in_span) / counts * RPM_PER_RAD_S
        # Each sample stands for the turn of φ from half way to its previous neighbour to half
        # way to its next. A revolution integrates exactly its one turn [2πk, 2π(k+1)): its own
        # samples' shares clipped to it, plus the parts of its neighbours' shares that reach
        # into it. So higher harmonics do not leak into the first, whether the revolution
        # holds 199 samples or 201.
        middles = 0.5 * (phase_rad[1:] + phase_rad[:-1])
        below = np.concatenate(([phase_rad[0]], middles))
        above = np.concatenate((middles, [phase_rad[-1]]))
        turn_start = TWO_PI * turn[b[:-1]]
        turn_end = turn_start + TWO_PI
        own_start = (TWO_PI * turn)[span]
        self._weight = np.clip(above[span], own_start, own_start + TWO_PI) - np.clip(
            below[span], own_start, own_start + TWO_PI
        )
        self._previous = b[:-1] - 1
        self._next = b[1:]
        self._weight_previous = np.maximum(
            0.0, np.minimum(above[self._previous], turn_end) - turn_start
        )
        self._weight_next = np.maximum(0.0, turn_end - np.maximum(below[self._next], turn_start))
        self._starts = starts_in_span
        self._span = span
        self._cos_all = np.cos(phase_rad)
        self._sin_all = np.sin(phase_rad)
        c, s = self._cos_all, self._sin_all
        basis = np.stack([np.ones_like(c), c, s])  # (3, samples)
        products = np.stack([basis * basis[i] for i in range(3)])  # (3, 3, samples)
        self._inverse = np.asarray(
            np.linalg.inv(np.moveaxis(self._sums(products), -1, 0)), dtype=np.float64
        )

    def _sums(self, values: FloatArray) -> FloatArray:
        """Weighted sums of ``values`` (..., samples) over every revolution's turn: (..., R)."""
        inner = np.add.reduceat(values[..., self._span] * self._weight, self._starts, axis=-1)
        edges = (
            values[..., self._previous] * self._weight_previous
            + values[..., self._next] * self._weight_next
        )
        return np.asarray(inner + edges, dtype=np.float64)

    def amplitudes(self, values: FloatArray) -> ComplexArray:
        """(channels, revolutions) complex once-per-revolution amplitudes A = a − i b of the
        rows of ``values`` (channels × samples), by a least-squares fit of m + a cos φ + b sin φ
        over each revolution's turn; NaN for a revolution with a lost sample."""
        rows = np.atleast_2d(values)
        if self.count == 0:
            return np.zeros((rows.shape[0], 0), dtype=np.complex128)
        sums = np.stack(
            [
                self._sums(rows),
                self._sums(rows * self._cos_all),
                self._sums(rows * self._sin_all),
            ],
            -1,
        )  # (channels, revolutions, 3)
        coefficients = np.einsum("rij,crj->cri", self._inverse, sums)
        return coefficients[..., 1] - 1j * coefficients[..., 2]


def orbit_frame(amplitudes: ComplexArray, x_row: int, y_row: int) -> ComplexArray:
    """Each revolution's amplitudes turned so that its forward orbit A_x + i A_y is real."""
    forward = amplitudes[x_row] + 1j * amplitudes[y_row]
    size = np.abs(forward)
    turn = np.where(size > 0, np.conj(forward) / np.where(size > 0, size, 1.0), 1.0)
    return np.asarray(amplitudes * turn[None, :], dtype=np.complex128)


def _as_revolution_figures(revolutions: Revolutions) -> list[RevolutionFigures]:
    """The revolutions as the live comparison's revolution records (speed and time only), so
    the holds are found by the comparison's own rule."""
    b = revolutions.bounds
    times = revolutions.times_s
    blank: dict[str, Any] = dict.fromkeys(_FIGURE_FIELDS, math.nan)
    return [
        RevolutionFigures(
            number=r,
            start_index=int(b[r]),
            end_index=int(b[r + 1]),
            end_time_s=float(times[b[r + 1]]),
            duration_s=float(times[b[r + 1]] - times[b[r]]),
            speed_rpm=float(revolutions.rpm[r]),
            **blank,
        )
        for r in range(revolutions.count)
    ]


_FIGURE_FIELDS = tuple(
    f.name
    for f in dataclasses.fields(RevolutionFigures)
    if f.name
    not in ("number", "start_index", "end_index", "end_time_s", "duration_s", "speed_rpm", "forces")
)


def find_segments(
    revolutions: Revolutions, rules: SegmentRules
) -> tuple[list[Segment], list[SkippedStretch]]:
    """The holds and spin-up bins of one recording, and the steady stretches left out.

    The holds are the live comparison's (``rig.analysis.holds.find_holds``: consecutive
    revolutions within its steady-speed tolerance, a stray revolution or two not ending one, no slow
    ramp) lasting ``settle_s + min_hold_s`` at ``min_hold_rpm`` or faster; each is used from
    ``settle_s`` after its start."""
    rpm = revolutions.rpm
    segments: list[Segment] = []
    skipped: list[SkippedStretch] = []
    in_hold = np.zeros(rpm.size, dtype=bool)
    records = _as_revolution_figures(revolutions)
    starts = revolutions.start_s
    ends = np.array([r.end_time_s for r in records])
    needed = rules.settle_s + rules.min_hold_s

    def span(start_s: float, end_s: float) -> tuple[int, int]:
        first = int(np.searchsorted(starts, start_s - 1e-9))
        last = int(np.searchsorted(ends, end_s + 1e-9, side="right")) - 1
        return first, last

    for hold in find_holds(records, needed):
        first, last = span(hold.start_time_s, hold.end_time_s)
        if last < first:
            continue
        in_hold[first : last + 1] = True
        if hold.speed_rpm < rules.min_hold_rpm:
            skipped.append(
                SkippedStretch(
                    hold.start_time_s,
                    hold.end_time_s,
                    hold.speed_rpm,
                    f"at {hold.speed_rpm:.0f} rpm, below the {rules.min_hold_rpm:g} rpm a hold "
                    "needs (the dampers hold the tub: little once-per-revolution motion)",
                )
            )
            continue
        begin = int(np.searchsorted(starts, hold.start_time_s + rules.settle_s - 1e-9))
        begin = min(max(begin, first), last)
        segments.append(
            Segment(
                "hold",
                begin,
                last,
                float(starts[begin]),
                float(revolutions.end_s[last]),
                float(np.median(rpm[begin : last + 1])),
            )
        )
    for stretch in steady_stretches(records):
        first, last = stretch[0].number, stretch[-1].number
        start_s = float(starts[first])
        end_s = float(ends[last])
        length = end_s - start_s
        if in_hold[first : last + 1].any() or length < 1.0:
            continue
        in_hold[first : last + 1] = True
        speed = float(np.median(rpm[first : last + 1]))
        if speed >= rules.min_hold_rpm:
            reason = (
                f"steady for {length:.1f} s only; a hold needs {rules.settle_s:g} s to "
                f"settle and {rules.min_hold_s:g} s to compare"
            )
        else:
            reason = (
                f"at {speed:.0f} rpm, below the {rules.min_hold_rpm:g} rpm a hold needs (the "
                "dampers hold the tub: little once-per-revolution motion)"
            )
        skipped.append(SkippedStretch(start_s, end_s, speed, reason))
    if rules.spin_up and rpm.size > 1:
        rising = np.zeros(rpm.size, dtype=bool)
        rising[1:] = rpm[1:] > rpm[:-1]
        chosen = np.flatnonzero(rising & ~in_hold & (rpm >= rules.spin_up_min_rpm))
        n_bin = max(1, rules.spin_up_bin_revolutions)
        # Consecutive runs of chosen revolutions, each cut into bins.
        for run in np.split(chosen, np.flatnonzero(np.diff(chosen) > 1) + 1):
            for k in range(0, run.size - n_bin + 1, n_bin):
                lo, hi = int(run[k]), int(run[k + n_bin - 1])
                segments.append(
                    Segment(
                        "spin-up",
                        lo,
                        hi,
                        float(revolutions.start_s[lo]),
                        float(revolutions.end_s[hi]),
                        float(np.mean(rpm[lo : hi + 1])),
                    )
                )
    segments.sort(key=lambda s: s.start_s)
    return segments, skipped
