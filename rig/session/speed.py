"""Stage 2, speed: the drum's speed at every sample, from the tach, the drive's speed monitor, or
the LVDT orbit, else where the drive should have taken the drum (rig/analysis/speed/estimate.py);
the speed alarms' quantities; once per stretch, an event when the drum turns steadily at another
speed than the drive was asked for."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rig.analysis.speed.estimate import MonitorSpeed, SpeedEstimate, TachSpeed
from rig.analysis.speed.orbit import OrbitSpeed
from rig.analysis.speed.order import OrderSpeed
from rig.config import RigConfig
from rig.session.context import SPEED_TRACE, BlockContext, Report, SessionEvent
from sim import RPM_PER_RAD_S, rpm_to_rad_s

# Without a prior, the orbit's whole turns are used where they agree with the order estimate.
ORBIT_AGREEMENT = 0.03


class SpeedStage:
    name = "speed"

    def __init__(
        self,
        config: RigConfig,
        sample_rate_hz: float,
        source_channels: Sequence[str],
        *,
        drives: bool,
    ) -> None:
        settings = config.session
        self._drives = drives  # a speed error is against the drive's setpoint: only when driving
        self.trace_names = (SPEED_TRACE,) if settings.record_model else ()
        speed = config.speed_input
        self._row: int | None = None
        self.tach: TachSpeed | None = None
        self._monitor: MonitorSpeed | None = None
        if speed is not None and speed.name in source_channels:
            self._row = list(source_channels).index(speed.name)
            if speed.kind == "tach":
                self.tach = TachSpeed(speed.pulses_per_rev)
            else:
                self._monitor = MonitorSpeed(speed.volts_per_rpm)
        lx, ly = config.lvdt("x"), config.lvdt("y")
        self._ix = config.channels.index(lx) if lx else None
        self._iy = config.channels.index(ly) if ly else None
        self._orbit = (
            OrbitSpeed(
                sample_rate_hz,
                min_orbit_m=settings.min_orbit_mm * 1e-3,
                tolerance=settings.speed_tolerance,
                ramp_tolerance=settings.speed_ramp_tolerance,
                floor_rad_s=rpm_to_rad_s(settings.speed_floor_rpm),
            )
            if self._ix is not None and self._iy is not None
            else None
        )
        # Without a prior (a TDMS file): the once-per-revolution order of the LVDTs and of
        # every load cell, the orbit confirming what the cells see.
        self._order_rows: list[int] = []
        self._order: OrderSpeed | None = None
        if self._ix is not None and self._iy is not None:
            cells = [
                i
                for i, c in enumerate(config.channels)
                if c.sensor in ("spring_cell", "damper_cell")
            ]
            self._order_rows = [self._ix, self._iy, *cells]
            self._order = OrderSpeed(
                sample_rate_hz,
                orbit_rows=(0, 1),
                accel_rpm_per_s=config.drive.accel_rpm_per_s,
                brake_rpm_per_s=config.drive.brake_rpm_per_s,
            )
        self._omega_end = 0.0  # without a prior: ω handed out at the end of the last block
        self._disagreement_reported = False
        self.last: SpeedEstimate | None = None
        self.sources: set[str] = set()

    def process(self, block: BlockContext) -> Sequence[Report]:
        fallback = rpm_to_rad_s(block.expected_rpm)
        reports: list[Report] = []
        if self.tach is not None and self._row is not None:
            speed = self.tach.update(block.volts[self._row])
        elif self._monitor is not None and self._row is not None:
            speed = self._monitor.update(block.volts[self._row])
        elif self._order is not None and not block.has_prior:
            speed = self._without_prior(block)
        elif self._orbit is not None and self._ix is not None and self._iy is not None:
            speed = self._orbit.update(
                block.times_s(),
                block.si[self._ix],
                block.si[self._iy],
                fallback,
                prior=block.has_prior,
            )
            reports.extend(self._disagreement(block))
        else:
            speed = SpeedEstimate(fallback, "setpoint", False)
        block.speed = speed
        self.last = speed
        self.sources.add(speed.source)
        rpm = speed.omega_rad_s * RPM_PER_RAD_S
        block.quantities["speed_rpm"] = rpm
        if speed.source in ("tach", "monitor") and self._drives:
            # Against where the drive should have taken the drum (its ramp-limited setpoint),
            # so a ramp the drive follows is no error.
            expected = block.expected_rpm
            block.quantities["speed_error_rpm"] = lambda: np.abs(rpm - expected)
        if self.trace_names:
            block.traces[SPEED_TRACE] = rpm
        return reports

    def _without_prior(self, block: BlockContext) -> SpeedEstimate:
        """The order estimate, or where the orbit is large and steady and agrees with it (within
        ``ORBIT_AGREEMENT``) the orbit's whole turns timed, which are exact in steady spin
        (the order estimate's steady value carries the harmonics' leakage, ~0.05 %)."""
        assert self._order is not None and self._orbit is not None
        assert self._ix is not None and self._iy is not None
        times = block.times_s()
        x, y = block.si[self._ix], block.si[self._iy]
        order = self._order.update(times, block.si[self._order_rows])
        orbit = self._orbit.update(times, x, y, np.zeros(times.size))
        if (
            orbit.source == "orbit"
            and self._orbit.radius_m >= self._orbit.min_orbit_m
            and (
                order.source != "orbit" or abs(orbit.rpm - order.rpm) <= ORBIT_AGREEMENT * order.rpm
            )
        ):
            end = float(orbit.omega_rad_s[-1])
        elif order.source == "orbit":
            end = float(order.omega_rad_s[-1])
        else:
            self._omega_end = 0.0
            return SpeedEstimate(np.zeros(times.size), "setpoint", False)
        omega = np.linspace(self._omega_end, end, times.size + 1)[1:]
        self._omega_end = end
        return SpeedEstimate(omega, "orbit", True)

    def _disagreement(self, block: BlockContext) -> list[Report]:
        """Once per stretch: the drum turns steadily at another speed than the drive's."""
        orbit = self._orbit
        assert orbit is not None
        if orbit.disagreement is None:
            self._disagreement_reported = False
            return []
        if self._disagreement_reported:
            return []
        self._disagreement_reported = True
        measured, expected = orbit.disagreement
        return [
            SessionEvent(
                block.end_index - 1,
                "speed",
                f"the drum turns at {measured:.0f} rpm (LVDT orbit), not the {expected:.0f} rpm "
                "the drive was asked for; the orbit's speed is used (check the drive's setpoint "
                "scale, speed_setpoint.volts_per_rpm)",
            )
        ]
