"""Stage 6, compare: measured against model, revolution by revolution (rig/analysis/comparison.py),
from the calibrated LVDTs and load cells and the model's rows, phase and E_d, all from the block
context; the holds and the run-up curve are derived from the revolutions at the end
(``Comparison.holds``, ``run_up``)."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

import numpy as np

from rig.analysis.comparison import Comparison
from rig.analysis.revolution import ForceChannel
from rig.config import RigConfig
from rig.session.context import BlockContext, Report
from sim import output_every_for


def force_channels(config: RigConfig) -> tuple[list[ForceChannel], list[int]]:
    """The load cells the comparison takes, and their rows among the rig's channels."""
    dampers = config.model.dampers
    channels: list[ForceChannel] = []
    rows: list[int] = []
    for i, c in enumerate(config.channels):
        if c.sensor == "spring_cell" and c.spring is not None:
            channels.append(ForceChannel(c.name, "spring"))
            rows.append(i)
        elif c.sensor == "damper_cell" and c.damper is not None:
            channels.append(ForceChannel(c.name, "damper", dampers[c.damper].axis))
            rows.append(i)
    return channels, rows


class CompareStage:
    name = "compare"
    trace_names: tuple[str, ...] = ()

    def __init__(self, config: RigConfig, sample_rate_hz: float, now: Callable[[], float]) -> None:
        channels, rows = force_channels(config)
        # At a card rate above 20 kS/s the figures come from every k-th sample (>= 10 kS/s).
        self.comparison = Comparison(
            sample_rate_hz,
            channels,
            steady_window_s=config.session.steady_window_s,
            stride=output_every_for(sample_rate_hz),
        )
        self._names = [f.name for f in channels]
        # Consecutive rows (the bundled rig file's ai2–ai6) are a view of the block, not a copy.
        consecutive = bool(rows) and rows == list(range(rows[0], rows[0] + len(rows)))
        self._rows: slice | list[int] = slice(rows[0], rows[-1] + 1) if consecutive else rows
        lx, ly = config.lvdt("x"), config.lvdt("y")
        self._ix = config.channels.index(lx) if lx else None
        self._iy = config.channels.index(ly) if ly else None
        self._now = now
        # A revolution's figure is published once its last sample has arrived: its latency is
        # counted from the arrival of its first sample's block (the worst sample of it).
        self.figure_latencies_s: deque[float] = deque(maxlen=10_000)
        self._arrivals: deque[tuple[int, float]] = deque(maxlen=256)  # (block end, arrival)

    def process(self, block: BlockContext) -> Sequence[Report]:
        ix, iy = self._ix, self._iy
        trace = block.trace
        if ix is None or iy is None or trace is None:
            return ()
        n = block.n
        si = block.si
        forces = si[self._rows] if self._names else np.zeros((0, n))
        # Row by row: the comparison takes the model's forces only on its stride's grid.
        model_forces = [block.model_rows[name] for name in self._names]
        done = self.comparison.update(
            block.first_index,
            trace.phase_rad,
            block.omega,
            si[ix],
            si[iy],
            trace.x_m,
            trace.y_m,
            block.model_energy_j,
            forces,
            model_forces,
        )
        self._arrivals.append((block.end_index, block.arrival))
        if done:
            published = self._now()
            for rev in done:
                came = next(
                    (t for end, t in self._arrivals if end > rev.start_index), block.arrival
                )
                self.figure_latencies_s.append(published - came)
        return ()
