"""Steady spin, judged over seconds: the speed has stayed within a band around one value for
``settle_s``.

A block is 50 ms: judged per block ("the speed spans < 1 % within the block"), any ramp slower
than 0.2 × the speed per second looked steady (a 300 → 1000 rpm ramp at ~740 rpm did), and the
alarms that watch steady spin stayed armed through it. Here the stretch starts at a speed and
ends as soon as any sample leaves ``tolerance`` × that speed; it is steady once it has lasted
``settle_s``. A ramp therefore counts as steady only if it moves less than ``tolerance`` in
``settle_s`` (0.5 % in 2 s: slower than 0.25 % of the speed a second).

The speed judged is where the drive takes the drum (the session's prior, exact and constant in
a hold) when the session knows it, else the speed in use (measured: a wider band, its noise).
"""

from __future__ import annotations

from rig.session.context import BlockContext
from sim import rad_s_to_rpm

# The band a steady stretch stays in: the prior is exact, a measured speed carries its noise.
PRIOR_TOLERANCE = 0.005
MEASURED_TOLERANCE = 0.01
# Below this the drum is taken as stopped: never steady.
MIN_STEADY_RPM = 1.0


class SteadySpeed:
    """Per block: whether the speed has been steady (see the module doc) for ``settle_s``."""

    def __init__(self, rate_hz: float, settle_s: float) -> None:
        self.settle_samples = round(settle_s * rate_hz)
        self.rate = float(rate_hz)
        self.reference_rpm = 0.0
        self.steady_from = 0  # first sample of the current stretch
        self._end = 0
        self.stretch = 0  # counts the stretches: a new one is a new hold

    def update(self, block: BlockContext) -> bool:
        rpm = block.expected_rpm if block.has_prior else rad_s_to_rpm(block.omega)
        tolerance = PRIOR_TOLERANCE if block.has_prior else MEASURED_TOLERANCE
        if rpm.size:
            ref = self.reference_rpm
            band = tolerance * ref
            if ref < MIN_STEADY_RPM or float(abs(rpm - ref).max()) > band:
                # A new stretch from the block's last speed (a ramp restarts it every block;
                # a hold reached mid-block starts at most a block late).
                self.reference_rpm = float(rpm[-1])
                self.steady_from = block.end_index - 1
                self.stretch += 1
        self._end = block.end_index
        return self.reference_rpm >= MIN_STEADY_RPM and self.armed

    @property
    def armed(self) -> bool:
        return (self._end - self.steady_from) >= self.settle_samples

    @property
    def steady_since_s(self) -> float:
        return self.steady_from / self.rate
