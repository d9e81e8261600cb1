"""How big the acquisition buffer is, the same rule for the real and the simulated card."""

from __future__ import annotations

import math


def daqmx_default_buffer_size(sample_rate_hz: float) -> int:
    """The per-channel buffer NI-DAQmx picks for a continuous task at this rate."""
    if sample_rate_hz <= 100:
        return 1_000
    if sample_rate_hz <= 10_000:
        return 10_000
    if sample_rate_hz <= 1_000_000:
        return 100_000
    return 1_000_000


BUFFER_SECONDS = 4.0
"""How long the card can hold its samples when the program is late reading them: a pause of the
PC (antivirus scan, a busy disk) shorter than this loses nothing."""


def buffer_size_for(sample_rate_hz: float, block_size: int) -> int:
    """At least ``BUFFER_SECONDS`` of samples, the DAQmx default and two blocks, rounded up to a
    whole multiple of the block size: DAQmx's every-N-samples event is only well defined when the
    buffer holds a whole number of N-sample blocks."""
    wanted = max(
        daqmx_default_buffer_size(sample_rate_hz),
        math.ceil(BUFFER_SECONDS * sample_rate_hz),
        2 * block_size,
    )
    return math.ceil(wanted / block_size) * block_size
