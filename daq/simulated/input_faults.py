"""What a dead or miswired sensor puts on an analog input of the simulated card, so that
``hwm selftest`` can be shown (and a technician trained) to find each by channel name.

- ``railed``: the input at the end of its range (a broken lead to a conditioner that saturates,
  a sensor beyond its stroke): every sample the converter's end code.
- ``flat``: a dead sensor or conditioner: its output frozen at one value, no noise at all.
- ``floating``: an input whose sensor is unplugged: large noise and a mean that wanders (a
  random walk), within the input's range.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from daq.errors import DaqConfigurationError
from daq.sensors import FloatArray

INPUT_FAULTS: tuple[str, ...] = ("railed", "flat", "floating")

# A floating input's pickup: white noise of 0.2 V rms (60 times a healthy sensor's few mV) on a
# mean that wanders by 0.5 V in a second.
FLOATING_NOISE_V = 0.2
FLOATING_WANDER_V_PER_SQRT_S = 0.5


class InputFaults:
    """Applies the faults of ``faults`` (physical channel → fault) to the rows of the analog
    inputs ``physical_channels`` (each on ±``ranges_v``), block after block, before the ADC."""

    def __init__(
        self,
        faults: Mapping[str, str],
        physical_channels: tuple[str, ...],
        ranges_v: FloatArray,
        *,
        sample_rate_hz: float,
        seed: int,
    ) -> None:
        for physical, fault in faults.items():
            if fault not in INPUT_FAULTS:
                raise DaqConfigurationError(
                    f"input fault on {physical}: {fault!r} is not one of {', '.join(INPUT_FAULTS)}"
                )
        self._rows = [
            (row, faults[physical], float(ranges_v[row, 0]))
            for row, physical in enumerate(physical_channels)
            if physical in faults
        ]
        # Its own generator: a fault leaves the healthy inputs' samples as they were.
        self._rng = np.random.default_rng([seed, len(self._rows)])
        self._step_v = FLOATING_WANDER_V_PER_SQRT_S / np.sqrt(sample_rate_hz)
        self._held: dict[int, float] = {}
        self._wander: dict[int, float] = {}

    def apply(self, analog: FloatArray) -> None:
        """Overwrite the faulty rows of ``analog`` (volts at the input, noise included)."""
        n = analog.shape[1]
        if n == 0:
            return
        for row, fault, range_v in self._rows:
            if fault == "railed":
                analog[row] = 2.0 * range_v  # the converter clips it to its end code
            elif fault == "flat":
                analog[row] = self._held.setdefault(row, float(analog[row, 0]))
            else:
                start = self._wander.get(row, 0.0)
                steps = self._rng.standard_normal(n) * self._step_v
                wander = start + np.cumsum(steps)
                # Reflected back into the range, so it wanders but does not rail.
                limit = 0.8 * range_v
                wander = limit - np.abs((wander + limit) % (4 * limit) - 2 * limit)
                self._wander[row] = float(wander[-1])
                analog[row] = wander + self._rng.standard_normal(n) * FLOATING_NOISE_V
