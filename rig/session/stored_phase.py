"""The model's drum angle as a recording keeps it: wrapped to [0, 2π), and unwrapped again when
a recording is played back.

A recording's traces are float32 (docs/recording-format.md). The unwrapped angle grows by 2π a
revolution, and float32 resolves it ever more coarsely: after 10 minutes at 800 rpm (~5·10⁴ rad)
to 0.004 rad, half a sample's advance at 10 kS/s; after an hour to 0.03 rad (1.7°, four samples),
so a played-back run cut its revolutions up to four samples late and read its phase lag wrong by
as much. Wrapped, the angle keeps float32's resolution at 2π (5·10⁻⁷ rad) for any length of run.
Recordings of format 1.0 and 1.1 hold the unwrapped angle; ``PhaseUnwrapper`` reads both.
"""

from __future__ import annotations

import math

import numpy as np

from rig.session.context import FloatArray

TWO_PI = 2.0 * math.pi


def wrapped_phase(phase_rad: FloatArray) -> FloatArray:
    """The angle to record: ``phase_rad`` modulo 2π."""
    return np.mod(phase_rad, TWO_PI)


class PhaseUnwrapper:
    """A recorded angle, block after consecutive block, made continuous again by ``np.unwrap``
    (a turn added wherever it falls back by more than π from one sample to the next: the model's
    drum advances by well under π a sample at any rate and speed the rig runs), each block
    continued from the last angle of the one before. An angle recorded unwrapped never falls
    back, and comes out as it went in. NaN (no model trace there) stays NaN and does not break
    the count."""

    def __init__(self) -> None:
        self._last = math.nan  # the last finite angle handed out, unwrapped

    def unwrap(self, recorded: FloatArray) -> FloatArray:
        values = np.asarray(recorded, dtype=np.float64)
        out = np.full(values.shape, np.nan)
        finite = np.isfinite(values)
        held = values[finite]  # each compared with the last finite value before it
        if held.size == 0:
            return out
        before = () if math.isnan(self._last) else (self._last,)
        unwrapped = np.unwrap(np.concatenate((before, held)))[len(before) :]
        out[finite] = unwrapped
        self._last = float(unwrapped[-1])
        return out
