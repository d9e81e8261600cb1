"""The paper's claims, each judged by the study's numbers: one function per claim.

Every verdict and every sentence of evidence is chosen by the figures of a ``PaperStudy``, never
fixed in advance, so a model change that overturns a claim changes the report's verdict.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rig.figures.paper_report.published import (
    PAPER_FIG8_VALUES_N_M_S,
    PAPER_RECOMMENDED_THETA_D_DEG,
    PAPER_STABLE_THETA_D_DEG,
    PAPER_SUITABLE_CONFIGURATIONS,
)
from rig.figures.paper_report.study import CaseKey, PaperStudy, n_dampers
from sim import SteadyState, parse_configuration
from sim.metrics import STABLE_DRIFT_FRACTION, STABLE_REPEATABILITY

CONFIRMED = "confirmed"
PARTLY_CONFIRMED = "partly confirmed"
NOT_CONFIRMED = "not confirmed"
VERDICTS = (CONFIRMED, PARTLY_CONFIRMED, NOT_CONFIRMED)

# Below this relative spread over θD ((max − min) / mean), the dissipated energy is called
# insensitive to the inclination.
ENERGY_FLAT_FRACTION = 0.05


@dataclass(frozen=True, slots=True)
class Finding:
    """One claim of the paper and what our model says about it."""

    claim: str
    verdict: str  # one of VERDICTS
    evidence: str


def degree_ranges(values: Sequence[float]) -> str:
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


def _speeds_text(speeds: Sequence[float]) -> str:
    return " and ".join(f"{r:g}" for r in speeds) + " rpm"


def table2_finding(study: PaperStudy) -> Finding | None:
    """Does our model, not fitted, match Table 2 better than both of the paper's models?"""
    if not study.table2:
        return None
    ours = study.mae_pct("ours")
    linear, nonlinear = study.mae_pct("paper linear"), study.mae_pct("paper nonlinear")
    beats = ours < linear and ours < nonlinear
    return Finding(
        claim="Our model, with the default r, matches Table 2's measured amplitudes "
        "(1R2L, θD = 33°) better than both of the paper's models.",
        verdict=CONFIRMED if beats else NOT_CONFIRMED,
        evidence=(
            f"mean absolute error {ours:.1f} % ({study.mae_mm('ours'):.2f} mm) with the "
            f"default r = {study.spec.base.unbalance_radius_m:g} m, not fitted; the paper's "
            f"linear model {linear:.1f} %, its nonlinear model {nonlinear:.1f} %. Ours "
            + ("beats both." if beats else "does not beat both.")
        ),
    )


def _unstable_angles(study: PaperStudy) -> dict[float, list[float]]:
    return {
        rpm: [a for a, s in study.theta_sweep(rpm) if not s.orbit_stable]
        for rpm in study.spec.speeds_rpm
    }


def _least_repeatable(study: PaperStudy) -> tuple[float, float, SteadyState]:
    """(θD, rpm, figures) of the least repeatable orbit of the θD sweep (NaN counts as best)."""
    return max(
        ((a, rpm, s) for rpm in study.spec.speeds_rpm for a, s in study.theta_sweep(rpm)),
        key=lambda item: (
            -math.inf if math.isnan(item[2].orbit_repeatability) else item[2].orbit_repeatability
        ),
    )


def inclination_stability_finding(study: PaperStudy) -> Finding:
    """The paper's Figs. 9–10: θD below 30° or above 35° makes the orbit unstable."""
    spec = study.spec
    speeds = spec.speeds_rpm
    angles = spec.theta_d_deg
    low_limit, high_limit = PAPER_STABLE_THETA_D_DEG
    claim = f"θD < {low_limit:g}° or θD > {high_limit:g}° makes the orbit unstable (x ramps up)."
    unstable = _unstable_angles(study)
    ever_unstable = sorted({a for values in unstable.values() for a in values})
    criterion = (
        f"stable = successive revolutions coincide to {STABLE_REPEATABILITY:.0%} of the amplitude "
        f"and the mean drifts by < {STABLE_DRIFT_FRACTION:.0%} of it over the last "
        f"{study.window_s:g} s"
    )
    if not ever_unstable:
        return Finding(
            claim=claim,
            verdict=NOT_CONFIRMED,
            evidence=f"stable for every θD from {min(angles):g}° to {max(angles):g}° at "
            f"{_speeds_text(speeds)} ({criterion}); the paper's claim is not confirmed.",
        )
    outside = [a for a in angles if a < low_limit or a > high_limit]
    below = [a for a in ever_unstable if a < low_limit]
    above = [a for a in ever_unstable if a > high_limit]
    inside = [a for a in ever_unstable if low_limit <= a <= high_limit]
    stable_below = [a for a in angles if a < low_limit and a not in ever_unstable]
    stable_above = [a for a in angles if a > high_limit and a not in ever_unstable]
    per_speed = "; ".join(f"{rpm:g} rpm: {degree_ranges(unstable[rpm])}" for rpm in speeds)
    parts = [f"unstable orbits at {per_speed} ({criterion})."]
    if below:
        parts.append(
            f" Small inclinations do destabilise the orbit, as the paper says, up to "
            f"θD = {max(below):g}°"
            + (
                f"; θD {degree_ranges(stable_below)} (below {low_limit:g}°) stay stable"
                if stable_below
                else ""
            )
            + "."
        )
    else:
        parts.append(f" No θD below {low_limit:g}° is unstable.")
    if above:
        parts.append(
            f" Above {high_limit:g}° the unstable θD are {degree_ranges(above)}"
            + (f"; θD {degree_ranges(stable_above)} stay stable" if stable_above else "")
            + "."
        )
    else:
        parts.append(
            f" No θD above {high_limit:g}° is unstable, so the claim for large inclinations is "
            "not confirmed."
        )
    if inside:
        parts.append(
            f" θD {degree_ranges(inside)}, inside the paper's stable range, are unstable too."
        )
    worst_angle, worst_rpm, worst = _least_repeatable(study)
    parts.append(
        f" The least repeatable orbit is θD = {worst_angle:g}° at {worst_rpm:g} rpm "
        f"(repeatability {worst.orbit_repeatability:.3f})."
    )
    if below:
        parts.append(
            " Why: the x component of each damper's force scales with sin θD, so near-vertical "
            "dampers hardly damp the soft horizontal mode (springs at θs = 10° give it a natural "
            "frequency near 0.5 Hz); its start-up transient is still dying out at the end of the "
            "run and successive orbits wander in x."
        )
    if set(outside) <= set(ever_unstable) and not inside:
        verdict = CONFIRMED
    elif below or above:
        verdict = PARTLY_CONFIRMED
    else:
        verdict = NOT_CONFIRMED
    return Finding(claim=claim, verdict=verdict, evidence="".join(parts))


def recommended_inclination_finding(study: PaperStudy) -> Finding | None:
    """The paper's advice: θD between 30° and 33°, as production does."""
    low, high = PAPER_RECOMMENDED_THETA_D_DEG
    angles = study.spec.theta_d_deg
    recommended = [a for a in angles if low <= a <= high]
    if not recommended:
        return None
    ever_unstable = {a for values in _unstable_angles(study).values() for a in values}
    all_stable = not ever_unstable.intersection(recommended)
    other_stable = [a for a in angles if a not in recommended and a not in ever_unstable]
    if all_stable:
        advice = (
            f"a safe choice, though in our model θD {degree_ranges(other_stable)} are stable too."
            if other_stable
            else "and no other θD studied is."
        )
    else:
        advice = f"unstable: θD {degree_ranges(sorted(ever_unstable.intersection(recommended)))}."
    return Finding(
        claim=f"Choose θD between {low:g}° and {high:g}° (as production does).",
        verdict=CONFIRMED if all_stable else NOT_CONFIRMED,
        evidence=f"θD {degree_ranges(recommended)}: "
        + ("stable" if all_stable else "not all stable")
        + f" at every speed studied; {advice}",
    )


def energy_vs_inclination_finding(study: PaperStudy) -> Finding:
    """The paper's Fig. 8 reading: θD changes the stability rather than the dissipated energy."""
    spec = study.spec
    spreads: list[str] = []
    flat = True
    for rpm in spec.speeds_rpm:
        energies = np.array([s.dissipated_energy_j for _, s in study.theta_sweep(rpm)])
        spread = float((energies.max() - energies.min()) / energies.mean())
        flat = flat and spread < ENERGY_FLAT_FRACTION
        spreads.append(
            f"{rpm:g} rpm: {energies.min():.0f}–{energies.max():.0f} J ({spread:.1%} spread)"
        )
    return Finding(
        claim="The inclination changes the stability rather than the dissipated energy.",
        verdict=CONFIRMED if flat else NOT_CONFIRMED,
        evidence=f"dissipated energy over the {spec.duration_s:g} s run, θD "
        f"{min(spec.theta_d_deg):g}°–{max(spec.theta_d_deg):g}°: "
        + "; ".join(spreads)
        + f" (flat means a spread below {ENERGY_FLAT_FRACTION:.0%}).",
    )


def paper_energy_formula_finding(study: PaperStudy) -> Finding:
    """The paper's Fig. 8 values come from a formula that is not an energy."""
    spec = study.spec
    ours: list[str] = []
    ratios: list[float] = []
    for rpm in spec.speeds_rpm:
        steady = dict(study.theta_sweep(rpm)).get(spec.base.theta_d_deg)
        if steady is None:
            continue
        ours.append(
            f"{steady.dissipated_energy_j:.0f} J at {rpm:g} rpm "
            f"({steady.dissipation_power_w:.0f} W in steady spin)"
        )
        quoted = PAPER_FIG8_VALUES_N_M_S.get(rpm, {}).get(spec.base.theta_d_deg)
        if quoted is not None:
            ratios.append(steady.dissipated_energy_j / quoted)
    if not ratios:
        ratio_text = "not comparable with the paper's values"
    elif round(min(ratios)) == round(max(ratios)):
        ratio_text = f"{min(ratios):.0f} times the paper's values"
    else:
        ratio_text = f"{min(ratios):.0f}–{max(ratios):.0f} times the paper's values"
    return Finding(
        claim="E_d ≈ 7–8 J at 10 s (Fig. 8), from E_d = ∫(F_LD·x_LD + F_RD·x_RD) dt.",
        verdict=NOT_CONFIRMED,
        evidence=(
            "the paper's integrand is force × displacement, so its integral is in N·m·s, "
            "not J: it is not an energy and its Fig. 8 values cannot be reproduced from it. "
            "Our dissipated energy Σ∫F(v)·v dt (force × piston velocity, in J, never negative) is "
            + (", ".join(ours) if ours else "in the figures")
            + f" for {spec.base.configuration} at θD = {spec.base.theta_d_deg:g}° over the "
            f"{spec.duration_s:g} s run from rest, {ratio_text}."
        ),
    )


def _piston_speed_evidence(study: PaperStudy, keys: Sequence[CaseKey]) -> str:
    """' (mean piston speed …, 2R5L at 600 rpm: R 0.20, L 0.08 m/s)' from the orbit traces."""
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


def damper_count_finding(study: PaperStudy) -> Finding | None:
    """The paper's Fig. 11: more dampers dissipate more energy."""
    spec = study.spec
    configs = spec.configurations
    if len(configs) < 2:
        return None
    exceptions: list[str] = []
    exception_keys: list[CaseKey] = []
    monotonic_speeds: list[float] = []
    for rpm in spec.speeds_rpm:
        energy = {c: s.dissipated_energy_j for c, s in study.configuration_sweep(rpm)}
        found = len(exceptions)
        for fewer, more in itertools.permutations(configs, 2):
            if n_dampers(fewer) < n_dampers(more) and energy[fewer] >= energy[more]:
                exception_keys += [
                    CaseKey(more, spec.base.theta_d_deg, rpm),
                    CaseKey(fewer, spec.base.theta_d_deg, rpm),
                ]
                exceptions.append(
                    f"{more} ({energy[more]:.0f} J) ≤ {fewer} ({energy[fewer]:.0f} J) "
                    f"at {rpm:g} rpm"
                )
        if len(exceptions) == found:
            monotonic_speeds.append(rpm)
    claim = "More dampers dissipate more energy."
    if not exceptions:
        return Finding(
            claim=claim,
            verdict=CONFIRMED,
            evidence="the dissipated energy rises with the number of dampers in every "
            "configuration at every speed.",
        )
    symmetric = [c for c in configs if len(set(parse_configuration(c))) == 1]
    symmetric_rises = len(symmetric) > 1 and all(
        dict(study.configuration_sweep(rpm))[fewer].dissipated_energy_j
        < dict(study.configuration_sweep(rpm))[more].dissipated_energy_j
        for rpm in spec.speeds_rpm
        for fewer, more in itertools.pairwise(symmetric)
        if n_dampers(fewer) < n_dampers(more)
    )
    return Finding(
        claim=claim,
        verdict=PARTLY_CONFIRMED if monotonic_speeds or symmetric_rises else NOT_CONFIRMED,
        evidence=(
            "the dissipated energy rises with the number of dampers"
            + (f" at {_speeds_text(monotonic_speeds)}" if monotonic_speeds else "")
            + (f" and along {' → '.join(symmetric)} at every speed" if symmetric_rises else "")
            + ", but not everywhere: "
            + "; ".join(exceptions)
            + ". Why: a friction damper's force is mostly its Coulomb part C2, so what it "
            "dissipates is about C2 × its mean piston speed, and extra dampers on one side "
            "hold the motion along their own axis"
            + _piston_speed_evidence(study, exception_keys)
            + "."
        ),
    )


def suitable_configurations_finding(study: PaperStudy) -> Finding | None:
    """The paper's Figs. 12–13: 1R1L, 1R2L, 2R2L and 3R3L keep a stable orbit, the others not."""
    configs = study.spec.configurations
    suitable = [c for c in configs if c in PAPER_SUITABLE_CONFIGURATIONS]
    others = [c for c in configs if c not in PAPER_SUITABLE_CONFIGURATIONS]
    if not suitable:
        return None
    unstable = {
        rpm: [c for c, s in study.configuration_sweep(rpm) if not s.orbit_stable]
        for rpm in study.spec.speeds_rpm
    }
    ever_unstable = {c for values in unstable.values() for c in values}
    bad_suitable = [c for c in suitable if c in ever_unstable]
    bad_others = [c for c in others if c in ever_unstable]
    good_others = [c for c in others if c not in ever_unstable]
    per_speed = "; ".join(f"{rpm:g} rpm: {', '.join(v) or 'none'}" for rpm, v in unstable.items())
    keep = f"{', '.join(suitable)} keep a stable orbit at every speed"
    if bad_suitable:
        verdict = NOT_CONFIRMED
        evidence = f"{', '.join(bad_suitable)} lose a stable orbit (unstable at {per_speed})."
    elif not others or bad_others == others:
        verdict = CONFIRMED
        evidence = keep + (f"; {', '.join(others)} do not." if others else ".")
    elif not bad_others:
        verdict = PARTLY_CONFIRMED
        evidence = (
            f"{keep}, as the paper says, but so do {', '.join(others)}: our model gives no "
            "reason to exclude them."
        )
    else:
        verdict = PARTLY_CONFIRMED
        evidence = (
            f"{keep}; of the others {', '.join(bad_others)} do not, but "
            f"{', '.join(good_others)} do (unstable at {per_speed})."
        )
    return Finding(
        claim=f"{', '.join(PAPER_SUITABLE_CONFIGURATIONS)} keep a stable orbit "
        "(so are the suitable ones).",
        verdict=verdict,
        evidence=evidence,
    )


def fit_range_finding(study: PaperStudy) -> Finding:
    """Our own check: the damper law is used only at the piston speeds it was fitted for."""
    flagged = sorted(k.label for k, s in study.steady.items() if s.beyond_fit_range)
    fastest = max(s.max_piston_speed_m_s for s in study.steady.values())
    limit = study.spec.base.damper_law.valid_speed_m_s
    return Finding(
        claim="Piston speeds stay inside the damper fit's range.",
        verdict=CONFIRMED if not flagged else NOT_CONFIRMED,
        evidence=f"the fastest piston in any run reaches {fastest:.2f} m/s, "
        + (
            f"below the speed the damper law is trusted to ({limit:.2f} m/s)."
            if not flagged
            else f"beyond the speed the damper law is trusted to ({limit:.2f} m/s) in "
            + ", ".join(flagged)
            + "."
        ),
    )


CLAIMS: tuple[Callable[[PaperStudy], Finding | None], ...] = (
    table2_finding,
    inclination_stability_finding,
    recommended_inclination_finding,
    energy_vs_inclination_finding,
    paper_energy_formula_finding,
    damper_count_finding,
    suitable_configurations_finding,
    fit_range_finding,
)


def discuss(study: PaperStudy) -> list[Finding]:
    """Every claim the study's grid can judge, in the order of the report."""
    return [finding for claim in CLAIMS if (finding := claim(study)) is not None]


__all__ = [
    "CLAIMS",
    "CONFIRMED",
    "ENERGY_FLAT_FRACTION",
    "NOT_CONFIRMED",
    "PARTLY_CONFIRMED",
    "VERDICTS",
    "Finding",
    "damper_count_finding",
    "degree_ranges",
    "discuss",
    "energy_vs_inclination_finding",
    "fit_range_finding",
    "inclination_stability_finding",
    "paper_energy_formula_finding",
    "recommended_inclination_finding",
    "suitable_configurations_finding",
    "table2_finding",
]
