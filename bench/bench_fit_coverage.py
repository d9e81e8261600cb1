"""`hwm fit` benchmark: does the stated uncertainty cover the truth?

Run: python bench/bench_fit_coverage.py [--seeds 20] [--rate 10000]   (prints its figures; a
few minutes: it records its own runs of the simulated card, as `hwm acquire --fast` does)

Target: over ``--seeds`` simulated recordings of one true rig away from the nominal model
(radius, damper law, spring stiffness and θD all off), each fitted with those four parameters
free, every parameter's truth lies within ±2σ of its fitted value in at least 90 % of them.
Each seed is the card's noise and a start of the spin profile shifted by a fraction of a sample
(where the damper cells' Coulomb switch falls against the sample grid: the error the stated
uncertainty must cover, docs/fit.md). The linearised σ is printed beside it for comparison.
Exits 1 on a miss.
"""

from __future__ import annotations

import argparse
import copy
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fit_recordings import record  # beside this script

from rig.config import as_dict, load_config, parse_config, to_toml
from rig.fit import FitOptions, fit, load_recording

TARGET_COVERAGE = 0.90
PARAMETERS = ("unbalance_radius_m", "damper_law_scale", "spring_stiffness_n_m", "theta_d_deg")
# The true rig: nominal r 0.25 m, law × 1, k 5500 N/m, θD 33°.
TRUTH = {
    "unbalance_radius_m": 0.27,
    "damper_law_scale": 0.90,
    "spring_stiffness_n_m": 5800.0,
    "theta_d_deg": 34.0,
}
# Holds at 600 and 800 rpm after a spin-up from rest, each long enough to settle and compare.
PROFILE = ((0.0, 4.0, 8.5, 9.5, 14.0), (0.0, 600.0, 600.0, 800.0, 800.0))
# Sub-sample shifts of the profile: the golden ratio's multiples, spread evenly over a sample.
GOLDEN = 0.6180339887498949


def rig_file(seed: int, rate_hz: float) -> Any:
    data = copy.deepcopy(as_dict(load_config()))
    data["device"]["sample_rate_hz"] = rate_hz
    data["device"]["block_size"] = round(rate_hz / 10)
    shift = ((seed * GOLDEN) % 1.0) / rate_hz
    times = [PROFILE[0][0]] + [t + shift for t in PROFILE[0][1:]]
    data["profile"] = {"kind": "points", "times_s": times, "rpm": list(PROFILE[1])}
    truth = data["simulated"]["parameters"]
    truth["unbalance_radius_m"] = TRUTH["unbalance_radius_m"]
    for key in ("c0", "c1", "c2"):
        truth["damper_law"][key] = data["model"]["damper_law"][key] * TRUTH["damper_law_scale"]
    truth["spring_stiffness_n_m"] = TRUTH["spring_stiffness_n_m"]
    truth["theta_d_deg"] = TRUTH["theta_d_deg"]
    data["simulated"]["seed"] = seed
    return parse_config(to_toml(data), "bench rig")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--rate", type=float, default=10_000.0, help="card rate, S/s")
    args = parser.parse_args(argv)
    inside = dict.fromkeys(PARAMETERS, 0)
    inside_linearised = dict.fromkeys(PARAMETERS, 0)
    fitted = 0
    print(f"{args.seeds} seeds at {args.rate:g} S/s, truth {TRUTH}")
    print(f"{'seed':>4}  " + "  ".join(f"{name[:18]:>30}" for name in PARAMETERS))
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            started = time.perf_counter()
            path = record(rig_file(seed, args.rate), Path(tmp) / f"seed{seed}.h5")
            result = fit([load_recording(path)], FitOptions(PARAMETERS, prediction=False))
            path.unlink()
            if not result.determined:
                print(f"{seed:>4}  not determined: {result.message}")
                continue
            fitted += 1
            cells = []
            for p in result.parameters:
                # (getattr: the same figures from a version without the bootstrap.)
                linearised_sigma = getattr(p, "linearised_uncertainty", p.uncertainty)
                assert p.value is not None and p.uncertainty and linearised_sigma
                error = p.value - TRUTH[p.name]
                z = error / p.uncertainty
                z_linearised = error / linearised_sigma
                inside[p.name] += abs(z) <= 2.0
                inside_linearised[p.name] += abs(z_linearised) <= 2.0
                cells.append(
                    f"{error:+10.3g} σ {p.uncertainty:8.2g} z {z:+5.1f}/{z_linearised:+5.1f}"
                )
            took = time.perf_counter() - started
            print(f"{seed:>4}  " + "  ".join(cells) + f"  ({took:.1f} s)", flush=True)
    print("coverage (truth within ±2σ), stated σ (bootstrap) and linearised σ:")
    ok = fitted == args.seeds
    for name in PARAMETERS:
        share = inside[name] / args.seeds
        linearised = inside_linearised[name] / args.seeds
        met = share >= TARGET_COVERAGE
        ok = ok and met
        print(
            f"  {name:24} {share * 100:5.0f} %   linearised {linearised * 100:5.0f} %"
            f"   {'ok' if met else 'MISSED'} (target {TARGET_COVERAGE * 100:.0f} %)"
        )
    if fitted < args.seeds:
        print(f"  {args.seeds - fitted} seed(s) not determined: MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
