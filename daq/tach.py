"""Tach pulses counted on the sample clock → the pulse frequency in Hz, sample by sample.

Both cards measure a tach the same way: a counter counts the pulse edges and is latched on every
AI sample clock edge (buffered edge counting, which the USB-6251's M-Series counters support; a
sample-clocked *frequency* measurement would need at least one pulse per sample clock period,
hopeless for a tach of a few pulses per revolution read at kHz). The frequency is then measured
from the counts: at each sample where the count rose by d, f = d / (time since the previous rise),
held until the next rise, and 0 Hz once no pulse came for 1 / ``min_frequency_hz``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.uint32]

_NO_EDGE = np.iinfo(np.int64).min // 2


class TachDecoder:
    """Turns consecutive blocks of latched 32-bit counts into frequency rows; one per run."""

    def __init__(self, sample_rate_hz: float, min_frequency_hz: float) -> None:
        self._rate = sample_rate_hz
        self._timeout_samples = sample_rate_hz / min_frequency_hz
        # The first latched count is the baseline, not the counter's initial 0: edges before the
        # first AI clock edge (the tach spinning while the task starts) are not a first "rise".
        self._last_count: np.uint32 | None = None
        self._last_edge = _NO_EDGE  # sample index of the last rise
        self._held_hz = 0.0

    def frequency(self, counts: CountArray, first_index: int, out: FloatArray) -> FloatArray:
        """Fill ``out`` with the frequency at samples ``first_index …`` from their ``counts``."""
        n = counts.shape[0]
        # uint32 differences wrap correctly across the 32-bit counter's rollover.
        previous = np.empty(n, dtype=np.uint32)
        previous[0] = counts[0] if self._last_count is None else self._last_count
        previous[1:] = counts[:-1]
        deltas = (counts - previous).astype(np.int64)
        rises = np.flatnonzero(deltas > 0)
        index = first_index + np.arange(n, dtype=np.int64)
        if rises.size == 0:
            out[:] = self._held_hz
            last_edge = np.full(n, self._last_edge, dtype=np.int64)
        else:
            rise_index = index[rises]
            before = np.empty_like(rise_index)
            before[0] = self._last_edge
            before[1:] = rise_index[:-1]
            # The first rise after a stop (or ever) has no previous one: 0 Hz until the next.
            with np.errstate(divide="ignore"):
                rise_hz = np.where(
                    before == _NO_EDGE,
                    0.0,
                    deltas[rises] * self._rate / np.maximum(rise_index - before, 1),
                )
            latest = np.maximum.accumulate(np.where(deltas > 0, np.arange(n), -1))
            position = np.searchsorted(rises, np.maximum(latest, 0))
            seen = latest >= 0
            out[:] = np.where(seen, rise_hz[position], self._held_hz)
            last_edge = np.where(seen, rise_index[position], self._last_edge)
            self._held_hz = float(rise_hz[-1])
            self._last_edge = int(rise_index[-1])
        self._last_count = counts[-1]
        out[(index - last_edge) > self._timeout_samples] = 0.0
        if self._last_edge != _NO_EDGE and index[-1] - self._last_edge > self._timeout_samples:
            # Stopped: the next rise starts a new measurement instead of reporting a long period.
            self._last_edge = _NO_EDGE
            self._held_hz = 0.0
        return out
