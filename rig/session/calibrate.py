"""Stage 1, calibrate: the block's volts as the recording keeps them (float32), then mm and N
(rig/calibration/history.py), and SI for the model; the channels' own alarm quantities."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rig.calibration.history import Calibration
from rig.config import RigConfig
from rig.session.context import BlockContext, FloatArray, Report


class CalibrateStage:
    name = "calibrate"
    trace_names: tuple[str, ...] = ()

    def __init__(
        self, config: RigConfig, calibration: Calibration, source_channels: Sequence[str]
    ) -> None:
        rows = [source_channels.index(c.name) for c in config.channels]
        # The rig's channels in the source's order (the usual case, a speed row after them):
        # a view of the volts, offset into a new array in one pass.
        in_order = rows == list(range(rows[0], rows[0] + len(rows))) if rows else False
        self._rows: slice | list[int] = slice(rows[0], rows[-1] + 1) if in_order else rows
        cal = [calibration.get(c.name) for c in config.channels]
        self._offsets = np.array([c.offset_v for c in cal])[:, None]
        self._scales = np.array([c.scale for c in cal])[:, None]
        self._si = np.array([c.si_per_unit for c in config.channels])[:, None]
        self._names = tuple(c.name for c in config.channels)
        lx, ly = config.lvdt("x"), config.lvdt("y")
        self._ix = config.channels.index(lx) if lx else None
        self._iy = config.channels.index(ly) if ly else None
        dampers = [i for i, c in enumerate(config.channels) if c.sensor == "damper_cell"]
        # Consecutive rows (the bundled rig file's ai4–ai6) are a view, not a copy, per block.
        consecutive = dampers == list(range(dampers[0], dampers[-1] + 1)) if dampers else False
        self._damper_rows: slice | list[int] | None = (
            slice(dampers[0], dampers[-1] + 1) if consecutive else (dampers or None)
        )

    def process(self, block: BlockContext) -> Sequence[Report]:
        # Rounded to float32, what the recording keeps, so that replaying a recording repeats
        # this run's arithmetic exactly.
        volts = block.block.volts.astype(np.float32).astype(np.float64)
        units = np.subtract(volts[self._rows], self._offsets)  # a new array: volts as recorded
        units *= self._scales  # mm, N
        si = units * self._si  # m, N
        block.volts, block.units, block.si = volts, units, si
        q = block.quantities
        for i, name in enumerate(self._names):
            q[name] = units[i]
        ix, iy = self._ix, self._iy
        if ix is not None and iy is not None:
            q["displacement_mm"] = lambda: _displacement_mm(si[ix], si[iy])
        rows = self._damper_rows
        if rows is not None:
            q["damper_force_n"] = lambda: _largest(si[rows])
        return ()


def _displacement_mm(x: FloatArray, y: FloatArray) -> FloatArray:
    return np.hypot(x, y) * 1e3


def _largest(forces: FloatArray) -> FloatArray:
    return np.max(np.abs(forces), axis=0)
