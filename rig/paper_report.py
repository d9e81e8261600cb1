"""`hwm paper`: reproduce the paper's studies with our model and write a Markdown + PNG report.

Two halves, kept apart so tests can check the numbers without drawing anything:

- ``run_paper_study(spec)`` is the computation: the θD sweep (Fig. 8), the configuration sweep
  (Fig. 11), Table 2 and the orbit traces (Figs. 9, 10, 12, 13). It returns a ``PaperStudy``.
- ``write_paper_report(study, out_dir)`` renders the figures with matplotlib's Agg canvas (no
  pyplot, so no global figure state and no GUI backend) and writes ``report.md``.

The discussion in the report is computed from the study's numbers by ``discuss(study)``: a claim
is called confirmed or not by what the model gives, never by a fixed sentence.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sim import (
    RigParameters,
    SteadyState,
    SweepCase,
    parse_configuration,
    run_sweep,
    simulate,
)
from sim.metrics import STABLE_DRIFT_FRACTION, STABLE_REPEATABILITY

FloatArray = npt.NDArray[np.float64]

PAPER_SPEEDS_RPM: tuple[float, ...] = (600.0, 800.0)
PAPER_THETA_D_DEG: tuple[float, ...] = tuple(float(a) for a in range(10, 46))
PAPER_CONFIGURATIONS: tuple[str, ...] = ("1R1L", "1R2L", "2R2L", "3R3L", "2R4L", "2R5L")
PAPER_ORBIT_THETA_D_DEG: tuple[float, ...] = (10.0, 20.0, 30.0, 33.0, 40.0, 45.0)
# The paper's suitable set (its Section 5): the other configurations are implied not to be.
PAPER_SUITABLE_CONFIGURATIONS: tuple[str, ...] = ("1R1L", "1R2L", "2R2L", "3R3L")
PAPER_RIG_CONFIGURATION = "1R2L"
PAPER_RIG_THETA_D_DEG = 33.0

# Table 2 of the paper, amplitudes in mm (half the peak-to-peak), keyed (rpm, axis).
TABLE2_MEASURED_MM: dict[tuple[float, str], float] = {
    (600.0, "x"): 4.61,
    (600.0, "y"): 5.89,
    (800.0, "x"): 4.48,
    (800.0, "y"): 5.36,
}
TABLE2_PAPER_LINEAR_MM: dict[tuple[float, str], float] = {
    (600.0, "x"): 4.57,
    (600.0, "y"): 4.85,
    (800.0, "x"): 4.58,
    (800.0, "y"): 4.73,
}
TABLE2_PAPER_NONLINEAR_MM: dict[tuple[float, str], float] = {
    (600.0, "x"): 5.04,
    (600.0, "y"): 6.45,
    (800.0, "x"): 4.93,
    (800.0, "y"): 5.78,
}
# The E_d values the paper quotes in its text for Fig. 8 (θD → value at 10 s, "J").
PAPER_FIG8_ED: dict[float, dict[float, float]] = {
    600.0: {10.0: 8.16, 33.0: 7.38, 40.0: 8.18},
    800.0: {10.0: 7.20, 33.0: 6.85, 40.0: 11.6},
}
# Below this relative spread over θD, E_d is called insensitive to the inclination.
ED_FLAT_FRACTION = 0.05

MODEL_NAMES = ("paper linear", "paper nonlinear", "ours")


@dataclass(frozen=True, slots=True)
class StudySpec:
    """What to run. The defaults are the paper's whole study; tests pass a coarse grid."""

    duration_s: float = 10.0
    speeds_rpm: tuple[float, ...] = PAPER_SPEEDS_RPM
    theta_d_deg: tuple[float, ...] = PAPER_THETA_D_DEG
    configurations: tuple[str, ...] = PAPER_CONFIGURATIONS
    orbit_theta_d_deg: tuple[float, ...] = PAPER_ORBIT_THETA_D_DEG
    base: RigParameters = field(default_factory=RigParameters.paper_rig)
    workers: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration = {self.duration_s!r} s: must be a finite number > 0")
        if not self.speeds_rpm or not self.theta_d_deg or not self.configurations:
            raise ValueError("a study needs at least one speed, one θD and one configuration")
        for config in self.configurations:
            parse_configuration(config)

    def sweep_keys(self) -> list[CaseKey]:
        """Every steady-state case, each once: θD grid ∪ configuration grid ∪ Table 2's rig."""
        keys: list[CaseKey] = []
        for rpm in self.speeds_rpm:
            keys += [CaseKey(self.base.configuration, a, rpm) for a in self.theta_d_deg]
            keys += [CaseKey(c, self.base.theta_d_deg, rpm) for c in self.configurations]
            keys += [CaseKey(PAPER_RIG_CONFIGURATION, PAPER_RIG_THETA_D_DEG, rpm)]
        return list(dict.fromkeys(keys))

    def orbit_keys(self) -> list[CaseKey]:
        keys: list[CaseKey] = []
        for rpm in self.speeds_rpm:
            keys += [CaseKey(self.base.configuration, a, rpm) for a in self.orbit_theta_d_deg]
            keys += [CaseKey(c, self.base.theta_d_deg, rpm) for c in self.configurations]
        return list(dict.fromkeys(keys))

    @property
    def n_runs(self) -> int:
        return len(self.sweep_keys()) + len(self.orbit_keys())


@dataclass(frozen=True, slots=True)
class CaseKey:
    configuration: str
    theta_d_deg: float
    rpm: float

    @property
    def label(self) -> str:
        return f"{self.configuration} θD={self.theta_d_deg:g}° {self.rpm:g} rpm"


@dataclass(frozen=True, slots=True, eq=False)
class OrbitTrace:
    """One run kept whole for an orbit figure, in mm."""

    key: CaseKey
    times_s: FloatArray
    x_mm: FloatArray
    y_mm: FloatArray
    phase_rad: FloatArray
    steady: SteadyState
    # Mean |piston speed| of one right and one left damper over the steady window ('R', 'L'):
    # dampers on one side share an axis, so they share a speed.
    mean_piston_speed_m_s: dict[str, float]

    def last_revolutions(self, count: int) -> slice:
        """Samples of the last ``count`` whole drum revolutions."""
        end_phase = float(self.phase_rad[-1])
        start = int(np.searchsorted(self.phase_rad, end_phase - 2 * math.pi * count))
        return slice(start, None)


@dataclass(frozen=True, slots=True)
class Table2Cell:
    rpm: float
    axis: str
    measured_mm: float
    model_mm: dict[str, float]  # MODEL_NAMES → amplitude

    def abs_error_mm(self, model: str) -> float:
        return abs(self.model_mm[model] - self.measured_mm)

    def pct_error(self, model: str) -> float:
        return 100.0 * self.abs_error_mm(model) / self.measured_mm


@dataclass(frozen=True, slots=True, eq=False)
class PaperStudy:
    spec: StudySpec
    steady: dict[CaseKey, SteadyState]
    orbits: dict[CaseKey, OrbitTrace]
    table2: tuple[Table2Cell, ...]
    elapsed_s: float

    def mae_pct(self, model: str) -> float:
        """Mean absolute percentage error against Table 2's measured amplitudes."""
        return float(np.mean([cell.pct_error(model) for cell in self.table2]))

    def mae_mm(self, model: str) -> float:
        return float(np.mean([cell.abs_error_mm(model) for cell in self.table2]))

    def theta_sweep(self, rpm: float) -> list[tuple[float, SteadyState]]:
        config = self.spec.base.configuration
        return [(a, self.steady[CaseKey(config, a, rpm)]) for a in self.spec.theta_d_deg]

    def configuration_sweep(self, rpm: float) -> list[tuple[str, SteadyState]]:
        angle = self.spec.base.theta_d_deg
        return [(c, self.steady[CaseKey(c, angle, rpm)]) for c in self.spec.configurations]


def _table2(steady: dict[CaseKey, SteadyState], speeds: Sequence[float]) -> tuple[Table2Cell, ...]:
    cells: list[Table2Cell] = []
    for rpm in speeds:
        if (rpm, "x") not in TABLE2_MEASURED_MM:
            continue  # Table 2 has 600 and 800 rpm only
        ours = steady[CaseKey(PAPER_RIG_CONFIGURATION, PAPER_RIG_THETA_D_DEG, rpm)]
        for axis, amplitude_m in (("x", ours.amplitude_x_m), ("y", ours.amplitude_y_m)):
            cells.append(
                Table2Cell(
                    rpm=rpm,
                    axis=axis,
                    measured_mm=TABLE2_MEASURED_MM[(rpm, axis)],
                    model_mm={
                        "paper linear": TABLE2_PAPER_LINEAR_MM[(rpm, axis)],
                        "paper nonlinear": TABLE2_PAPER_NONLINEAR_MM[(rpm, axis)],
                        "ours": amplitude_m * 1e3,
                    },
                )
            )
    return tuple(cells)


def run_paper_study(
    spec: StudySpec | None = None, *, on_done: Callable[[int], None] | None = None
) -> PaperStudy:
    """Run the study: ``on_done(n)`` after every n finished runs (for a progress bar)."""
    import time

    spec = spec or StudySpec()
    started = time.perf_counter()
    base = spec.base
    sweep_keys = spec.sweep_keys()
    cases = [
        SweepCase(
            base.with_configuration(k.configuration, k.theta_d_deg), k.rpm, spec.duration_s, k.label
        )
        for k in sweep_keys
    ]
    points = run_sweep(cases, workers=spec.workers, on_done=on_done)
    steady = {k: p.steady for k, p in zip(sweep_keys, points, strict=True)}

    # run_sweep keeps only the steady-state figures; the orbit figures need whole traces, so
    # these few runs go through simulate() directly, on the same number of threads.
    def orbit_run(key: CaseKey) -> OrbitTrace:
        params = base.with_configuration(key.configuration, key.theta_d_deg)
        result = simulate(params, key.rpm, spec.duration_s)
        trace = result.trace
        window = trace.times_s >= trace.times_s[-1] - result.steady.window_s
        velocity = np.stack([trace.vx_m_s[window], trace.vy_m_s[window]], axis=1)
        piston = np.abs(velocity @ trace.damper_axes.T).mean(axis=0)
        sides = [d.side for d in params.dampers]
        mean_speed = {
            side: float(np.mean([v for v, s in zip(piston, sides, strict=True) if s == side]))
            if side in sides
            else math.nan
            for side in ("R", "L")
        }
        if on_done is not None:
            on_done(1)
        return OrbitTrace(
            key=key,
            times_s=trace.times_s.copy(),
            x_mm=trace.x_m * 1e3,
            y_mm=trace.y_m * 1e3,
            phase_rad=trace.phase_rad.copy(),
            steady=result.steady,
            mean_piston_speed_m_s=mean_speed,
        )

    workers = spec.workers or os.cpu_count() or 1
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="paper-orbit") as pool:
        orbits = {o.key: o for o in pool.map(orbit_run, spec.orbit_keys())}
    return PaperStudy(
        spec=spec,
        steady=steady,
        orbits=orbits,
        table2=_table2(steady, spec.speeds_rpm),
        elapsed_s=time.perf_counter() - started,
    )


# ---------------------------------------------------------------------------------------------
# Discussion: every sentence is chosen by the numbers.


def _ranges(values: Sequence[float]) -> str:
    """[10, 11, 12, 15] → '10°–12°, 15°' (runs of consecutive whole degrees)."""
    if not values:
        return "none"
    ordered = sorted(values)
    groups: list[list[float]] = [[ordered[0]]]
    for value in ordered[1:]:
        if abs(value - groups[-1][-1] - 1.0) < 1e-9:
            groups[-1].append(value)
        else:
            groups.append([value])
    return ", ".join(f"{g[0]:g}°" if len(g) == 1 else f"{g[0]:g}°–{g[-1]:g}°" for g in groups)


def _piston_speed_evidence(study: PaperStudy, keys: Sequence[CaseKey]) -> str:
    """': in 2R5L at 600 rpm the mean piston speeds are R 0.20, L 0.08 m/s, …' from the traces."""
    parts: list[str] = []
    for key in dict.fromkeys(keys):
        orbit = study.orbits.get(key)
        if orbit is None:
            continue
        speeds = orbit.mean_piston_speed_m_s
        parts.append(
            f"{key.configuration} at {key.rpm:g} rpm: R {speeds['R']:.2f}, L {speeds['L']:.2f} m/s"
        )
    if not parts:
        return ""
    return " (mean piston speed per damper over the window, " + "; ".join(parts) + ")"


def _n_dampers(configuration: str) -> int:
    n_right, n_left = parse_configuration(configuration)
    return n_right + n_left


@dataclass(frozen=True, slots=True)
class Finding:
    """One claim of the paper (or of the issue) and what our model says about it."""

    claim: str
    verdict: str  # "confirmed", "partly confirmed", "not confirmed", "reported"
    evidence: str


def discuss(study: PaperStudy) -> list[Finding]:
    findings: list[Finding] = []
    spec = study.spec
    speeds = spec.speeds_rpm

    if study.table2:
        ours = study.mae_pct("ours")
        lin, nonlin = study.mae_pct("paper linear"), study.mae_pct("paper nonlinear")
        beats = ours < lin and ours < nonlin
        findings.append(
            Finding(
                claim="Our model, with the default r, matches Table 2's measured amplitudes "
                "(1R2L, θD = 33°) better than both of the paper's models.",
                verdict="confirmed" if beats else "not confirmed",
                evidence=(
                    f"mean absolute error {ours:.1f} % ({study.mae_mm('ours'):.2f} mm) with the "
                    f"default r = {spec.base.unbalance_radius_m:g} m, not fitted; the paper's "
                    f"linear model {lin:.1f} %, its nonlinear model {nonlin:.1f} %. Ours "
                    + ("beats both." if beats else "does not beat both.")
                ),
            )
        )

    # Inclination and orbit stability (the paper's Figs. 9-10 claim).
    angles = spec.theta_d_deg
    low, high = min(angles), max(angles)
    unstable = {rpm: [a for a, s in study.theta_sweep(rpm) if not s.orbit_stable] for rpm in speeds}
    all_unstable = sorted({a for values in unstable.values() for a in values})
    per_speed = "; ".join(f"{rpm:g} rpm: {_ranges(unstable[rpm])}" for rpm in speeds)
    worst = max(
        ((a, rpm, s) for rpm in speeds for a, s in study.theta_sweep(rpm)),
        key=lambda item: item[2].orbit_repeatability,
    )
    criterion = (
        f"stable = successive revolutions coincide to {STABLE_REPEATABILITY:.0%} of the amplitude "
        f"and the mean drifts by < {STABLE_DRIFT_FRACTION:.0%} of it over the last "
        f"{worst[2].window_s:g} s"
    )
    if not all_unstable:
        findings.append(
            Finding(
                claim="θD < 30° or θD > 35° makes the orbit unstable (x ramps up).",
                verdict="not confirmed",
                evidence=(
                    f"stable for every θD from {low:g}° to {high:g}° at "
                    + " and ".join(f"{r:g}" for r in speeds)
                    + f" rpm ({criterion}); the paper's claim is not confirmed."
                ),
            )
        )
    else:
        below = [a for a in all_unstable if a < 30]
        above = [a for a in all_unstable if a > 35]
        stable_below_30 = [
            a for a in angles if a < 30 and all(a not in unstable[r] for r in speeds)
        ]
        # Partly: the paper names two unstable ranges; one holding is not the claim holding.
        verdict = "partly confirmed" if below else "not confirmed"
        highest_unstable = max(all_unstable)
        evidence = (
            f"unstable orbits at {per_speed} ({criterion}). "
            f"Small inclinations do destabilise the orbit, as the paper says, but only up to "
            f"θD = {highest_unstable:g}°"
            + (
                f"; θD {_ranges(stable_below_30)} (below 30°) stay stable"
                if stable_below_30
                else ""
            )
            + (
                ", and no θD above 35° is unstable, so the claim for large inclinations is not "
                "confirmed"
                if not above
                else f"; above 35° the unstable θD are {_ranges(above)}"
            )
            + f". The least repeatable orbit is θD = {worst[0]:g}° at {worst[1]:g} rpm "
            f"(repeatability {worst[2].orbit_repeatability:.3f}). Why: the x component of each "
            "damper's force scales with sin θD, so near-vertical dampers hardly damp the soft "
            "horizontal mode (springs at θs = 10° give it a natural frequency near 0.5 Hz); "
            "its start-up transient is still dying out at 10 s and successive orbits wander in x."
        )
        findings.append(
            Finding(
                claim="θD < 30° or θD > 35° makes the orbit unstable (x ramps up).",
                verdict=verdict,
                evidence=evidence,
            )
        )
    rec = [a for a in angles if 30 <= a <= 33]
    other_stable = [a for a in angles if a not in rec and all(a not in unstable[r] for r in speeds)]
    if rec:
        rec_stable = all(a not in unstable[r] for r in speeds for a in rec)
        findings.append(
            Finding(
                claim="Choose θD between 30° and 33° (as production does).",
                verdict="confirmed" if rec_stable else "not confirmed",
                evidence=(
                    f"θD {_ranges(rec)}: "
                    + ("stable" if rec_stable else "not all stable")
                    + " at every speed studied; "
                    + (
                        f"a safe choice, though in our model θD {_ranges(other_stable)} "
                        "are stable too."
                        if rec_stable and other_stable
                        else "see the θD figure."
                    )
                ),
            )
        )

    # E_d vs inclination (Fig. 8): the paper says θD changes stability rather than E_d.
    spreads: list[str] = []
    flat = True
    for rpm in speeds:
        energies = np.array([s.dissipated_energy_j for _, s in study.theta_sweep(rpm)])
        spread = float((energies.max() - energies.min()) / energies.mean())
        flat = flat and spread < ED_FLAT_FRACTION
        spreads.append(
            f"{rpm:g} rpm: {energies.min():.0f}–{energies.max():.0f} J ({spread:.1%} spread)"
        )
    findings.append(
        Finding(
            claim="The inclination changes the stability rather than the dissipated energy.",
            verdict="confirmed" if flat else "not confirmed",
            evidence=f"E_d at {spec.duration_s:g} s over θD {low:g}°–{high:g}°: "
            + "; ".join(spreads)
            + ".",
        )
    )

    # The E_d discrepancy: the paper's formula is not an energy.
    ours_ed: list[str] = []
    ratios: list[float] = []
    for rpm in speeds:
        for a, s in study.theta_sweep(rpm):
            if a != spec.base.theta_d_deg:
                continue
            ours_ed.append(
                f"{s.dissipated_energy_j:.0f} J at {rpm:g} rpm "
                f"({s.dissipation_power_w:.0f} W in steady spin)"
            )
            quoted = PAPER_FIG8_ED.get(rpm, {}).get(a)
            if quoted is not None:
                ratios.append(s.dissipated_energy_j / quoted)
    ratio_text = (
        f"{min(ratios):.0f}–{max(ratios):.0f} times the paper's values"
        if ratios
        else "not comparable with the paper's values"
    )
    findings.append(
        Finding(
            claim="E_d ≈ 7–8 J at 10 s (Fig. 8), from E_d = ∫(F_LD·x_LD + F_RD·x_RD) dt.",
            verdict="not confirmed",
            evidence=(
                "the paper's integrand is force × displacement, so its integral is in N·m·s, "
                "not J: it is not an energy and its Fig. 8 values cannot be reproduced from it. "
                "Our E_d = Σ∫F(v)·v dt (force × piston velocity, in J, never negative) is "
                + (", ".join(ours_ed) if ours_ed else "in the figures")
                + f" for 1R2L at θD = {spec.base.theta_d_deg:g}° after {spec.duration_s:g} s, "
                f"{ratio_text}, and it grows with speed, where the paper's 800 rpm values at 10° "
                "and 33° are below its 600 rpm ones (the spin-up from rest is included in E_d)."
            ),
        )
    )

    # More dampers dissipate more energy (Fig. 11).
    configs = spec.configurations
    if len(configs) >= 2:
        exceptions: list[str] = []
        exception_keys: list[CaseKey] = []
        monotonic_speeds: list[float] = []
        for rpm in speeds:
            by_config = dict(study.configuration_sweep(rpm))
            found = len(exceptions)
            for fewer in configs:
                for more in configs:
                    if _n_dampers(fewer) < _n_dampers(more) and (
                        by_config[fewer].dissipated_energy_j >= by_config[more].dissipated_energy_j
                    ):
                        exception_keys += [
                            CaseKey(more, spec.base.theta_d_deg, rpm),
                            CaseKey(fewer, spec.base.theta_d_deg, rpm),
                        ]
                        exceptions.append(
                            f"{more} ({by_config[more].dissipated_energy_j:.0f} J) ≤ {fewer} "
                            f"({by_config[fewer].dissipated_energy_j:.0f} J) at {rpm:g} rpm"
                        )
            if len(exceptions) == found:
                monotonic_speeds.append(rpm)
        symmetric = [c for c in configs if len(set(parse_configuration(c))) == 1]
        sym_ok = all(
            dict(study.configuration_sweep(rpm))[fewer].dissipated_energy_j
            < dict(study.configuration_sweep(rpm))[more].dissipated_energy_j
            for rpm in speeds
            for fewer, more in itertools.pairwise(symmetric)
            if _n_dampers(fewer) < _n_dampers(more)
        )
        if not exceptions:
            verdict, evidence = (
                "confirmed",
                "E_d rises with the number of dampers in every configuration at every speed.",
            )
        else:
            verdict = "partly confirmed"
            evidence = (
                "E_d rises with the number of dampers"
                + (
                    f" at {' and '.join(f'{r:g}' for r in monotonic_speeds)} rpm"
                    if monotonic_speeds
                    else ""
                )
                + (
                    f" and along {' → '.join(symmetric)} at every speed"
                    if sym_ok and len(symmetric) > 1
                    else ""
                )
                + ", but not everywhere: "
                + "; ".join(exceptions)
                + ". Why: a friction damper's force is mostly its Coulomb part C2, so what it "
                "dissipates is about C2 × its mean piston speed, and extra dampers on one side "
                "hold the motion along their own axis"
                + _piston_speed_evidence(study, exception_keys)
                + "."
            )
        findings.append(
            Finding(claim="More dampers dissipate more energy.", verdict=verdict, evidence=evidence)
        )

        # Which configurations keep a stable orbit (Figs. 12-13).
        unstable_cfg = {
            rpm: [c for c, s in study.configuration_sweep(rpm) if not s.orbit_stable]
            for rpm in speeds
        }
        any_unstable = sorted({c for v in unstable_cfg.values() for c in v})
        paper_unsuitable = [c for c in configs if c not in PAPER_SUITABLE_CONFIGURATIONS]
        suitable_stable = all(c not in any_unstable for c in PAPER_SUITABLE_CONFIGURATIONS)
        others_unstable = [c for c in paper_unsuitable if c in any_unstable]
        if suitable_stable and paper_unsuitable and not others_unstable:
            verdict = "partly confirmed"
            evidence = (
                f"{', '.join(c for c in configs if c in PAPER_SUITABLE_CONFIGURATIONS)} keep a "
                f"stable orbit at every speed, as the paper says, but so do "
                f"{', '.join(paper_unsuitable)}: our model gives no reason to exclude them."
            )
        elif suitable_stable and others_unstable == paper_unsuitable:
            verdict = "confirmed"
            evidence = f"the paper's four keep a stable orbit; {', '.join(others_unstable)} do not."
        else:
            verdict = "not confirmed" if not suitable_stable else "partly confirmed"
            evidence = "unstable: " + "; ".join(
                f"{rpm:g} rpm: {', '.join(unstable_cfg[rpm]) or 'none'}" for rpm in speeds
            )
        findings.append(
            Finding(
                claim="1R1L, 1R2L, 2R2L and 3R3L keep a stable orbit (so are the suitable ones).",
                verdict=verdict,
                evidence=evidence,
            )
        )

    flagged = sorted(k.label for k, s in study.steady.items() if s.beyond_fit_range)
    fastest = max(s.max_piston_speed_m_s for s in study.steady.values())
    findings.append(
        Finding(
            claim="Piston speeds stay inside the damper fit's range.",
            verdict="confirmed" if not flagged else "not confirmed",
            evidence=(
                f"the fastest piston in any run reaches {fastest:.2f} m/s, "
                + (
                    "below the fit's limit (about 1.42 m/s, where the fitted force stops rising)."
                    if not flagged
                    else f"beyond the fit's range in {', '.join(flagged)}."
                )
            ),
        )
    )
    return findings


# ---------------------------------------------------------------------------------------------
# Rendering.

# The soft horizontal mode (≈0.5 Hz) needs a few seconds from rest to settle at θD = 33°.
SETTLED_DURATION_S = 5.0
SPEED_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
LAST_REVOLUTIONS = 5


def _save(figure: Figure, path: Path) -> None:
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=110)


def _figure_table2(study: PaperStudy) -> Figure:
    figure = Figure(figsize=(8.0, 4.2), layout="constrained")
    ax = figure.add_subplot()
    cells = study.table2
    labels = [f"{c.rpm:g} rpm, {c.axis}" for c in cells]
    series = [("measured", [c.measured_mm for c in cells])] + [
        (name, [c.model_mm[name] for c in cells]) for name in MODEL_NAMES
    ]
    width = 0.8 / len(series)
    positions = np.arange(len(cells), dtype=np.float64)
    colours = ("black", "tab:gray", "tab:purple", "tab:green")
    for i, (name, values) in enumerate(series):
        legend = name
        if name in MODEL_NAMES:
            legend = f"{name} (MAE {study.mae_pct(name):.1f} %)"
        bars = ax.bar(positions + (i - 1.5) * width, values, width, label=legend, color=colours[i])
        ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1)
    ax.set_xticks(positions, labels)
    ax.set_ylabel("steady-state amplitude, half peak-to-peak (mm)")
    ax.set_title("Table 2: 1R2L at θD = 33°, measured vs models")
    ax.set_ylim(0, max(max(v) for _, v in series) * 1.2)
    ax.legend(loc="upper center", ncols=2, fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return figure


def _figure_energy_vs_theta(study: PaperStudy) -> Figure:
    figure = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax_energy, ax_repeat = figure.subplots(2, 1, sharex=True)
    assert isinstance(ax_energy, Axes) and isinstance(ax_repeat, Axes)
    for i, rpm in enumerate(study.spec.speeds_rpm):
        colour = SPEED_COLOURS[i % len(SPEED_COLOURS)]
        sweep = study.theta_sweep(rpm)
        angles = np.array([a for a, _ in sweep])
        energy = np.array([s.dissipated_energy_j for _, s in sweep])
        repeat = np.array([s.orbit_repeatability for _, s in sweep])
        unstable = np.array([not s.orbit_stable for _, s in sweep])
        ax_energy.plot(angles, energy, "o-", ms=3, color=colour, label=f"ours, {rpm:g} rpm")
        ax_repeat.semilogy(
            angles, np.maximum(repeat, 1e-6), "o-", ms=3, color=colour, label=f"{rpm:g} rpm"
        )
        if unstable.any():
            ax_repeat.plot(
                angles[unstable],
                np.maximum(repeat[unstable], 1e-6),
                "x",
                ms=9,
                mew=2,
                color="tab:red",
                label="unstable" if i == 0 else None,
            )
    ax_energy.set_ylabel(f"E_d at {study.spec.duration_s:g} s (J)")
    ax_energy.set_title("Fig. 8: dissipated energy vs damper inclination, 1R2L")
    ax_energy.grid(alpha=0.3)
    ax_energy.set_ylim(bottom=0)
    # The paper's values are on their own axis: they are ~50× smaller and not an energy.
    paper_ax = ax_energy.twinx()
    for i, rpm in enumerate(study.spec.speeds_rpm):
        quoted = PAPER_FIG8_ED.get(rpm)
        if quoted:
            paper_ax.plot(
                list(quoted),
                list(quoted.values()),
                "s--",
                mfc="none",
                color=SPEED_COLOURS[i % len(SPEED_COLOURS)],
                label=f"paper's quoted value, {rpm:g} rpm",
            )
    paper_ax.set_ylabel("paper's Fig. 8 value, its ∫F·x dt (N·m·s)")
    paper_ax.set_ylim(0, 14)
    handles, labels = ax_energy.get_legend_handles_labels()
    more_handles, more_labels = paper_ax.get_legend_handles_labels()
    ax_energy.legend(handles + more_handles, labels + more_labels, loc="lower right", fontsize=8)
    ax_repeat.axhline(STABLE_REPEATABILITY, color="tab:red", lw=1, ls=":")
    ax_repeat.text(
        max(study.spec.theta_d_deg),
        STABLE_REPEATABILITY * 1.15,
        f"stability limit {STABLE_REPEATABILITY:.0%}",
        color="tab:red",
        fontsize=8,
        ha="right",
    )
    ax_repeat.set_ylabel("orbit repeatability\n(RMS orbit-to-orbit / amplitude, floor 1e-6)")
    ax_repeat.set_xlabel("damper inclination θD from vertical (°)")
    ax_repeat.set_title(
        f"orbit stability over the last {next(iter(study.steady.values())).window_s:g} s"
    )
    ax_repeat.grid(alpha=0.3, which="both")
    ax_repeat.legend(fontsize=8, loc="center right")
    return figure


def _repeatability_text(value: float) -> str:
    return "< 0.001" if value < 1e-3 else f"{value:.3f}"


def _orbit_panel(ax: Axes, orbit: OrbitTrace, title: str) -> None:
    ax.plot(
        orbit.x_mm,
        orbit.y_mm,
        color="0.75",
        lw=0.5,
        label=f"0–{orbit.times_s[-1]:g} s from rest\n(start-up may leave the frame)",
    )
    last = orbit.last_revolutions(LAST_REVOLUTIONS)
    ax.plot(
        orbit.x_mm[last],
        orbit.y_mm[last],
        color="tab:blue",
        lw=0.9,
        label=f"last {LAST_REVOLUTIONS} revolutions",
    )
    s = orbit.steady
    state = "stable" if s.orbit_stable else "UNSTABLE"
    ax.set_title(
        f"{title}\n{state}, repeatability {_repeatability_text(s.orbit_repeatability)}",
        fontsize=9,
        color="black" if s.orbit_stable else "tab:red",
    )
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=8)


def _figure_orbits(orbits: Sequence[tuple[str, OrbitTrace]], suptitle: str) -> Figure:
    columns = 3
    rows = max(1, math.ceil(len(orbits) / columns))
    figure = Figure(figsize=(10.0, 4.1 * rows + 0.9), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False, sharex=True, sharey=True)
    limit_mm = _orbit_limit([orbit for _, orbit in orbits])
    for index, ax in enumerate(axes.flat):
        if index >= len(orbits):
            ax.set_visible(False)
            continue
        title, orbit = orbits[index]
        _orbit_panel(ax, orbit, title)
        ax.set_xlim(-limit_mm, limit_mm)
        ax.set_ylim(-limit_mm, limit_mm)
        if index % columns == 0:
            ax.set_ylabel("y, vertical (mm)")
        if index // columns == rows - 1:
            ax.set_xlabel("x, horizontal (mm)")
    # One legend for the figure, below the panels, so it covers no orbit.
    handles, labels = axes.flat[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=8)
    figure.suptitle(suptitle)
    return figure


def _figure_x_time(orbits: Sequence[tuple[str, OrbitTrace]], suptitle: str) -> Figure:
    """x(t) over the whole run: the paper's 'ramp-up of x' is read off this, not the orbit."""
    figure = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax = figure.add_subplot()
    for i, (title, orbit) in enumerate(orbits):
        ax.plot(orbit.times_s, orbit.x_mm + 12.0 * i, lw=0.4, label=title)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("x (mm), each run offset by 12 mm")
    ax.set_title(suptitle)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(alpha=0.3)
    return figure


def _figure_energy_vs_configuration(study: PaperStudy) -> Figure:
    figure = Figure(figsize=(8.0, 4.4), layout="constrained")
    ax = figure.add_subplot()
    configs = study.spec.configurations
    positions = np.arange(len(configs), dtype=np.float64)
    speeds = study.spec.speeds_rpm
    width = 0.8 / len(speeds)
    for i, rpm in enumerate(speeds):
        energy = [s.dissipated_energy_j for _, s in study.configuration_sweep(rpm)]
        bars = ax.bar(
            positions + (i - (len(speeds) - 1) / 2) * width,
            energy,
            width,
            label=f"{rpm:g} rpm",
            color=SPEED_COLOURS[i % len(SPEED_COLOURS)],
        )
        ax.bar_label(bars, fmt="%.0f", fontsize=7, padding=1)
    ax.set_xticks(positions, [f"{c}\n({_n_dampers(c)} dampers)" for c in configs])
    ax.set_xlabel("damper configuration (dampers on the right R, on the left L)")
    ax.set_ylabel(f"E_d at {study.spec.duration_s:g} s (J)")
    ax.set_title(
        f"Fig. 11: dissipated energy vs damper configuration, θD = {study.spec.base.theta_d_deg:g}°"
    )
    ax.legend(loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    return figure


# The first second from rest swings up to ~4× the steady orbit; framing the axes on it would
# shrink the steady orbit, which is what the figure is for, to a dot. x(t) shows the start-up.
ORBIT_FRAME_FROM_S = 1.0


def _orbit_limit(orbits: Sequence[OrbitTrace]) -> float:
    peaks = []
    for o in orbits:
        later = o.times_s >= min(ORBIT_FRAME_FROM_S, 0.5 * float(o.times_s[-1]))
        peaks.append(float(max(np.abs(o.x_mm[later]).max(), np.abs(o.y_mm[later]).max())))
    return math.ceil(max(peaks) * 1.1)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _report_markdown(study: PaperStudy, figures: dict[str, str]) -> str:
    spec = study.spec
    out: list[str] = []
    out.append(
        "# Reproducing “The Effect of Damper Configurations on the Vibration of Horizontal "
        "Washing Machines” with the hwm-rig model\n"
    )
    out.append(
        f"Model: 2-DOF tub, odd-extended friction-damper law F(v) = sign(v)(C2 + C1|v| + C0 v²), "
        f"default parameters (M = {spec.base.tub_mass_kg:g} kg, m = "
        f"{spec.base.unbalance_mass_kg:g} kg at r = {spec.base.unbalance_radius_m:g} m, "
        f"not fitted; k = {spec.base.spring_stiffness_n_m:g} N/m, θs = "
        f"{spec.base.spring_angle_deg:g}°). Each run starts from rest at constant speed and lasts "
        f"{spec.duration_s:g} s; amplitudes, stability and power are taken over the last "
        f"{next(iter(study.steady.values())).window_s:g} s, E_d is the total at the end. "
        f"{len(study.steady)} steady-state runs and {len(study.orbits)} orbit runs took "
        f"{study.elapsed_s:.2f} s.\n"
    )
    if spec.duration_s < SETTLED_DURATION_S:
        out.append(
            f"**Caution:** {spec.duration_s:g} s runs are shorter than the "
            f"{SETTLED_DURATION_S:g} s the start-up transient needs to die out; the amplitudes "
            "and stability verdicts below describe the transient, not the steady spin.\n"
        )
    if study.table2:
        out.append("## Table 2: steady-state amplitudes, 1R2L at θD = 33°\n")
        header = [
            "",
            *[f"{c.rpm:g} rpm {c.axis} (mm)" for c in study.table2],
            "MAE (%)",
            "MAE (mm)",
        ]
        rows = [["measured", *[f"{c.measured_mm:.2f}" for c in study.table2], "", ""]]
        for name in MODEL_NAMES:
            rows.append(
                [
                    name,
                    *[f"{c.model_mm[name]:.2f}" for c in study.table2],
                    f"**{study.mae_pct(name):.1f}**",
                    f"{study.mae_mm(name):.2f}",
                ]
            )
            rows.append(
                [
                    f"{name}: abs. error (mm)",
                    *[f"{c.abs_error_mm(name):.2f}" for c in study.table2],
                    "",
                    "",
                ]
            )
            rows.append(
                [f"{name}: error (%)", *[f"{c.pct_error(name):.1f}" for c in study.table2], "", ""]
            )
        out.append(_md_table(header, rows) + "\n")
        out.append(
            "The errors are recomputed from the amplitudes: several of the paper's printed error "
            "cells do not follow from its own amplitudes (e.g. its nonlinear 800 rpm y error is "
            "printed as 17.65 %; |5.78 − 5.36| / 5.36 is 7.8 %).\n"
        )
        out.append(f"![Table 2]({figures['table2']})\n")

    out.append("## Discussion: the paper's claims against our model\n")
    for finding in discuss(study):
        out.append(f"- **{finding.verdict.upper()}**: {finding.claim} — {finding.evidence}")
    out.append("")

    out.append("## E_d and stability vs damper inclination (Fig. 8)\n")
    out.append(f"![E_d vs θD]({figures['energy_theta']})\n")
    header = ["θD (°)"]
    for rpm in spec.speeds_rpm:
        header += [
            f"{rpm:g} rpm E_d (J)",
            f"{rpm:g} rpm x / y (mm)",
            f"{rpm:g} rpm repeat.",
            f"{rpm:g} rpm stable",
        ]
    rows = []
    for index, angle in enumerate(spec.theta_d_deg):
        row = [f"{angle:g}"]
        for rpm in spec.speeds_rpm:
            s = study.theta_sweep(rpm)[index][1]
            row += [
                f"{s.dissipated_energy_j:.1f}",
                f"{s.amplitude_x_m * 1e3:.2f} / {s.amplitude_y_m * 1e3:.2f}",
                f"{s.orbit_repeatability:.4f}",
                "yes" if s.orbit_stable else "**no**",
            ]
        rows.append(row)
    out.append(_md_table(header, rows) + "\n")

    out.append("## Orbits vs damper inclination (Figs. 9–10)\n")
    for rpm in spec.speeds_rpm:
        out.append(f"![orbits vs θD, {rpm:g} rpm]({figures[f'orbits_theta_{rpm:g}']})\n")
        out.append(f"![x(t) vs θD, {rpm:g} rpm]({figures[f'x_time_theta_{rpm:g}']})\n")

    out.append("## E_d vs damper configuration (Fig. 11)\n")
    out.append(f"![E_d vs configuration]({figures['energy_configuration']})\n")
    header = ["configuration", "dampers"]
    for rpm in spec.speeds_rpm:
        header += [f"{rpm:g} rpm E_d (J)", f"{rpm:g} rpm x / y (mm)", f"{rpm:g} rpm stable"]
    rows = []
    for index, config in enumerate(spec.configurations):
        row = [config, str(_n_dampers(config))]
        for rpm in spec.speeds_rpm:
            s = study.configuration_sweep(rpm)[index][1]
            row += [
                f"{s.dissipated_energy_j:.1f}",
                f"{s.amplitude_x_m * 1e3:.2f} / {s.amplitude_y_m * 1e3:.2f}",
                "yes" if s.orbit_stable else "**no**",
            ]
        rows.append(row)
    out.append(_md_table(header, rows) + "\n")

    out.append("## Orbits vs damper configuration (Figs. 12–13)\n")
    for rpm in spec.speeds_rpm:
        out.append(
            f"![orbits vs configuration, {rpm:g} rpm]({figures[f'orbits_config_{rpm:g}']})\n"
        )

    out.append("## How the numbers are defined\n")
    out.append(
        "- Amplitude: half the peak-to-peak displacement over the window (Table 2's definition).\n"
        "- Orbit repeatability: each revolution's orbit is sampled at 64 drum phases; the RMS "
        "distance between successive revolutions, averaged over the window, divided by the larger "
        "axis amplitude (sim/metrics.py). Drift: slope of the per-revolution mean position.\n"
        f"- Stable: repeatability ≤ {STABLE_REPEATABILITY:.0%} and drift over the window ≤ "
        f"{STABLE_DRIFT_FRACTION:.0%} of the amplitude.\n"
        "- E_d = Σ_j ∫ F(v_j)·v_j dt over the whole run from rest, in J. The paper's "
        "∫(F_LD·x_LD + F_RD·x_RD) dt has units N·m·s and is not an energy.\n"
    )
    return "\n".join(out)


def write_paper_report(study: PaperStudy, out_dir: Path) -> Path:
    """Render every figure and ``report.md`` into ``out_dir`` (created); returns report.md."""
    out_dir.mkdir(parents=True, exist_ok=True)
    spec = study.spec
    figures: dict[str, str] = {}

    def save(name: str, figure: Figure) -> None:
        filename = f"{name}.png"
        _save(figure, out_dir / filename)
        figures[name] = filename

    if study.table2:
        save("table2", _figure_table2(study))
    save("energy_theta", _figure_energy_vs_theta(study))
    save("energy_configuration", _figure_energy_vs_configuration(study))
    for rpm in spec.speeds_rpm:
        by_theta = [
            (f"θD = {a:g}°", study.orbits[CaseKey(spec.base.configuration, a, rpm)])
            for a in spec.orbit_theta_d_deg
        ]
        save(
            f"orbits_theta_{rpm:g}",
            _figure_orbits(
                by_theta,
                f"Figs. 9–10: tub orbits, {spec.base.configuration}, {rpm:g} rpm, vs θD",
            ),
        )
        save(
            f"x_time_theta_{rpm:g}",
            _figure_x_time(
                by_theta, f"horizontal displacement x(t), {spec.base.configuration}, {rpm:g} rpm"
            ),
        )
        by_config = [
            (c, study.orbits[CaseKey(c, spec.base.theta_d_deg, rpm)]) for c in spec.configurations
        ]
        save(
            f"orbits_config_{rpm:g}",
            _figure_orbits(
                by_config,
                f"Figs. 12–13: tub orbits, θD = {spec.base.theta_d_deg:g}°, {rpm:g} rpm, "
                "vs configuration",
            ),
        )
    report = out_dir / "report.md"
    report.write_text(_report_markdown(study, figures), encoding="utf-8")
    return report


__all__ = [
    "PAPER_CONFIGURATIONS",
    "PAPER_SPEEDS_RPM",
    "PAPER_THETA_D_DEG",
    "CaseKey",
    "Finding",
    "OrbitTrace",
    "PaperStudy",
    "StudySpec",
    "Table2Cell",
    "discuss",
    "run_paper_study",
    "write_paper_report",
]
