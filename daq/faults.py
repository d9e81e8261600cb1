"""Faults the simulated card can be told to produce, so the session's error paths get tested."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class FaultPlan:
    """Each fault strikes at the first block that would reach past the given sample count; every
    block wholly before it is delivered normally.

    ``overflow_after_samples``: DaqOverflowError (as DAQmx -200279) from then on.
    ``device_lost_after_samples``: DeviceLostError, and the outputs stop answering.
    ``stall_after_samples``: no more samples; every read waits its timeout, then DaqTimeoutError.
    """

    overflow_after_samples: int | None = None
    device_lost_after_samples: int | None = None
    stall_after_samples: int | None = None
