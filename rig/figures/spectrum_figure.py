"""The spectrum figure of a run: the amplitude spectrum of x and y over the main hold, with the
spin orders marked."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rig.figures.run_parts import (
    MIN_SPECTRUM_BINS,
    axes_grid,
    hold_data,
    legend_pair,
    main_hold,
    new_figure,
    title,
)
from rig.figures.style import style
from rig.kinds import Kind
from rig.replay.capture import ReplayedRun

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[Any]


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
    hold = main_hold(run)
    lx, ly = run.config.lvdt("x"), run.config.lvdt("y")
    if lx is None or ly is None:
        return None
    if hold is not None:
        stretch, rpm = hold_data(run, hold), hold.rpm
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
    fig = new_figure(11, 6.5)
    axes = axes_grid(fig, 2, 1, right=1.35, sharex=True)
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
        legend_pair(ax, kind, axis)
        ax.grid(alpha=0.3)
    axes[-1].set_xlim(0, top)
    axes[-1].set_xlabel("frequency (Hz)")
    resolution = run.sample_rate_hz / stretch.n_samples
    title(
        fig,
        run,
        f"Spectrum of x and y over {where} ({t[0]:.1f}–{t[-1]:.1f} s, "
        f"resolution {resolution:.2f} Hz; "
        + ("dotted: 1×, 2×, 3× the spin)" if spin_hz > 0 else "the drum at rest: no spin order)"),
        run.window_s,
    )
    return fig
