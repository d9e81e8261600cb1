"""Stage 7, display: the calibrated channels, the model's orbit and the speed into the display
ring, at the model's output stride (at most every sample, at least 10 kS/s: far more than a
screen shows, and at the card's full rate a ring of 14× fewer points); then the model's force
on every load cell (``model_<cell>``, N), so a window draws each cell measured over model."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rig.config import RigConfig
from rig.session.context import SPEED_TRACE, BlockContext, Report, model_trace_name
from rig.session.rings import RingBuffer
from sim import output_every_for, rad_s_to_rpm

MODEL_X_MM = "model_x_mm"
MODEL_Y_MM = "model_y_mm"


class DisplayStage:
    name = "display"
    trace_names: tuple[str, ...] = ()

    def __init__(self, config: RigConfig, sample_rate_hz: float) -> None:
        self.every = output_every_for(sample_rate_hz)
        rate = sample_rate_hz / self.every
        self._cells = tuple(
            c.name for c in config.channels if c.sensor in ("spring_cell", "damper_cell")
        )
        names = (
            *(c.name for c in config.channels),
            MODEL_X_MM,
            MODEL_Y_MM,
            SPEED_TRACE,
            *(model_trace_name(c) for c in self._cells),
        )
        capacity = max(1, round(config.session.display_seconds * rate))
        self.ring = RingBuffer(names, capacity, rate)

    def process(self, block: BlockContext) -> Sequence[Report]:
        trace = block.trace
        every = self.every
        start = (-block.first_index) % every  # samples at multiples of the stride
        if start >= block.n:
            return ()
        picks = slice(start, None, every)
        n_rows = block.units.shape[0]
        rows = np.empty((n_rows + 3 + len(self._cells), len(range(start, block.n, every))))
        rows[:n_rows] = block.units[:, picks]
        if trace is not None:
            rows[n_rows] = trace.x_m[picks] * 1e3
            rows[n_rows + 1] = trace.y_m[picks] * 1e3
        else:
            rows[n_rows : n_rows + 2] = np.nan
        rows[n_rows + 2] = rad_s_to_rpm(block.omega[picks])
        for k, cell in enumerate(self._cells):
            values = block.model_rows.get(cell)
            row = n_rows + 3 + k
            if values is not None and values.shape[0] == block.n:
                rows[row] = values[picks]
            else:
                rows[row] = np.nan
        last = block.first_index + start + (rows.shape[1] - 1) * every
        self.ring.write(last // every + 1, rows)
        return ()
