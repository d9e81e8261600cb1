"""The kinds of quantity the rig measures and models (a displacement on one axis, a spring or a
damper force, the speed, its setpoint and estimate, energy, a plain voltage), and the kind of a
rig file's channel. The figures give each kind one hue (``rig.figures.style``); a replay tags
its rows by kind; neither needs the other to know what a channel measures."""

from __future__ import annotations

from collections.abc import Sequence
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


# The drift figures (rig/analysis/drift.py): per damper cell its force's size and phase against
# the fitted model, the energy per revolution, the orbit. Named here, below the configuration
# that stores their noise and the analysis that computes them.
DRIFT_ENERGY = "energy"
DRIFT_ORBIT = "orbit"


def drift_force_figure(channel: str) -> str:
    return f"{channel}.force"


def drift_phase_figure(channels: Sequence[str]) -> str:
    """The force phase of the damper cells on one axis: they share the piston's velocity, so
    their forces turn together (a weaker one among them moves the phase of all)."""
    return f"{'+'.join(channels)}.phase"


def drift_figure_names(
    damper_channels: Sequence[str], axes: Sequence[tuple[float, float]] | None = None
) -> tuple[str, ...]:
    """Every drift figure of a rig with these damper cells (on these axes; None: each on its
    own), in a fixed order: each cell's force, each axis's force phase, energy, orbit."""
    names = [drift_force_figure(c) for c in damper_channels]
    names += [drift_phase_figure(g) for g in phase_groups(damper_channels, axes)]
    if damper_channels:
        names.append(DRIFT_ENERGY)
    names.append(DRIFT_ORBIT)
    return tuple(names)


def phase_groups(
    damper_channels: Sequence[str], axes: Sequence[tuple[float, float]] | None = None
) -> list[list[str]]:
    """The damper cells grouped by their damper's axis, in the order of the first of each."""
    if axes is None:
        return [[c] for c in damper_channels]
    groups: dict[tuple[float, float], list[str]] = {}
    for channel, axis in zip(damper_channels, axes, strict=True):
        groups.setdefault(axis, []).append(channel)
    return list(groups.values())
