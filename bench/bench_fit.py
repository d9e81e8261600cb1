"""`hwm fit` benchmark: the time of a fit, and the accuracy reached against the recording length.

Run: python bench/bench_fit.py   (prints its figures; a few minutes: it records its own runs of
the simulated card, 10 kS/s × 7 channels, as `hwm acquire --fast` does)

Target: a fit of two parameters (unbalance radius and damper law scale, with its leave-one-hold-
out prediction) on a 30 s recording with two holds in ≤ 30 s on one core; met with the 3x margin
the shared machine needs, i.e. ≤ 10 s here. Accuracy: the true rig of the simulated card (chosen
here, away from the nominal model and the bundled simulated rig) is recovered within 2 % (radius)
and 3 % (damper scale), with the card's noise and 16-bit quantisation, at every hold length.
"""

from __future__ import annotations

import copy
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fit_recordings import record  # beside this script

from rig.config import as_dict, load_config, parse_config, to_toml
from rig.fit import FitOptions, fit, load_recording

TARGET_S = 30.0
MARGIN = 3.0
REPEATS = 3
RADIUS_TOLERANCE = 0.02
SCALE_TOLERANCE = 0.03
# (true radius m, true damper law factor) for the accuracy table; the nominal is 0.25 m and 1.
TRUTHS = ((0.27, 0.90), (0.235, 1.18))
HOLD_LENGTHS_S = (3.0, 5.0, 10.0, 20.0)


def rig_file(radius_m: float | None, damper_scale: float | None, profile: Any, seed: int) -> Any:
    data = copy.deepcopy(as_dict(load_config()))
    data["profile"] = {"kind": "points", "times_s": profile[0], "rpm": profile[1]}
    if radius_m is not None and damper_scale is not None:
        truth = data["simulated"]["parameters"]
        truth["unbalance_radius_m"] = radius_m
        for key in ("c0", "c1", "c2"):
            truth["damper_law"][key] = data["model"]["damper_law"][key] * damper_scale
    data["simulated"]["seed"] = seed
    return parse_config(to_toml(data), "bench rig")


def two_holds(hold_s: float) -> tuple[list[float], list[float]]:
    """Ramp to 600 rpm (4 s), hold, ramp to 800 rpm (2 s), hold, ramp down (4 s)."""
    t1 = 4.0 + hold_s
    t2 = t1 + 2.0 + hold_s
    return [0.0, 4.0, t1, t1 + 2.0, t2, t2 + 4.0], [0.0, 600.0, 600.0, 800.0, 800.0, 0.0]


def speed(folder: Path) -> bool:
    # 30 s: 4 s ramp, 10 s at 600, 2 s ramp, 10 s at 800, 4 s down (the docs' example run).
    config = rig_file(None, None, two_holds(10.0), seed=0)
    path = record(config, folder / "speed.h5")
    recording = load_recording(path)
    fit([recording])  # warm-up: the compiled kernel loaded
    times, loads = [], []
    result = None
    for _ in range(REPEATS):
        start = time.perf_counter()
        recording = load_recording(path)
        loaded = time.perf_counter()
        result = fit([recording])
        times.append(time.perf_counter() - start)
        loads.append(loaded - start)
    assert result is not None
    median = statistics.median(times)
    limit = TARGET_S / MARGIN
    ok = median <= limit and result.determined
    print(
        f"fit of 2 parameters (+ leave-one-hold-out) on a {config.profile.duration_s:g} s "
        f"recording, 2 holds: {median:.2f} s median of {REPEATS} (reading "
        f"{statistics.median(loads):.2f} s), {result.evaluations} model evaluations; "
        f"target <= {TARGET_S:g} s with a {MARGIN:g}x margin (<= {limit:g} s): "
        f"{'ok' if ok else 'MISSED'}"
    )
    return ok


def accuracy(folder: Path) -> bool:
    print(
        "\naccuracy against the recording length (simulated card, 10 kS/s, two holds at 600 and "
        "800 rpm, each hold's first 2 s left out)"
    )
    print(
        f"{'true r (m)':>10} {'law ×':>6} {'hold (s)':>8} {'run (s)':>8} {'r err %':>8} "
        f"{'±1σ %':>7} {'law err %':>9} {'±1σ %':>7} {'resid. %':>9}"
    )
    all_ok = True
    for index, (radius, scale) in enumerate(TRUTHS):
        for hold in HOLD_LENGTHS_S:
            config = rig_file(radius, scale, two_holds(hold), seed=7 + index)
            path = record(config, folder / f"acc-{index}-{hold:g}.h5")
            result = fit([load_recording(path)], FitOptions(prediction=False))
            path.unlink()
            if not result.determined:
                print(f"{radius:10.3f} {scale:6.2f} {hold:8.0f}  not determined: {result.message}")
                all_ok = False
                continue
            r = result.parameters[0]
            s = result.parameters[1]
            assert r.value is not None and s.value is not None
            assert r.uncertainty is not None and s.uncertainty is not None
            r_err = (r.value / radius - 1.0) * 100.0
            s_err = (s.value / scale - 1.0) * 100.0
            ok = abs(r_err) <= RADIUS_TOLERANCE * 100 and abs(s_err) <= SCALE_TOLERANCE * 100
            all_ok &= ok
            print(
                f"{radius:10.3f} {scale:6.2f} {hold:8.0f} {config.profile.duration_s:8.0f} "
                f"{r_err:+8.3f} {r.uncertainty / radius * 100:7.3f} {s_err:+9.3f} "
                f"{s.uncertainty / scale * 100:7.3f} {result.residual_after_pct or 0:9.3f}"
                f"  {'ok' if ok else 'MISSED'}"
            )
    print(
        f"targets: radius within {RADIUS_TOLERANCE * 100:g} %, damper scale within "
        f"{SCALE_TOLERANCE * 100:g} % at every length: {'ok' if all_ok else 'MISSED'}"
    )
    return all_ok


def main() -> int:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    print("hwm fit benchmark (one core; medians)")
    with tempfile.TemporaryDirectory(prefix="bench-fit-") as tmp:
        folder = Path(tmp)
        os.environ.setdefault("HWM_CALIBRATION_DIR", str(folder / "calibration"))
        ok = speed(folder)
        ok &= accuracy(folder)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
