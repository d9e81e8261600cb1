"""Drift benchmark: a fitted rig whose damper weakens is flagged, and a matched one is not.

The bundled rig file's simulated card (its truth: r × 1.04, the damper law × 1.1) is recorded
with holds at 400, 600 and 800 rpm and fitted with `hwm fit --save` (the radius and the damper
scale), which marks its model as fitted with the scatter of every drift figure. With that rig
file, on the simulated card at 10 kS/s, run as fast as it goes (a manual clock):

- **detection**: at each hold speed 400–800 rpm, each damper in turn is made weaker
  (`[simulated.wear]`, at once, 10 s into the hold) by 10 % and by 15 %; the delay from the
  change to the first `drift` event, and whether that event names the damper that changed and
  no figure of another damper decides (the force phase of the worn damper's axis may: the
  cells on one axis share its velocity, so it is theirs together) (targets: 10 % within 30 s,
  15 % within 10 s, attributed);
- **false alarms**: one run of an hour (`--hour-s`) of the fitted rig unchanged through holds of
  200–800 rpm (60–120 s each, in a seeded random order) with the drive's ramps between them:
  the drift events and alarm events raised (target: 0 and 0).

Run: python bench/bench_drift.py [--hour-s 3600] [--speeds 400,500,600,700,800]
[--dampers damper_r1,damper_l1,damper_l2]. Each figure is printed with ok or MISSED; the exit
code is 1 if any was missed. The whole takes ~10 minutes of one core here.
"""

from __future__ import annotations

import argparse
import copy
import random
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from daq import ManualClock
from recordings import RecordingMetadata
from rig.config import RigConfig, as_dict, load_config, parse_config, to_toml
from rig.config.profiles import SpinProfile
from rig.fit import FitOptions, base_rig_config, fit, fitted_rig_text, load_recording
from rig.session import RecordingPlan, Session
from rig.session.device import open_device

TARGETS_S = {0.90: 30.0, 0.85: 10.0}
ACCEL_RPM_S = 150.0  # the bundled [drive]


def _session(config: RigConfig, profile: SpinProfile, out: Path | None = None) -> Session:
    samples = round(profile.duration_s * config.sample_rate_hz)
    # the simulated card with the rig file's truth and seed, as fast as it can go
    card, outputs = open_device(config, "sim", samples, realtime=False, clock=ManualClock())
    plan = None
    if out is not None:
        meta = RecordingMetadata(
            source=card.description, simulated=True, config_text=to_toml(as_dict(config))
        )
        plan = RecordingPlan(out, meta)
    return Session(config, card, outputs, profile=profile, samples_expected=samples, recording=plan)


def _fitted_rig(folder: Path) -> str:
    """The bundled rig recorded at 400, 600 and 800 rpm and fitted: the fitted rig file."""
    config = load_config()
    times, rpm = [0.0], [0.0]
    t = 0.0
    for speed in (400.0, 600.0, 800.0):
        t += (speed - rpm[-1]) / ACCEL_RPM_S + 0.5
        times.append(t)
        rpm.append(speed)
        t += 10.0
        times.append(t)
        rpm.append(speed)
    out = folder / "fit.h5"
    result = _session(config, SpinProfile("fit", tuple(times), tuple(rpm)), out).run()
    assert result.ok, result.error
    recording = load_recording(out)
    fitted = fit([recording], FitOptions())
    assert fitted.determined, fitted.message
    text = fitted_rig_text(base_rig_config(out, None), fitted, [str(out)], datetime.now(UTC))
    print(f"fitted: {fitted.message}")
    mark = parse_config(text).model_fit
    assert mark is not None
    worst = max(mark.drift.items(), key=lambda item: item[1].scatter_pct)
    print(
        f"  the fit's scatter per revolution: {min(n.scatter_pct for n in mark.drift.values()):.3f}"
        f"–{worst[1].scatter_pct:.3f} % ({worst[0]} largest)"
    )
    return text


def _with(text: str, change: Any) -> RigConfig:
    data = copy.deepcopy(as_dict(parse_config(text)))
    change(data)
    return parse_config(to_toml(data), "bench rig")


def _cells(event: Any) -> list[str]:
    """The damper cells a drift event names ("damper_l1 and damper_l2 (one axis): ...")."""
    head = event.message.split(":", 1)[0].removesuffix(" (one axis)")
    return head.replace(" and ", ", ").split(", ")


def _detection(text: str, speeds: list[float], dampers: list[str]) -> bool:
    missed = False
    print("detection (first drift event after the change; attributed: it names the damper)")
    for factor, target_s in TARGETS_S.items():
        delays: list[float] = []
        for speed in speeds:
            for damper in dampers:
                reach = speed / ACCEL_RPM_S + 0.5
                change_s = reach + 10.0
                end_s = change_s + target_s + 5.0

                wear = {damper: {"factor": factor, "from_s": change_s}}

                def change(data: dict[str, Any], w: dict[str, Any] = wear) -> None:
                    data["simulated"]["wear"] = w

                config = _with(text, change)
                profile = SpinProfile("hold", (0.0, reach, end_s), (0.0, speed, speed))
                result = _session(config, profile).run()
                drift = [e for e in result.events if e.kind == "drift"]
                before = [e for e in drift if e.sample_index / config.sample_rate_hz < change_s]
                first = next(
                    (e for e in drift if e.sample_index / config.sample_rate_hz >= change_s), None
                )
                # Another damper's figure deciding, unless the figure is of the worn damper's
                # axis (its force phase is all the axis's cells': they share the velocity).
                others = [
                    e for e in drift if e.message.startswith("damper_") and damper not in _cells(e)
                ]
                delay = (
                    first.sample_index / config.sample_rate_hz - change_s
                    if first is not None
                    else float("inf")
                )
                attributed = first is not None and first.message.startswith(damper + ":")
                ok = delay <= target_s and attributed and not others and not before
                missed |= not ok
                delays.append(delay)
                what = first.message if first is not None else "no drift event"
                print(
                    f"  {damper} × {factor:.2f} at {speed:.0f} rpm: {delay:5.2f} s "
                    f"(target ≤ {target_s:g} s); {what}; other dampers {len(others)}, before "
                    f"the change {len(before)}  {'ok' if ok else 'MISSED'}"
                )
                for event in [*others, *before]:
                    print(f"      also: {event.message}")
        print(
            f"  {round((1 - factor) * 100)} % weaker: detection delay {min(delays):.2f}–"
            f"{max(delays):.2f} s over {len(delays)} runs (target ≤ {target_s:g} s)"
        )
    return missed


def _false_alarms(text: str, hour_s: float, seed: int) -> bool:
    rng = random.Random(seed)
    times, rpm = [0.0], [0.0]
    t = 0.0
    speeds = [200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0]
    while t < hour_s:
        speed = rng.choice([s for s in speeds if s != rpm[-1]])
        ramp = abs(speed - rpm[-1]) / ACCEL_RPM_S + 0.5
        t += ramp
        times.append(t)
        rpm.append(speed)
        t += rng.uniform(60.0, 120.0)
        times.append(t)
        rpm.append(speed)
    config = parse_config(text)
    started = time.process_time()
    result = _session(config, SpinProfile("hour", tuple(times), tuple(rpm))).run()
    cpu = time.process_time() - started
    drift = [e for e in result.events if e.kind == "drift"]
    alarms = [e for e in result.events if e.kind == "alarm"]
    holds = len(result.drift)
    revolutions = sum(h.revolutions for h in result.drift)
    ok = not drift and not alarms and result.ok
    print(
        f"false alarms: {t / 60:.0f} min of the fitted rig, {len(times) // 2} holds of 200–800 "
        f"rpm with ramps ({holds} watched, {revolutions} revolutions tested): {len(drift)} drift "
        f"events, {len(alarms)} alarms (target 0 and 0; {cpu:.0f} s of CPU)  "
        f"{'ok' if ok else 'MISSED'}"
    )
    for event in drift + alarms:
        print(f"    {event.sample_index / config.sample_rate_hz:.1f} s: {event.message}")
    return not ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--hour-s", type=float, default=3600.0)
    parser.add_argument("--speeds", default="400,500,600,700,800")
    parser.add_argument("--dampers", default="damper_r1,damper_l1,damper_l2")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        text = _fitted_rig(Path(folder))
    missed = _detection(text, [float(s) for s in args.speeds.split(",")], args.dampers.split(","))
    missed |= _false_alarms(text, args.hour_s, args.seed)
    print("all targets met" if not missed else "MISSED a target")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
