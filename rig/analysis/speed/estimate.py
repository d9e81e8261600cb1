"""The drum speed, block by block: from a tach, from the drive's speed monitor, or from the tub's
own orbit.

Without a speed sensor the LVDTs tell the speed: the unbalance turns once per revolution and, in
steady spin, drives the tub round an orbit once per revolution, so the angle of z = (x − x̄) +
i(y − ȳ) advances by 2π per revolution. ``OrbitSpeed`` unwraps that angle sample by sample; over
the last few revolutions (about 3) ω is the whole turns made divided by the time they took,
measured from one point of the orbit back to the same point. The orbit is an ellipse, not a
circle, so its angle does not advance uniformly within a revolution; timing whole turns makes that
irrelevant (a straight-line fit over a window of whole blocks would be biased by it, by 0.25 % at
600 rpm). A straight-line fit still checks that the angle rises steadily.

Whole turns give the mean speed over the window, which lags a ramp by half the window (15 % at
300 rpm on a 150 rpm/s ramp), and at low speed the tub's free vibration (x mode ≈ 0.5 Hz, y ≈
2.9 Hz, excited when the tub breaks free of its dampers) bends the orbit so that a turn can be
missed or gained. When the session drives the rig it knows where the drum should be: the setpoint
followed along the drive's ramp (``daq.drive.DriveFollower``, the *prior*). The orbit then gives
the level and the prior the shape: the estimate at the block's end is the orbit's mean speed plus
the prior's rise from its mean over the window to its end, so a ramp is followed without lag; an
estimate further than ``tolerance`` from the prior is rejected and the prior used, and the
difference between estimate and prior, which a real drive changes slowly (a belt's slip, a
setpoint scale a little off), follows its new value with a time constant of
``offset_time_constant_s`` (1.5 s). The orbit's own speed over three turns is not steady even
when the drum is: the free vibration the ramp excited beats with the forced orbit for seconds
after it (±2 % turn to turn at 300 rpm on the simulated rig), and a speed that followed it
within a few blocks split one hold into two; over 1.5 s the beat averages out (±0.3 %), and one
turn gained or missed moves the speed little. In steady spin the prior is flat, so the estimate
converges to the orbit's own mean, exact on a periodic orbit.

Without a prior (a TDMS file has no setpoint trace) the measurement is all there is.
``OrbitSpeed`` without a prior takes the angle of the position averaged over ~10 ms (so the held
tub's orbit of tens of µm is timed too), fits a parabola for its steadiness test (a ramp passes
it, noise does not), and moves the mean over whole turns to the block's end by the acceleration
the successive turns show; exact in steady spin, it loses the drum below ~300 rpm, where the
tub's free vibration bends the orbit. ``OrderSpeed`` follows the once-per-revolution order of
every channel instead (the LVDTs and the load cells: the damper cells carry the unbalance force
even while the tub is held): block means at ~250 Hz (``DECIMATED_RATE_HZ``; the drum turns at
most ~23 Hz, 1400 rpm, so a turn has 10 points and more; a 4 ms mean is a uniform delay, which
no frequency feels, and its first null falls on the decimated rate, so little folds into the
spin band), the chirp over the last three turns with the largest share of the channels' power,
found near the last speed within the drive's acceleration limits, and a phase loop that hands
back a turn missed at a change of ramp (``OrderSpeed`` says how). The session's speed stage
uses the order and, where the orbit is large and its whole turns agree, the orbit's timing.

A tub held by its friction dampers (at rest, during the slow distribution phase of a spin-up)
does not orbit: its LVDTs show noise, whose angle turns at random. The estimate is trusted only
while the orbit radius exceeds ``min_orbit_m`` and the fitted angle rises steadily; otherwise the
caller's fallback is used (the commanded speed: the drive follows its setpoint), and the result
says which source was used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from sim import RPM_PER_RAD_S

FloatArray = npt.NDArray[np.float64]
TWO_PI = 2.0 * math.pi

SpeedSource = Literal["tach", "monitor", "orbit", "setpoint"]


@dataclass(frozen=True, slots=True)
class SpeedEstimate:
    """ω at every sample of a block (rad/s), the source it came from, and its value at the end."""

    omega_rad_s: FloatArray
    source: SpeedSource
    measured: bool  # from the rig itself (tach, monitor, orbit) rather than the setpoint

    @property
    def rpm(self) -> float:
        return float(self.omega_rad_s[-1]) * RPM_PER_RAD_S if self.omega_rad_s.size else 0.0


class TachSpeed:
    """A counter's pulse frequency (Hz) → ω; a tach reading 0 Hz means the drum stopped."""

    def __init__(self, pulses_per_rev: float) -> None:
        self._factor = TWO_PI / pulses_per_rev

    def update(self, hz: FloatArray) -> SpeedEstimate:
        return SpeedEstimate(np.maximum(hz, 0.0) * self._factor, "tach", True)


class MonitorSpeed:
    """The drive's analog speed monitor (V) → ω."""

    def __init__(self, volts_per_rpm: float) -> None:
        self._factor = 1.0 / (volts_per_rpm * RPM_PER_RAD_S)

    def update(self, volts: FloatArray) -> SpeedEstimate:
        return SpeedEstimate(np.maximum(volts, 0.0) * self._factor, "monitor", True)
