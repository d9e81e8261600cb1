"""What a run's figures share (``rig.figures.run_figures`` lists them): the figure and its axes
in the shared style, a title naming the file and the window (and SIMULATED), the measured/model
legend pair, min/max bands for a long trace, and the hold a figure is drawn from."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rig.figures.style import SIMULATED_COLOUR, SIMULATED_LABEL, style, window_title
from rig.replay.capture import ReplayedRun, SteadyHold, Stretch

FloatArray = npt.NDArray[Any]

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


# Time series with more points than this are drawn as a min/max band per column; a column spans
# at least ENVELOPE_MIN_S, a few revolutions in spin, so the band is the vibration's envelope
# rather than an aliased picture of single revolutions.
MAX_LINE_POINTS = 20_000
BAND_COLUMNS = 1500
ENVELOPE_MIN_S = 0.25
ORBIT_REVOLUTIONS = 1
LOADCELL_REVOLUTIONS = 3
MAX_ORBIT_PANELS = 8
MIN_SPECTRUM_BINS = 8  # frequency bins in the band a spectrum shows, at least
SPEED_MIN_SPAN_RPM = 20.0
MAIN_HOLD_SHARE = 0.9
DPI = 110


def new_figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    # No layout engine: constrained layout draws the whole figure once more to measure it, a
    # third of the figures' time. The figures' margins are fixed instead (``axes_grid``).
    return Figure(figsize=(width, height), dpi=DPI)


def axes_grid(
    fig: Figure,
    rows: int,
    columns: int,
    *,
    left: float = 0.85,
    right: float = 1.75,
    top: float = 0.75,
    bottom: float = 0.55,
    hgap: float = 0.15,
    wgap: float = 0.2,
    **subplots: Any,
) -> Any:
    """``fig.subplots`` with margins and gaps in inches: room for the tick labels and the
    axis label on the left, the legends outside on the right, the two-line title above."""
    width, height = fig.get_size_inches()
    cell_h = (height - top - bottom - (rows - 1) * hgap) / rows
    cell_w = (width - left - right - (columns - 1) * wgap) / columns
    grid = {
        "left": left / width,
        "right": 1.0 - right / width,
        "top": 1.0 - top / height,
        "bottom": bottom / height,
        "hspace": hgap / cell_h,
        "wspace": wgap / cell_w,
    }
    return fig.subplots(rows, columns, gridspec_kw=grid, **subplots)


def title(fig: Figure, run: ReplayedRun, what: str, span: tuple[float, float]) -> None:
    fig.suptitle(f"{what}\n{window_title(run.file, span[0], span[1], False)}", fontsize=11)
    if run.simulated:
        fig.text(
            0.995,
            0.995,
            SIMULATED_LABEL,
            ha="right",
            va="top",
            color="white",
            fontsize=10,
            fontweight="bold",
            bbox={"facecolor": SIMULATED_COLOUR, "edgecolor": "none", "pad": 3},
        )


def legend_pair(ax: Axes, kind: Any, label: str) -> None:
    """A two-entry legend: the measured and the model line of one hue."""
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], **style(kind, "measured").matplotlib),
        Line2D([], [], **style(kind, "model").matplotlib),
    ]
    ax.legend(
        handles,
        [f"{label} measured", f"{label} model"],
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        fontsize=8,
    )


def bands(
    times: FloatArray, lows: FloatArray, highs: FloatArray, per: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(column middle times, min, max) over columns of ``per`` consecutive values."""
    n = lows.shape[0]
    per = max(1, per)
    whole = (n // per) * per
    shape = (-1, per)
    lo = np.fmin.reduce(lows[:whole].reshape(shape), axis=1)
    hi = np.fmax.reduce(highs[:whole].reshape(shape), axis=1)
    t = times[:whole].reshape(shape).mean(axis=1)
    if whole < n:
        lo = np.append(lo, np.fmin.reduce(lows[whole:]))
        hi = np.append(hi, np.fmax.reduce(highs[whole:]))
        t = np.append(t, times[whole:].mean())
    return t, lo, hi


def speed_line(t: FloatArray, lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A speed drawn from its min/max columns as one line through both extremes of every
    column, the first in time first: a speed changes slowly, so a column on a rising stretch
    reaches its minimum before its maximum. A ramp stays a ramp and reaches its ends (the
    columns' middles started an hour's run-up at 400 rpm); a steady column is flat."""
    if t.shape[0] < 2:
        return t, 0.5 * (lo + hi)
    quarter = 0.25 * float(np.median(np.diff(t)))
    rising = np.gradient(0.5 * (lo + hi)) >= 0
    xs = np.column_stack((t - quarter, t + quarter)).ravel()
    ys = np.column_stack((np.where(rising, lo, hi), np.where(rising, hi, lo))).ravel()
    return xs, ys


class Series:
    """One row over the figure's window: full resolution when captured, else the envelope."""

    def __init__(self, run: ReplayedRun) -> None:
        self.run = run
        self.start, self.end = run.window_s
        window = run.window
        self.full = window is not None
        if window is not None:
            self._times = window.times_s()
            self._data = window.data
        else:
            env = run.envelope
            t = env.times_s()
            keep = (t >= self.start) & (t < self.end)
            self._times = t[keep]
            self._min = env.min[:, keep]
            self._max = env.max[:, keep]
            self._position = env.position

    @property
    def as_lines(self) -> bool:
        return self.full and self._times.shape[0] <= MAX_LINE_POINTS

    def _per_column(self, step_s: float) -> int:
        span = max(self.end - self.start, 1e-9)
        return max(1, math.ceil(max(span / BAND_COLUMNS, ENVELOPE_MIN_S) / step_s))

    def draw(self, ax: Axes, row: int, kind: Any, role: str) -> None:
        line = style(kind, "model" if role == "model" else "measured", 0).matplotlib
        if self.full:
            values = self._data[row].astype(np.float64)
            if self.as_lines:
                ax.plot(self._times, values, **line)
                return
            per = self._per_column(1.0 / self.run.sample_rate_hz)
            t, lo, hi = bands(self._times, values, values, per)
        else:
            env = self.run.envelope
            per = self._per_column(env.samples_per_bin / env.sample_rate_hz)
            at = self._position(row)
            t, lo, hi = bands(self._times, self._min[at], self._max[at], per)
        if kind in ("speed", "setpoint"):
            ax.plot(*speed_line(t, lo, hi), **line)
        elif role == "model":
            ax.plot(t, lo, **line)
            ax.plot(t, hi, **line)
        else:
            ax.fill_between(t, lo, hi, color=line["color"], alpha=0.35, linewidth=0)
            ax.plot(t, lo, **{**line, "linewidth": 0.6})
            ax.plot(t, hi, **{**line, "linewidth": 0.6})


def envelope_note(series: Series) -> str:
    if series.as_lines:
        return ""
    return " (the envelope: min/max per column; a window under 2 s shows the waveform)"


def revolution_span(hold_tail: Stretch, run: ReplayedRun, rpm: float, revs: int) -> slice:
    """The last ``revs`` revolutions of a hold's captured tail."""
    per_rev = 60.0 / max(rpm, 1e-9) * run.sample_rate_hz
    n = hold_tail.n_samples
    return slice(max(0, n - round(revs * per_rev)), n)


def hold_data(run: ReplayedRun, hold: SteadyHold) -> Stretch:
    """What is drawn of a hold: its part inside the requested window when that was captured at
    full resolution, else its captured tail (its last seconds)."""
    window = run.window
    if window is not None:
        rate = run.sample_rate_hz
        a = max(round(hold.start_s * rate), window.first_index)
        b = min(round(hold.end_s * rate), window.first_index + window.n_samples)
        if b - a >= 16:
            part = window.data[:, a - window.first_index : b - window.first_index]
            return Stretch(a, rate, part)
    return hold.tail


def holds_in_window(run: ReplayedRun) -> list[SteadyHold]:
    start, end = run.window_s
    return [h for h in run.holds if h.end_s > start and h.start_s < end]


def main_hold(run: ReplayedRun) -> SteadyHold | None:
    """The test's speed, usually: the longest steady hold in the window, or the fastest of
    those about as long (``MAIN_HOLD_SHARE`` of the longest; a run-up in equal steps is
    shown at its top speed, not its first step)."""
    holds = holds_in_window(run)
    if not holds:
        return None
    longest = max(h.end_s - h.start_s for h in holds)
    return max(
        (h for h in holds if h.end_s - h.start_s >= MAIN_HOLD_SHARE * longest),
        key=lambda h: h.rpm,
    )


def short_stretch(run: ReplayedRun, revolutions: int) -> tuple[Stretch, slice, str] | None:
    """What to draw waveforms from: the window when short, else the main hold's last
    revolutions."""
    window = run.window
    if window is not None and window.n_samples <= 2.0 * run.sample_rate_hz:
        return window, slice(0, window.n_samples), "the window"
    hold = main_hold(run)
    if hold is None:
        if window is not None:
            n = min(window.n_samples, round(2.0 * run.sample_rate_hz))
            return window, slice(window.n_samples - n, window.n_samples), "the window's end"
        return None
    stretch = hold_data(run, hold)
    span = revolution_span(stretch, run, hold.rpm, revolutions)
    return stretch, span, f"the {hold.rpm:.0f} rpm hold"
