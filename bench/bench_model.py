"""Model benchmark: accuracy against solve_ivp, speed, cold start, and ε convergence.

Run: python bench/bench_model.py   (prints its figures; takes about half a minute)

Targets (issue Step 1): amplitudes and E_d within 0.5 % of a tight-tolerance adaptive reference;
10 s at 600 rpm in ≤ 10 ms on one core after warm-up; ≥ 100× faster than solve_ivp at that
accuracy, side by side; a fresh process's first simulation ≤ 2 s.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import numpy as np

from sim import RigParameters, half_peak_to_peak, simulate
from sim.reference import reference_states

REPEATS = 21


def timed(fn, repeats: int = REPEATS) -> float:  # type: ignore[no-untyped-def]
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def cold_start_s() -> float:
    code = (
        "import time; t = time.perf_counter(); from sim import simulate; simulate(duration_s=10.0);"
        " print(time.perf_counter() - t)"
    )
    runs = [
        float(subprocess.check_output([sys.executable, "-c", code], text=True)) for _ in range(3)
    ]
    return statistics.median(runs)


def main() -> None:
    print("hwm-rig model benchmark (one core for the kernel; medians)")
    simulate(duration_s=1.0)  # load the compiled kernel
    for rpm in (600.0, 800.0):
        params = RigParameters()
        ours = timed(lambda rpm=rpm, params=params: simulate(params, rpm, 10.0))
        result = simulate(params, rpm, 10.0)
        start = time.perf_counter()
        reference = reference_states(params, rpm, result.trace.times_s)
        reference_s = time.perf_counter() - start
        window = result.trace.times_s >= 8.0
        errors = []
        for axis in (0, 1):
            mine = half_peak_to_peak(result.trace.states[window, axis])
            theirs = half_peak_to_peak(reference[window, axis])
            errors.append(abs(mine / theirs - 1))
        errors.append(abs(result.trace.dissipated_energy_j[-1] / reference[-1, 5] - 1))
        print(
            f"  {rpm:.0f} rpm, 1R2L, 10 s: ours {ours * 1e3:.2f} ms "
            f"({10.0 / ours:,.0f}× real time), solve_ivp DOP853 rtol 1e-10 {reference_s:.2f} s, "
            f"ratio {reference_s / ours:,.0f}×"
        )
        print(
            f"      error vs reference: amplitude x {errors[0] * 100:.4f} %, "
            f"y {errors[1] * 100:.4f} %, E_d {errors[2] * 100:.4f} %  (target ≤ 0.5 %)"
        )
        # "At that accuracy": the loosest solve_ivp tolerance whose error is as small as ours.
        ours_worst = max(errors)
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
            start = time.perf_counter()
            loose = reference_states(params, rpm, result.trace.times_s, rtol=rtol, atol=rtol * 1e-3)
            loose_s = time.perf_counter() - start
            loose_err = max(
                abs(
                    half_peak_to_peak(loose[window, 0]) / half_peak_to_peak(reference[window, 0])
                    - 1
                ),
                abs(
                    half_peak_to_peak(loose[window, 1]) / half_peak_to_peak(reference[window, 1])
                    - 1
                ),
                abs(loose[-1, 5] / reference[-1, 5] - 1),
            )
            if loose_err <= ours_worst:
                print(
                    f"      solve_ivp at our accuracy (rtol {rtol:.0e}, "
                    f"error {loose_err * 100:.4f} %):"
                    f" {loose_s:.2f} s, ratio {loose_s / ours:,.0f}× (target ≥ 100×)"
                )
                break
    print(f"  cold start (fresh process, import + first 10 s run): {cold_start_s():.2f} s (≤ 2 s)")
    print("  friction regularisation ε → 0 (600 rpm, 10 s):")
    print("      ε m/s     step µs   amp x mm   amp y mm   E_d J")
    for eps in (1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5):
        r = simulate(RigParameters(stick_velocity_m_s=eps), 600.0, 10.0)
        s = r.steady
        print(
            f"      {eps:8.0e}  {r.step_s * 1e6:8.1f}  {s.amplitude_x_m * 1e3:9.4f}  "
            f"{s.amplitude_y_m * 1e3:9.4f}  {s.dissipated_energy_j:8.3f}"
        )
    table2 = {600.0: (4.61, 5.89), 800.0: (4.48, 5.36)}
    errs = []
    for rpm, (mx, my) in table2.items():
        s = simulate(RigParameters(), rpm, 10.0).steady
        errs += [abs(s.amplitude_x_m * 1e3 / mx - 1), abs(s.amplitude_y_m * 1e3 / my - 1)]
    print(
        f"  fidelity vs Table 2 measured: MAE {np.mean(errs) * 100:.2f} % "
        "(paper's linear model 8.1 %, nonlinear 9.2 %)"
    )


if __name__ == "__main__":
    main()
