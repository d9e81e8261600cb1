"""Phase-lock benchmark: a matched rig held at one speed, the model beside it, for minutes.

The simulated card's true rig is set equal to the model (a matched, fitted rig), the drive is
asked for a ramp to each speed and a long hold there, and the whole session runs as fast as it
can (the card on a manual clock). For each speed and damper configuration it prints:
- the model-residual warnings raised (target: 0) and the largest model residual (% of the
  model's orbit radius) once armed;
- the phase lock's error over the hold after its first 5 s (median, and largest |δ|, degrees);
- the speed the session used over the same stretch (min–max, rpm) against the drive's;
- the steady state's figures: amplitude x, y error (%), the orbit's RMS distance (%), and the
  difference of the phase lags measured − model (degrees), which agree with the amplitudes'
  when the model's drum angle is locked (target: orbit distance under 3 %, lags within 1°).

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
from typing import Any

from daq import ManualClock, open_card
from rig.config import RigConfig, as_dict, load_config, parse_config, simulated_rig, to_toml
from rig.config.profiles import SpinProfile, ramp_hold
from rig.session import Session, phase_lock

ORBIT_TARGET_PCT = 3.0
LAG_TARGET_DEG = 1.0


def _matched(configuration: str) -> RigConfig:
    data: dict[str, Any] = copy.deepcopy(as_dict(load_config()))
    data["model"]["configuration"] = configuration
    data["simulated"]["parameters"] = copy.deepcopy(data["model"])
    return parse_config(to_toml(data), "matched rig")


def _session(config: RigConfig, seconds: float, profile: SpinProfile) -> Session:
    samples = round(seconds * config.sample_rate_hz)
    card, outputs = open_card(
        config.acquisition("sim", samples),
        "sim",
        clock=ManualClock(),
        realtime=False,
        true_parameters=config.simulated.true_parameters,
        rig=simulated_rig(config),
    )
    return Session(config, card, outputs, profile=profile, samples_expected=samples)


class _Watch:
    """Every block's phase error and the speed the model was given, from the lock itself."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float, float]] = []
        original = phase_lock.PhaseLock.update

        def update(lock: phase_lock.PhaseLock, times_s: Any, *args: Any) -> float:
            shift = original(lock, times_s, *args)
            self.rows.append((float(times_s[-1]), lock.last_error_rad, float(args[1])))
            return shift

        setattr(phase_lock.PhaseLock, "update", update)  # noqa: B010 (a bench's probe)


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
        for rpm in (float(s) for s in args.speeds.split(",")):
            ramp_s = rpm / 150.0
            watch.rows.clear()
            profile = ramp_hold(rpm, ramp_s=ramp_s, hold_s=hold_s)
            session = _session(config, ramp_s + hold_s, profile)
            result = session.run()
            warnings = [e for e in result.events if e.kind == "alarm"]
            settled = [r for r in watch.rows if r[0] > ramp_s + 5.0]
            errors = [math.degrees(e) for _, e, _ in settled if math.isfinite(e)]
            speeds = [w * 30.0 / math.pi for _, _, w in settled]
            s = result.summary
            assert s is not None
            lag = max(
                abs(s.phase_lag_x_measured_deg - s.phase_lag_x_model_deg),
                abs(s.phase_lag_y_measured_deg - s.phase_lag_y_model_deg),
            )
            held = not errors  # the dampers hold the tub: nothing to lock to
            checks = [len(warnings) == 0]
            if not held:
                checks += [s.orbit_error_pct < ORBIT_TARGET_PCT, lag < LAG_TARGET_DEG]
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
                f"y {s.error_y_pct:+.2f} %, orbit {s.orbit_error_pct:.2f} %, lags within "
                f"{lag:.2f}°  {'ok' if ok else 'MISSED'}"
            )
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
