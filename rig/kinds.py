"""The kinds of quantity the rig measures and models (a displacement on one axis, a spring or a
damper force, the speed, its setpoint and estimate, energy, a plain voltage), and the kind of a
rig file's channel. The figures give each kind one hue (``rig.figures.style``); a replay tags
its rows by kind; neither needs the other to know what a channel measures."""

from __future__ import annotations

from typing import Literal

Kind = Literal[
    "displacement_x",
    "displacement_y",
    "spring_force",
    "damper_force",
    "speed",
    "speed_estimate",
    "setpoint",
    "energy",
    "voltage",
]


def kind_of_channel(sensor: str, axis: str | None = None) -> Kind:
    """The quantity kind of a rig channel (``ChannelConfig.sensor`` and ``axis``)."""
    if sensor == "lvdt":
        return "displacement_y" if axis == "y" else "displacement_x"
    if sensor == "spring_cell":
        return "spring_force"
    if sensor == "damper_cell":
        return "damper_force"
    return "voltage"
