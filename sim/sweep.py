"""Parameter sweeps on every core.

The kernel releases the GIL (numba ``nogil``), so threads run the cases in parallel without the
cost of starting processes and loading the compiled kernel in each.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

from sim.metrics import SteadyState
from sim.parameters import ParameterError, RigParameters
from sim.run import simulate


@dataclass(frozen=True, slots=True)
class SweepCase:
    """One point of a sweep: the rig, a constant speed and a duration."""

    params: RigParameters
    rpm: float
    duration_s: float = 10.0
    label: str = ""


@dataclass(frozen=True, slots=True)
class SweepPoint:
    case: SweepCase
    steady: SteadyState


def grid_cases(
    base: RigParameters,
    *,
    theta_d_deg: Iterable[float] | None = None,
    configurations: Iterable[str] | None = None,
    rpm: Iterable[float] = (600.0,),
    duration_s: float = 10.0,
    overrides: dict[str, Iterable[float]] | None = None,
) -> list[SweepCase]:
    """Every combination of configuration × θD × speed × any other RigParameters field."""
    configs = list(configurations) if configurations is not None else [base.configuration]
    angles = list(theta_d_deg) if theta_d_deg is not None else [base.theta_d_deg]
    extra = overrides or {}
    rpm_list = [float(r) for r in rpm]
    for name in extra:
        if name not in RigParameters.__dataclass_fields__ or name in ("dampers", "damper_law"):
            raise ParameterError(f"sweep parameter {name!r}: not a numeric rig parameter")
    names = list(extra)
    value_lists = [[float(v) for v in extra[n]] for n in names]
    cases: list[SweepCase] = []
    for config in configs:
        for angle in angles:
            for speed in rpm_list:
                for values in itertools.product(*value_lists):
                    params = base.with_configuration(config, angle)
                    changes: dict[str, float] = dict(zip(names, values, strict=True))
                    if changes:
                        params = replace(params, **changes)  # type: ignore[arg-type]
                    label = f"{config} θD={angle:g}° {speed:g} rpm" + "".join(
                        f" {n}={v:g}" for n, v in changes.items()
                    )
                    cases.append(SweepCase(params, speed, duration_s, label))
    return cases


def run_sweep(
    cases: Sequence[SweepCase],
    *,
    workers: int | None = None,
    on_done: Callable[[int], None] | None = None,
    output_rate_hz: float = 1000.0,
) -> list[SweepPoint]:
    """Run every case; results in the order of ``cases``. ``on_done(n)`` after each case."""
    workers = workers or os.cpu_count() or 1

    def run(case: SweepCase) -> SweepPoint:
        result = simulate(case.params, case.rpm, case.duration_s, output_rate_hz=output_rate_hz)
        return SweepPoint(case, result.steady)

    points: list[SweepPoint] = []
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="sweep") as pool:
        for point in pool.map(run, cases):
            points.append(point)
            if on_done is not None:
                on_done(1)
    return points
