"""What the replay window shows of a file, without Qt: the plots it stacks for the file's
channels (``detail_rows``), the line its cursor reads out (``readout_text``), the timeline's
order of traces (``timeline_order``) and the rows of its event labels (``event_label_levels``)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from gui.file_reader import FileSummary, WindowData
from gui.plots import LINE_KEY

PLAYED_MODEL_KEY = "━ measured&nbsp;&nbsp;╍ model when played"


def detail_rows(summary: FileSummary) -> list[tuple[str, list[str], str]]:
    """The plots, top to bottom: (title, the channels drawn, their unit); the LVDTs one a
    plot, the spring cells together and the damper cells together, the other channels, then
    the drum speed (no channel: the speed in use and the setpoint) when the file holds it."""
    names = summary.channel_names
    units = dict(zip(names, summary.units, strict=True))
    lvdts = [n for n in names if n.startswith("lvdt")]
    springs = [n for n in names if n.startswith("spring")]
    dampers = [n for n in names if n.startswith("damper")]
    others = [n for n in names if n not in (*lvdts, *springs, *dampers)]
    rows: list[tuple[str, list[str], str]] = []
    # A file without the model's traces (TDMS; a run recorded without them) has the model
    # on its plots only while it is played, when the session runs it beside the samples.
    recorded_model = any(n.startswith("model_") for n in summary.sim_names)
    key = LINE_KEY if recorded_model else PLAYED_MODEL_KEY
    for n in lvdts:
        rows.append((f"{n} ({units[n]}) {key}", [n], units[n]))
    for label, cells in (("spring cells", springs), ("damper cells", dampers)):
        if cells:
            # The cells' units as recorded: N once calibrated, V for a file of raw volts.
            unit = ", ".join(sorted({units[n] for n in cells}))
            rows.append((f"{label} ({unit}) {key}", cells, unit))
    for n in others:
        rows.append((f"{n} ({units[n]})", [n], units[n]))
    if "speed_rpm" in summary.sim_names or "setpoint_rpm" in summary.sim_names:
        rows.append(("drum speed (rpm): speed in use ━, setpoint ╍", [], "rpm"))
    return rows


def readout_text(data: WindowData, summary: FileSummary, at: float) -> str:
    """Every trace of the window at time ``at``: measured (model) per channel, the speeds."""
    units = dict(zip(summary.channel_names, summary.units, strict=True))
    parts = [f"<b>t = {at:.4f} s</b>"]
    for name in summary.channel_names:
        measured = data.value_at(name, at)
        model = data.value_at(f"model_{name}", at)
        text = f"{name} {_fmt(measured)}"
        if math.isfinite(model):
            text += f" (model {_fmt(model)})"
        parts.append(f"{text} {units[name]}")
    for name in ("speed_rpm", "setpoint_rpm"):
        value = data.value_at(name, at)
        if math.isfinite(value):
            parts.append(f"{name.removesuffix('_rpm')} {value:.1f} rpm")
    return readout_line(parts)


def readout_line(parts: list[str]) -> str:
    """The cursor's readout: its values apart by " · ", each kept whole on its line (a line is
    broken between values, never inside one)."""
    return " · ".join(part.replace(" ", "\u00a0") for part in parts)


TIMELINE_ALPHA = 170  # of 255: the timeline's traces, so that one never hides the other
LABEL_ROW = 0.17  # of the timeline's height between two rows of event labels
LABEL_ROWS = 5


def timeline_order(summary: FileSummary) -> list[int]:
    """The displacement channels the timeline draws, the one of widest swing first (drawn
    under the others)."""
    shown = [i for i, name in enumerate(summary.channel_names) if name.startswith("lvdt")]

    def swing(i: int) -> float:
        with np.errstate(all="ignore"):
            span = np.nanmax(summary.overview_max[i]) - np.nanmin(summary.overview_min[i])
        return float(span) if np.isfinite(span) else 0.0

    return sorted(shown, key=swing, reverse=True)


def event_label_levels(times_s: npt.NDArray[np.float64], span_s: float) -> list[int]:
    """The row of each event's label on the timeline: the first row whose last label is far
    enough before it (6 % of the timeline: a label's width), so that labels close in time do
    not cover one another; past ``LABEL_ROWS`` rows they start again at the top."""
    gap = 0.06 * span_s
    last: list[float] = []  # the time of each row's last label
    levels: list[int] = []
    for t in (float(x) for x in times_s):
        row = next((k for k, at in enumerate(last) if t - at >= gap), len(last))
        if row == len(last):
            if row >= LABEL_ROWS:
                row = len(levels) % LABEL_ROWS
            else:
                last.append(t)
        last[row] = t
        levels.append(row)
    return levels


def _fmt(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value:.3f}"
