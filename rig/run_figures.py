"""PNG figures of a replayed recording (``rig.replay_capture.ReplayedRun``), for `hwm plot`.

Every figure names the file and the time window in its title, and says SIMULATED when the
recording came from the simulated card. Measured data is solid, the model dashed in the same
hue (``rig.plot_style``); axes in mm, N, rpm, s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rig.figure_files import write_png
from rig.plot_style import (
    SIMULATED_COLOUR,
    SIMULATED_LABEL,
    Kind,
    Role,
    style,
    window_title,
)
from rig.replay_capture import Hold, ReplayedRun, Stretch

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[Any]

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


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    # No layout engine: constrained layout draws the whole figure once more to measure it, a
    # third of the figures' time. The figures' margins are fixed instead (``_axes``).
    return Figure(figsize=(width, height), dpi=DPI)


def _axes(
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


def _title(fig: Figure, run: ReplayedRun, what: str, span: tuple[float, float]) -> None:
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


def _legend_pair(ax: Axes, kind: Any, label: str) -> None:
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


def _bands(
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


def _speed_line(t: FloatArray, lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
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


class _Series:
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
            t, lo, hi = _bands(self._times, values, values, per)
        else:
            env = self.run.envelope
            per = self._per_column(env.samples_per_bin / env.sample_rate_hz)
            at = self._position(row)
            t, lo, hi = _bands(self._times, self._min[at], self._max[at], per)
        if kind in ("speed", "setpoint"):
            ax.plot(*_speed_line(t, lo, hi), **line)
        elif role == "model":
            ax.plot(t, lo, **line)
            ax.plot(t, hi, **line)
        else:
            ax.fill_between(t, lo, hi, color=line["color"], alpha=0.35, linewidth=0)
            ax.plot(t, lo, **{**line, "linewidth": 0.6})
            ax.plot(t, hi, **{**line, "linewidth": 0.6})


def _envelope_note(series: _Series) -> str:
    if series.as_lines:
        return ""
    return " (the envelope: min/max per column; a window under 2 s shows the waveform)"


def time_figure(run: ReplayedRun) -> Figure:
    """x and y against time, measured over model, and the speed below."""
    series = _Series(run)
    fig = _new_figure(11, 7.5)
    axes = _axes(fig, 3, 1, right=1.6, sharex=True, height_ratios=[1, 1, 0.7])
    span = run.window_s
    for ax, axis in zip(axes[:2], ("x", "y"), strict=True):
        channel = run.config.lvdt(axis)
        kind = f"displacement_{axis}"
        if channel is None or not run.has(channel.name, "measured"):
            ax.text(0.5, 0.5, f"no LVDT on {axis}", transform=ax.transAxes, ha="center")
            continue
        series.draw(ax, run.row(channel.name, "measured"), kind, "measured")
        if run.has(channel.name, "model"):
            series.draw(ax, run.row(channel.name, "model"), kind, "model")
        ax.set_ylabel(f"{axis} ({channel.units})")
        _legend_pair(ax, kind, axis)
        ax.grid(alpha=0.3)
    ax = axes[2]
    series.draw(ax, run.row("speed_rpm", "speed"), "speed", "measured")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], **style("speed").matplotlib)]
    labels = ["speed in use"]
    if run.setpoint_recorded:
        series.draw(ax, run.row("setpoint_rpm", "setpoint"), "setpoint", "model")
        handles.append(Line2D([], [], **style("setpoint", "model").matplotlib))
        labels.append("drive's input\n(setpoint)")
    else:  # a TDMS file, an older recording: a line at 0 would read as a drive told to stop
        handles.append(Line2D([], [], linestyle="none"))
        labels.append("no drive input\nin the file")
    ax.legend(
        handles,
        labels,
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        fontsize=8,
    )
    ax.set_ylabel("speed (rpm)")
    # A steady speed's noise is a hundredth of an rpm: at least SPEED_MIN_SPAN_RPM shown, and
    # the values themselves on the axis (not an offset above it, "+8e2").
    low, high = ax.get_ylim()
    if high - low < SPEED_MIN_SPAN_RPM:
        middle = 0.5 * (low + high)
        ax.set_ylim(middle - SPEED_MIN_SPAN_RPM / 2, middle + SPEED_MIN_SPAN_RPM / 2)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_xlabel("time (s)")
    ax.set_xlim(span[0], span[1])
    ax.grid(alpha=0.3)
    _title(fig, run, "Displacement, measured over model" + _envelope_note(series), span)
    return fig


def _revolution_span(hold_tail: Stretch, run: ReplayedRun, rpm: float, revs: int) -> slice:
    """The last ``revs`` revolutions of a hold's captured tail."""
    per_rev = 60.0 / max(rpm, 1e-9) * run.sample_rate_hz
    n = hold_tail.n_samples
    return slice(max(0, n - round(revs * per_rev)), n)


def _hold_data(run: ReplayedRun, hold: Hold) -> Stretch:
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


def _holds_in_window(run: ReplayedRun) -> list[Hold]:
    start, end = run.window_s
    return [h for h in run.holds if h.end_s > start and h.start_s < end]


def _main_hold(run: ReplayedRun) -> Hold | None:
    """The test's speed, usually: the longest steady hold in the window, or the fastest of
    those about as long (``MAIN_HOLD_SHARE`` of the longest; a run-up in equal steps is
    shown at its top speed, not its first step)."""
    holds = _holds_in_window(run)
    if not holds:
        return None
    longest = max(h.end_s - h.start_s for h in holds)
    return max(
        (h for h in holds if h.end_s - h.start_s >= MAIN_HOLD_SHARE * longest),
        key=lambda h: h.rpm,
    )


def _no_orbit(run: ReplayedRun, hold: Hold, x_name: str, y_name: str) -> bool:
    """The tub does not orbit at this hold (held by its dampers): measured and model orbits
    both smaller than the session's ``min_orbit_mm`` (RMS radius)."""
    data = hold.tail.data
    minimum = run.config.session.min_orbit_mm
    for role in ("measured", "model"):
        if run.has(x_name, role) and run.has(y_name, role):
            x = data[run.row(x_name, role)].astype(np.float64)
            y = data[run.row(y_name, role)].astype(np.float64)
            radius = math.sqrt(
                float(np.nanmean((x - np.nanmean(x)) ** 2 + (y - np.nanmean(y)) ** 2))
            )
            if radius >= minimum:
                return False
    return True


def orbit_figure(run: ReplayedRun) -> Figure | None:
    """The orbit (x against y) at each steady hold, measured over model."""
    lx, ly = run.config.lvdt("x"), run.config.lvdt("y")
    if lx is None or ly is None:
        return None
    holds: list[Hold] = []
    still: list[Hold] = []
    for hold in _holds_in_window(run):
        (still if _no_orbit(run, hold, lx.name, ly.name) else holds).append(hold)
    if not holds:
        return None
    if len(holds) > MAX_ORBIT_PANELS:  # the longest ones, in time order
        holds = sorted(
            sorted(holds, key=lambda h: h.start_s - h.end_s)[:MAX_ORBIT_PANELS],
            key=lambda h: h.start_s,
        )
    columns = min(4, len(holds))
    rows = math.ceil(len(holds) / columns)
    fig = _new_figure(max(3.6 * columns + 1.8, 8.0), 3.7 * rows + 1.0)
    grid = np.atleast_1d(
        _axes(fig, rows, columns, right=1.5, top=1.0, hgap=0.85, wgap=0.8, squeeze=False)
    ).ravel()
    for ax, hold in zip(grid, holds, strict=False):
        stretch = _hold_data(run, hold)
        span = _revolution_span(stretch, run, hold.rpm, ORBIT_REVOLUTIONS)
        data = stretch.data[:, span]
        for role in ("measured", "model"):
            if not (run.has(lx.name, role) and run.has(ly.name, role)):
                continue
            x = data[run.row(lx.name, role)]
            y = data[run.row(ly.name, role)]
            ax.plot(x, y, **style("displacement_x", role).matplotlib)
        t0, t1 = stretch.times_s()[span][[0, -1]]
        ax.set_title(f"{hold.rpm:.0f} rpm, {t0:.1f}–{t1:.1f} s", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"x ({lx.units})")
        ax.set_ylabel(f"y ({ly.units})")
        ax.grid(alpha=0.3)
    for ax in grid[len(holds) :]:
        ax.set_visible(False)
    _legend_pair(grid[min(columns, len(holds)) - 1], "displacement_x", "orbit")
    quiet = ""
    if still:
        speeds = ", ".join(f"{h.rpm:.0f}" for h in still)
        quiet = f"\n(no orbit at {speeds} rpm: the tub is held by its dampers)"
    _title(
        fig,
        run,
        "Orbit at each steady hold (its last revolution), measured over model" + quiet,
        run.window_s,
    )
    return fig


def _short_stretch(run: ReplayedRun, revolutions: int) -> tuple[Stretch, slice, str] | None:
    """What to draw waveforms from: the window when short, else the main hold's last
    revolutions."""
    window = run.window
    if window is not None and window.n_samples <= 2.0 * run.sample_rate_hz:
        return window, slice(0, window.n_samples), "the window"
    hold = _main_hold(run)
    if hold is None:
        if window is not None:
            n = min(window.n_samples, round(2.0 * run.sample_rate_hz))
            return window, slice(window.n_samples - n, window.n_samples), "the window's end"
        return None
    stretch = _hold_data(run, hold)
    span = _revolution_span(stretch, run, hold.rpm, revolutions)
    return stretch, span, f"the {hold.rpm:.0f} rpm hold"


def loadcell_figure(run: ReplayedRun) -> Figure | None:
    """Every load cell, measured against the model's force, over a few revolutions."""
    cells = [c for c in run.config.channels if c.sensor in ("spring_cell", "damper_cell")]
    what = _short_stretch(run, LOADCELL_REVOLUTIONS)
    if not cells or what is None:
        return None
    stretch, span, where = what
    times = stretch.times_s()[span]
    fig = _new_figure(11, 1.7 * len(cells) + 1.2)
    axes = np.atleast_1d(
        _axes(fig, len(cells), 1, left=1.0, right=1.85, sharex=True, squeeze=False)
    ).ravel()
    for ax, cell in zip(axes, cells, strict=True):
        kind: Kind = "spring_force" if cell.sensor == "spring_cell" else "damper_force"
        for role in ("measured", "model"):
            if run.has(cell.name, role):
                values = stretch.data[run.row(cell.name, role), span]
                ax.plot(times, values, **style(kind, role).matplotlib)
        ax.set_ylabel(f"{cell.name}\n({cell.units})", fontsize=8)
        _legend_pair(ax, kind, cell.name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    t0, t1 = float(times[0]), float(times[-1])
    _title(
        fig, run, f"Load cells, measured vs model, over {where} ({t0:.2f}–{t1:.2f} s)", run.window_s
    )
    return fig


def runup_figure(run: ReplayedRun) -> Figure | None:
    """Amplitude x, y and energy per revolution against speed while the drum ran up (the run-up
    curve the recording keeps, or the replay's for a file without one)."""
    curve = run.run_up
    if len(curve) < 2:
        return None
    speeds = np.array([p.speed_rpm for p in curve])
    fig = _new_figure(9, 8.5)
    axes = _axes(fig, 3, 1, right=1.5, sharex=True)
    panels: list[tuple[str, Any, str, str, str]] = [
        (
            "amplitude x (mm)",
            "displacement_x",
            "amplitude_x_measured_mm",
            "amplitude_x_model_mm",
            "x",
        ),
        (
            "amplitude y (mm)",
            "displacement_y",
            "amplitude_y_measured_mm",
            "amplitude_y_model_mm",
            "y",
        ),
        (
            "energy per revolution (J)",
            "energy",
            "energy_per_rev_measured_j",
            "energy_per_rev_model_j",
            "energy",
        ),
    ]
    for ax, (label, kind, measured, model, name) in zip(axes, panels, strict=True):
        pairs: tuple[tuple[Role, str], ...] = (("measured", measured), ("model", model))
        for role, field in pairs:
            values = np.array([getattr(p, field) for p in curve], dtype=np.float64)
            line = style(kind, role).matplotlib
            ax.plot(
                speeds, values, marker="o" if role == "measured" else None, markersize=2.5, **line
            )
        ax.set_ylabel(label)
        _legend_pair(ax, kind, name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("drum speed (rpm)")
    axes[-1].set_xlim(left=0)
    where = "kept in the recording" if run.run_up_recorded else "from the replay"
    # The curve is the run's, whatever the window: say so when a window was asked for.
    start, end = run.window_s
    whole = "" if start <= 0 and end >= run.duration_s else " of the whole run, not the window's"
    revolutions = sum(p.revolutions for p in curve)
    _title(
        fig,
        run,
        f"Run-up{whole}: {len(curve)} speeds, {revolutions} revolutions up to the top speed "
        f"(the curve {where})",
        run.window_s,
    )
    return fig


def _amplitude_spectrum(values: FloatArray, rate: float) -> tuple[FloatArray, FloatArray]:
    """Single-sided amplitude spectrum (a sine of amplitude A peaks at A), Hann window."""
    v = values[np.isfinite(values)]
    v = v - v.mean()
    window = np.hanning(v.size)
    spectrum = np.abs(np.fft.rfft(v * window)) * 2.0 / window.sum()
    return np.fft.rfftfreq(v.size, 1.0 / rate), spectrum.astype(np.float64)


_SUPERSCRIPTS = str.maketrans(
    "-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079"
)


def _decade_label(value: float, _position: int) -> str:
    """``10⁻³``: a decade in plain text with superscript digits (matplotlib's own log labels
    are mathtext, parsed and laid out for every label)."""
    if value <= 0:
        return ""
    exponent = math.log10(value)
    if abs(exponent - round(exponent)) > 1e-6:
        return ""
    return "10" + str(round(exponent)).translate(_SUPERSCRIPTS)


def _decade_ticks(ax: Axes) -> None:
    """A log axis labelled at its decades, with no minor ticks: over six decades the minor
    ticks are a comb too fine to read a value off, and each is an object matplotlib makes and
    lays out (a third of the figure's time)."""
    from matplotlib.ticker import FuncFormatter, NullLocator

    ax.yaxis.set_major_formatter(FuncFormatter(_decade_label))
    ax.yaxis.set_minor_locator(NullLocator())


def spectrum_figure(run: ReplayedRun) -> Figure | None:
    """The spectrum of x and y at the main hold (or the window), the 1× spin order marked."""
    hold = _main_hold(run)
    lx, ly = run.config.lvdt("x"), run.config.lvdt("y")
    if lx is None or ly is None:
        return None
    if hold is not None:
        stretch, rpm = _hold_data(run, hold), hold.rpm
        where = f"the {rpm:.0f} rpm hold"
    elif run.window is not None:
        stretch = run.window
        rpm = float(np.nanmedian(stretch.data[run.row("speed_rpm", "speed")]))
        where = "the window"
    else:
        return None
    if stretch.n_samples < 64:
        return None
    t = stretch.times_s()
    spin_hz = rpm / 60.0
    # The band shown: a few spin orders (the rest is drawn for nothing).
    top = min(max(6.0 * spin_hz, 10.0) if spin_hz > 0 else 50.0, run.sample_rate_hz / 2)
    if top * stretch.n_samples / run.sample_rate_hz < MIN_SPECTRUM_BINS:
        # Too short a stretch to resolve the band (a 50 ms window: one 20 Hz bin under 30 Hz,
        # drawn as a line beside the spin orders it cannot show).
        return None
    drawn = [
        (channel, role)
        for channel in (lx, ly)
        for role in ("measured", "model")
        if run.has(channel.name, role)
        # A spectrum of the samples that are there: none (a stretch all lost, NaN) is no line.
        and np.count_nonzero(np.isfinite(stretch.data[run.row(channel.name, role)])) >= 64
    ]
    if not drawn:
        return None
    fig = _new_figure(11, 6.5)
    axes = _axes(fig, 2, 1, right=1.35, sharex=True)
    for ax, channel, axis in zip(axes, (lx, ly), ("x", "y"), strict=True):
        kind: Kind = "displacement_x" if axis == "x" else "displacement_y"
        peak = 0.0
        for role in ("measured", "model"):
            if (channel, role) in drawn:
                values = stretch.data[run.row(channel.name, role)].astype(np.float64)
                f, a = _amplitude_spectrum(values, run.sample_rate_hz)
                shown = slice(1, int(np.searchsorted(f, top, side="right")) + 1)  # no DC
                ax.semilogy(f[shown], a[shown], **style(kind, role).matplotlib)
                peak = max(peak, float(np.nanmax(a[shown])) if a.size > 1 else 0.0)
        if peak > 0:
            # Six decades under the largest peak: the model's noise-free floor is no information.
            ax.set_ylim(peak * 1e-6, peak * 3.0)
        _decade_ticks(ax)
        if spin_hz > 0:
            for order in (1, 2, 3):
                ax.axvline(
                    order * spin_hz,
                    color="#444444",
                    linestyle=":",
                    linewidth=1.0,
                    alpha=1.0 if order == 1 else 0.5,
                )
            ax.annotate(
                # Outside a hold the speed changes: its median over the window is marked.
                f"1× {'spin' if hold is not None else 'median spin'} ({spin_hz:.2f} Hz)",
                (spin_hz, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(4, -12),
                textcoords="offset points",
                fontsize=8,
            )
        ax.set_ylabel(f"amplitude {axis} ({channel.units})")
        _legend_pair(ax, kind, axis)
        ax.grid(alpha=0.3)
    axes[-1].set_xlim(0, top)
    axes[-1].set_xlabel("frequency (Hz)")
    resolution = run.sample_rate_hz / stretch.n_samples
    _title(
        fig,
        run,
        f"Spectrum of x and y over {where} ({t[0]:.1f}–{t[-1]:.1f} s, "
        f"resolution {resolution:.2f} Hz; "
        + ("dotted: 1×, 2×, 3× the spin)" if spin_hz > 0 else "the drum at rest: no spin order)"),
        run.window_s,
    )
    return fig


FIGURES: tuple[tuple[str, Callable[[ReplayedRun], Figure | None], str], ...] = (
    ("time", time_figure, "x and y against time"),
    ("orbits", orbit_figure, "no steady hold in the window: no orbit figure"),
    ("loadcells", loadcell_figure, "no load cell or no steady hold: no load-cell figure"),
    ("runup", runup_figure, "fewer than 2 speeds in the run-up: no run-up figure"),
    (
        "spectrum",
        spectrum_figure,
        "no steady hold in the window, or too short a stretch to resolve the spin: no spectrum",
    ),
)


def write_figures(
    run: ReplayedRun, out_dir: Path, stem: str, reads: Sequence[Path] = ()
) -> tuple[list[Path], list[str]]:
    """Every figure as ``<stem>-<name>.png`` in ``out_dir``; (paths written, notes on the ones
    that could not be drawn). Written through the shared output opener: never onto ``reads``
    (the recording plotted) or any recording, each figure whole or not at all. Raises
    OutputFileError."""
    written: list[Path] = []
    notes: list[str] = []
    for name, make, why_not in FIGURES:
        fig = make(run)
        if fig is None:
            notes.append(why_not)
            continue
        written.append(write_png(fig, out_dir / f"{stem}-{name}.png", reads=reads))
    return written, notes


__all__ = [
    "FIGURES",
    "loadcell_figure",
    "orbit_figure",
    "runup_figure",
    "spectrum_figure",
    "time_figure",
    "write_figures",
]
