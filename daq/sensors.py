"""The simulated rig's transducers and the card's ADC: physical quantity → volts → 16-bit code.

The session's calibration must match these numbers (it gets them from the rig file); keeping them
in one frozen dataclass lets a test or a demo build the calibration from the same object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SimulatedSensors:
    """The transducers of the virtual rig.

    LVDTs (RDP DCT 1000A): ``lvdt_m_per_v`` (5 mm/V), the core leaves the coil beyond
    ±``lvdt_stroke_m`` so the output clips there (±5 V). Load cells read through bridge amplifiers:
    ``*_n_per_v`` and a zero offset in volts, output limited to ±``amplifier_limit_v``. The spring
    cells also carry the static preload (it is in the model's spring forces). Noise is white,
    Gaussian, in volts at the card's input.
    """

    lvdt_m_per_v: float = 0.005
    lvdt_stroke_m: float = 0.025
    lvdt_noise_v: float = 0.002
    spring_cell_n_per_v: float = 100.0
    spring_cell_zero_v: float = 0.012
    damper_cell_n_per_v: float = 50.0
    damper_cell_zero_v: float = -0.008
    load_cell_noise_v: float = 0.003
    amplifier_limit_v: float = 10.0
    monitor_noise_v: float = 0.002
    floating_input_noise_v: float = 0.001

    def lvdt_volts(self, displacement_m: FloatArray) -> FloatArray:
        clipped = np.clip(displacement_m, -self.lvdt_stroke_m, self.lvdt_stroke_m)
        return clipped / self.lvdt_m_per_v

    def spring_cell_volts(self, force_n: FloatArray) -> FloatArray:
        volts = force_n / self.spring_cell_n_per_v + self.spring_cell_zero_v
        return np.clip(volts, -self.amplifier_limit_v, self.amplifier_limit_v)

    def damper_cell_volts(self, force_n: FloatArray) -> FloatArray:
        volts = force_n / self.damper_cell_n_per_v + self.damper_cell_zero_v
        return np.clip(volts, -self.amplifier_limit_v, self.amplifier_limit_v)


def quantise(volts: FloatArray, range_v: float | FloatArray, bits: int = 16) -> FloatArray:
    """What a ``bits``-bit ADC on ±``range_v`` returns: codes −2^(bits−1) … 2^(bits−1)−1 times one
    LSB (2·range/2^bits), so an input beyond the range reads the end code. In place on ``volts``;
    ``range_v`` may be a (rows, 1) column to give every row of a block its own range."""
    half = float(1 << (bits - 1))
    lsb = np.asarray(range_v, dtype=np.float64) / half
    np.multiply(volts, 1.0 / lsb, out=volts)
    np.rint(volts, out=volts)
    np.clip(volts, -half, half - 1.0, out=volts)
    np.multiply(volts, lsb, out=volts)
    return volts
