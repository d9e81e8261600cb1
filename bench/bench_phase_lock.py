"""Phase-lock benchmark: a matched rig held at one speed, the model beside it, for minutes.

The simulated card's true rig is set equal to the model (a matched, fitted rig), the drive is
asked for a ramp to each speed and a long hold there, and the whole session runs as fast as it
can (the card on a manual clock). For each speed and damper configuration it prints:
- the model-residual warnings raised (target: 0) and the largest model residual (% of the
  model's orbit radius) once armed;
- the phase lock's error over the hold after its first 5 s (median, and largest |δ|, degrees);
- the speed the session used over the same stretch (min–max, rpm) against the drive's;
- the steady state's figures: amplitude x, y error (%), the orbit's RMS distance (%) with the
  part of it the LVDTs' noise accounts for and what is left beyond it, and the difference of
  the phase lags measured − model (degrees), which agree with the amplitudes' when the model's
  drum angle is locked (target: orbit distance beyond the noise under 3 %, lags within 1°).

The rig is matched, so what separates the measurement from the model at steady state is the
simulated sensors' noise, not the model: with the noise off (``SimulatedSensors`` with zero
noise) the same 1-minute hold gives x +0.06 %, y +0.02 %, orbit 0.07 % at 200 rpm 1R2L and
x +0.03 %, y +0.03 %, orbit 0.04 % at 300 rpm 2R4L; with it, x −2.1 %, y −3.2 %, orbit 3.26 %
and x −0.9 %, y −1.5 %, orbit 1.77 %. The speeds the model and the true rig turn at are the
same over the hold (the prior is exact; the last block is the drive leaving the hold as the
profile ramps down, for both).

- The orbit's RMS distance is taken on the raw LVDT samples (rig/analysis/comparison.py), so
  the noise, σ a sample per axis (10 µm: 2 mV at 5 mm/V, and the ADC's step), adds √2·σ to it
  in quadrature: 14 µm of a 0.43 × 0.28 mm orbit at 200 rpm (model RMS radius ≈ 0.43 mm) is
  3.3 % by itself, whatever the model does. The target is on what is left beyond that floor,
  √(orbit² − floor²), the floor computed from the rig's sensors and the model's RMS radius over
  the summary's revolutions; the raw figure and the floor are printed beside it.
- The amplitudes are half the peak-to-peak of the 1 ms moving average (3.2 µm of noise left),
  which the noise raises by the largest of the noise values where the signal is near its
  extremes: at 200 rpm 1R2L the tub rests stuck at each end of its travel for ~22 % of a turn,
  and the measured amplitudes read +9 µm (2.9 σ of the averaged noise: 2.1 % of x, 3.2 % of y);
  at 300 rpm 2R4L +8 µm (0.9 %, 1.5 %); at 600 rpm, 0.02 %. They are printed, not judged:
  their bias is the measurement's, and the same in the paper's rig with its own LVDTs.

Run: python bench/bench_phase_lock.py [--minutes 5] [--speeds 200,300,400,600,800]
[--configurations 1R2L,2R4L]; each target is printed with ok or MISSED, and the exit code is 1
if any was missed. 5 minutes at each of 5 speeds and 2 configurations is 50 minutes of rig
time, about 3–6 minutes of CPU here.
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics
import sys
from collections import deque
from typing import Any

import numpy as np

from daq import ManualClock
from rig.config import RigConfig, as_dict, load_config, parse_config, simulated_rig, to_toml
from rig.config.profiles import SpinProfile, ramp_hold
from rig.session import Session, phase_lock
from rig.session.device import open_device

ORBIT_TARGET_PCT = 3.0
LAG_TARGET_DEG = 1.0
# The model's points kept for its RMS radius over the summary's revolutions (the last ~2 s).
KEPT_S = 10.0


def _matched(configuration: str) -> RigConfig:
    data: dict[str, Any] = copy.deepcopy(as_dict(load_config()))
    data["model"]["configuration"] = configuration
    data["simulated"]["parameters"] = copy.deepcopy(data["model"])
    return parse_config(to_toml(data), "matched rig")


def _session(config: RigConfig, seconds: float, profile: SpinProfile) -> Session:
    samples = round(seconds * config.sample_rate_hz)
    # the simulated card with the rig file's truth and seed, as fast as it can go
    card, outputs = open_device(config, "sim", samples, realtime=False, clock=ManualClock())
    return Session(config, card, outputs, profile=profile, samples_expected=samples)


def _lvdt_noise_m(config: RigConfig) -> float:
    """σ of one raw LVDT sample, m: the simulated sensor's noise and the ADC's step (uniform)."""
    sensors = simulated_rig(config).sensors
    lvdt = config.lvdt("x")
    assert lvdt is not None
    step_v = 2.0 * lvdt.range_v / 2**16
    return math.hypot(sensors.lvdt_noise_v, step_v / math.sqrt(12.0)) * sensors.lvdt_m_per_v


class _Watch:
    """Every block's phase error and the speed the model was given, from the lock itself, and
    the model's positions over the last ``KEPT_S`` (the integrated points the lock sees)."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float, float]] = []
        self.model: deque[Any] = deque()
        original = phase_lock.PhaseLock.update

        def update(lock: phase_lock.PhaseLock, times_s: Any, *args: Any) -> float:
            shift = original(lock, times_s, *args)
            self.rows.append((float(times_s[-1]), lock.last_error_rad, float(args[1])))
            self.model.append(np.vstack((times_s, *args[3])))
            while self.model and self.model[0][0, -1] < times_s[-1] - KEPT_S:
                self.model.popleft()
            return shift

        setattr(phase_lock.PhaseLock, "update", update)  # noqa: B010 (a bench's probe)

    def clear(self) -> None:
        self.rows.clear()
        self.model.clear()

    def model_radius_m(self, start_s: float, end_s: float) -> float:
        """The model's RMS radius about its centre from ``start_s`` to ``end_s``."""
        points = np.hstack(self.model)
        inside = points[1:, (points[0] >= start_s) & (points[0] < end_s)]
        assert inside.shape[1] and points[0, 0] <= start_s, "the summary's window was not kept"
        centred = inside - inside.mean(axis=1, keepdims=True)
        return math.sqrt(float(np.mean(np.sum(centred * centred, axis=0))))


def beyond_noise_pct(orbit_pct: float, floor_pct: float) -> float:
    """The orbit's RMS distance left beyond the noise's share (independent: in quadrature)."""
    return math.sqrt(max(orbit_pct * orbit_pct - floor_pct * floor_pct, 0.0))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--speeds", default="200,300,400,600,800")
    parser.add_argument("--configurations", default="1R2L,2R4L")
    args = parser.parse_args()
    hold_s = args.minutes * 60.0
    missed = False
    watch = _Watch()
    print(
        f"matched rig, {args.minutes:g} min at each speed; after the first 5 s of the hold: "
        "phase error, speed used; steady state at the end"
    )
    for configuration in args.configurations.split(","):
        config = _matched(configuration)
        noise_m = _lvdt_noise_m(config)
        for rpm in (float(s) for s in args.speeds.split(",")):
            ramp_s = rpm / 150.0
            watch.clear()
            profile = ramp_hold(rpm, ramp_s=ramp_s, hold_s=hold_s)
            session = _session(config, ramp_s + hold_s, profile)
            result = session.run()
            warnings = [e for e in result.events if e.kind == "alarm"]
            # After the first 5 s of the hold, to its end: the last block is the drive leaving
            # the hold (the profile's ramp down), for the true rig and the model alike.
            settled = [r for r in watch.rows[:-1] if r[0] > ramp_s + 5.0]
            errors = [math.degrees(e) for _, e, _ in settled if math.isfinite(e)]
            speeds = [w * 30.0 / math.pi for _, _, w in settled]
            s = result.summary
            assert s is not None
            lag = max(
                abs(s.phase_lag_x_measured_deg - s.phase_lag_x_model_deg),
                abs(s.phase_lag_y_measured_deg - s.phase_lag_y_model_deg),
            )
            held = not errors  # the dampers hold the tub: nothing to lock to
            radius_m = watch.model_radius_m(s.start_time_s, s.end_time_s)
            # A held tub's model stands still: no radius, and no orbit to judge.
            floor_pct = math.sqrt(2.0) * noise_m / radius_m * 100.0 if radius_m else math.nan
            beyond_pct = beyond_noise_pct(s.orbit_error_pct, floor_pct)
            checks = [len(warnings) == 0]
            if not held:
                checks += [beyond_pct < ORBIT_TARGET_PCT, lag < LAG_TARGET_DEG]
            ok = all(checks)
            missed |= not ok
            phase = (
                f"phase {statistics.median(errors):+.2f}° (|δ| ≤ {max(map(abs, errors)):.2f}°)"
                if errors
                else "phase: nothing to lock to (the tub is held)"
            )
            print(
                f"{configuration} {rpm:5.0f} rpm: {len(warnings)} residual warnings; {phase}; "
                f"speed {min(speeds):.2f}–{max(speeds):.2f} rpm; x {s.error_x_pct:+.2f} %, "
                f"y {s.error_y_pct:+.2f} %, orbit {s.orbit_error_pct:.2f} % (noise "
                f"{floor_pct:.2f} %, beyond it {beyond_pct:.2f} %), lags within {lag:.2f}°  "
                f"{'ok' if ok else 'MISSED'}"
            )
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
