"""The display rings: the last seconds of every displayed signal, written by the session thread,
read by any thread without a lock the writer could wait on."""

from __future__ import annotations

import numpy as np

from rig.analysis.ring import FloatArray, Header, Ring


class RingBuffer(Ring):
    """The last ``capacity`` samples of ``names`` signals at ``sample_rate_hz`` (the display's
    rate, which may be a fraction of the card's), for a display to redraw from: the project's
    one ring (``rig.analysis.ring.Ring``: one writer, the session thread, and any number of
    readers under its sequence lock), with the signals' names and rate. ``header`` and
    ``data`` as the ring's (the live window's ring in shared memory gives them)."""

    def __init__(
        self,
        names: tuple[str, ...],
        capacity: int,
        sample_rate_hz: float,
        *,
        header: Header | None = None,
        data: FloatArray | None = None,
    ) -> None:
        super().__init__(len(names), capacity, header=header, data=data)
        self.names = names
        self.rate = sample_rate_hz

    def read(self) -> tuple[FloatArray, FloatArray]:
        """(times s, rows × samples) of everything held, oldest first."""
        first, data = self.read_since(0)
        times = np.arange(first, first + data.shape[1], dtype=np.float64) / self.rate
        return times, data
