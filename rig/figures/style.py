"""One look for every picture of the rig: the window, `hwm plot` and `hwm paper` draw with it.

Each kind of quantity has one hue; measured data is drawn solid and the model dashed in the
same hue, so a reader pairs a measured trace with its model by colour and tells them apart by
the line. The colours are the Okabe–Ito palette (distinguishable with the common colour-vision
deficiencies) and are given as ``#rrggbb`` so that both matplotlib and Qt take them as they are.
This module knows neither library: each applies the ``dash`` flag its own way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from rig.kinds import Kind

Role = Literal["measured", "model"]

# Okabe–Ito: blue, vermillion, bluish green, reddish purple, orange, sky blue, yellow, black.
_HUES: dict[str, str] = {
    "displacement_x": "#0072B2",
    "displacement_y": "#D55E00",
    "spring_force": "#009E73",
    "damper_force": "#CC79A7",
    "speed": "#000000",
    "speed_estimate": "#56B4E9",
    "setpoint": "#E69F00",
    "energy": "#7A5A00",
    "voltage": "#555555",
}

# Several load cells of one kind on one plot: the kind's hue and darker/lighter shades of it.
_SHADES: tuple[float, ...] = (1.0, 0.65, 1.35, 0.45, 1.6)

SIMULATED_LABEL = "SIMULATED"
SIMULATED_COLOUR = "#B00020"
TRIPPED_COLOUR = "#B00020"
UNSTABLE_COLOUR = TRIPPED_COLOUR  # an orbit the model finds unstable: a warning to the reader
WARNING_COLOUR = "#E69F00"
NORMAL_COLOUR = "#2E7D32"

UNITS: dict[str, str] = {
    "displacement_x": "mm",
    "displacement_y": "mm",
    "spring_force": "N",
    "damper_force": "N",
    "speed": "rpm",
    "speed_estimate": "rpm",
    "setpoint": "rpm",
    "energy": "J",
    "voltage": "V",
}


@dataclass(frozen=True, slots=True)
class LineStyle:
    colour: str  # "#rrggbb"
    dashed: bool
    width: float

    @property
    def matplotlib(self) -> dict[str, Any]:
        """Keyword arguments for ``Axes.plot``."""
        return {
            "color": self.colour,
            "linestyle": "--" if self.dashed else "-",
            "linewidth": self.width,
        }


def hue(kind: Kind, shade: int = 0) -> str:
    """The kind's colour, or the ``shade``-th variant of it (for several cells of one kind)."""
    base = _HUES[kind]
    factor = _SHADES[shade % len(_SHADES)]
    if factor == 1.0:
        return base
    channels = [int(base[i : i + 2], 16) for i in (1, 3, 5)]
    if factor < 1.0:
        mixed = [round(c * factor) for c in channels]
    else:  # towards white
        mixed = [round(c + (255 - c) * (factor - 1.0)) for c in channels]
    return "#" + "".join(f"{min(255, max(0, c)):02x}" for c in mixed)


def style(kind: Kind, role: Role = "measured", shade: int = 0) -> LineStyle:
    """Measured solid, model dashed and a little heavier (it is drawn over the measurement)."""
    if role == "model":
        return LineStyle(hue(kind, shade), True, 1.6)
    return LineStyle(hue(kind, shade), False, 1.2)


def model_alone(kind: Kind, shade: int = 0, width: float = 1.2) -> LineStyle:
    """The model drawn with no measurement beside it (`hwm paper`'s studies): its hue, solid.
    The dashes are there to tell the model from a measurement; with none to tell it from, on a
    trace that turns dozens of times across a panel, they only read as noise."""
    return LineStyle(hue(kind, shade), False, width)


def span_text(start_s: float, end_s: float, least: int = 1) -> str:
    """``0.0–60.0``: a time window in seconds, with at least ``least`` decimals and as many as
    its length needs under a second (``2.030–2.080``: at one decimal, ``2.0–2.1``), up to a
    tenth of a millisecond."""
    span = end_s - start_s
    # A hair of tolerance: 5.01 - 5.0 is 0.00999..., a decade below the 0.01 it is.
    decade = math.floor(math.log10(span) + 1e-9) if span > 0 else 0
    digits = least if not span > 0 else max(least, min(4, 1 - decade))
    return f"{start_s:.{digits}f}–{end_s:.{digits}f}"


def window_title(file: str, start_s: float, end_s: float, simulated: bool) -> str:
    """``run.h5, 0.0–60.0 s`` with `` — SIMULATED`` when the data came from the simulated card.
    A window under a second gets the decimals its length needs (``2.030–2.080 s``: at one
    decimal it read ``2.0–2.1 s``), up to a tenth of a millisecond."""
    text = f"{file}, {span_text(start_s, end_s)} s"
    return f"{text} — {SIMULATED_LABEL}" if simulated else text
