"""Benchmark: the paper's whole study, end to end (target ≤ 3 s on the 2-core machine).

The study the issue names is 84 runs of 10 s: θD 10°–45° in 1° steps × 2 speeds (72) plus
6 configurations × 2 speeds (12). Three timings:

- sweep: those 84 cases through ``run_sweep`` exactly as listed (warm kernel, median of repeats);
- study: ``run_paper_study()`` as ``hwm paper`` runs it (warm, median): the 84 cases less the 2
  that repeat the as-built rig (1R2L at 33°), plus the 22 whole-trace orbit runs for Figs. 9–13;
- render: writing report.md and the figures once (reported, not part of the target);
- cold: the study in a fresh Python process, including importing numpy/numba and loading the
  compiled kernel from numba's cache (first-run cost a user sees).

Run: ``python bench/bench_paper_study.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rig.figures.paper_report import (
    PAPER_CONFIGURATIONS,
    PAPER_SPEEDS_RPM,
    PAPER_THETA_D_DEG,
    run_paper_study,
    write_paper_report,
)
from sim import RigParameters, SweepCase, grid_cases, run_sweep

TARGET_S = 3.0

COLD_SCRIPT = """
import time
started = time.perf_counter()
from rig.figures.paper_report import run_paper_study
imported = time.perf_counter()
study = run_paper_study()
done = time.perf_counter()
print(f"{imported - started:.4f} {done - imported:.4f} {len(study.steady) + len(study.orbits)}")
"""


def paper_cases() -> list[SweepCase]:
    base = RigParameters.paper_rig("1R2L", 33.0)
    return grid_cases(base, theta_d_deg=PAPER_THETA_D_DEG, rpm=PAPER_SPEEDS_RPM) + grid_cases(
        base, configurations=PAPER_CONFIGURATIONS, rpm=PAPER_SPEEDS_RPM
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="warm repeats (default 5)")
    args = parser.parse_args()

    cases = paper_cases()
    # Warm up: compile or load the kernel once, so the warm figures time only the work.
    run_sweep(cases[:2])

    sweep_times: list[float] = []
    for _ in range(args.repeats):
        started = time.perf_counter()
        run_sweep(cases)
        sweep_times.append(time.perf_counter() - started)

    study_times: list[float] = []
    runs = 0
    for _ in range(args.repeats):
        started = time.perf_counter()
        study = run_paper_study()
        study_times.append(time.perf_counter() - started)
        runs = len(study.steady) + len(study.orbits)

    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        write_paper_report(study, Path(folder))
        render_s = time.perf_counter() - started

    cold = subprocess.run(
        [sys.executable, "-c", COLD_SCRIPT], capture_output=True, text=True, check=True
    )
    cold_import_s, cold_study_s, cold_runs = cold.stdout.split()

    sweep_median = statistics.median(sweep_times)
    study_median = statistics.median(study_times)
    print(f"cores: {os.cpu_count()}, repeats: {args.repeats}")
    print(
        f"sweep  {len(cases)} cases × 10 s (run_sweep):      median {sweep_median:.3f} s "
        f"(min {min(sweep_times):.3f}, max {max(sweep_times):.3f}); "
        f"{1e3 * sweep_median / len(cases):.1f} ms per case"
    )
    print(
        f"study  {runs} runs (run_paper_study, warm):     median {study_median:.3f} s "
        f"(min {min(study_times):.3f}, max {max(study_times):.3f})"
    )
    print(
        f"cold   {cold_runs} runs in a fresh process:        import {float(cold_import_s):.3f} s "
        f"+ study {float(cold_study_s):.3f} s = "
        f"{float(cold_import_s) + float(cold_study_s):.3f} s"
    )
    print(f"render report.md + 9 PNGs (not part of the target): {render_s:.3f} s")
    worst = max(study_median, float(cold_import_s) + float(cold_study_s))
    verdict = "within" if worst <= TARGET_S else "OVER"
    print(f"target ≤ {TARGET_S:g} s for the whole study: {verdict} (worst figure {worst:.3f} s)")
    return 0 if worst <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
