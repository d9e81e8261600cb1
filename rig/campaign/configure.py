"""Each run's own rig file: the campaign's rig file with the run's dampers, θD and spin.

The run's configuration replaces the model's dampers and the simulated card's truth alike (so a
campaign on the simulated card shows what the real one would), and the damper cells follow the
dampers they are mounted on: a cell on the rig file's first left damper stays on the first left
damper whatever the configuration, at that damper's index in the run's model (right ones first).
A cell whose damper the run does not fit (the second left one in 1R1L) is left out of the run's
channels, and the alarms that watch it with it. The result is written as a rig file and read back
through the rig file's own validation (``rig.config.parse_config``), so a run is refused for
exactly what a rig file is refused for (a speed the setpoint cannot ask for, a tach that cannot
count it, the card's limits), with the same messages, named by the run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rig.campaign.plan import CampaignPlan, PlanError, PlannedRun
from rig.config import ConfigError, RigConfig, as_dict, parse_config, to_toml
from sim import parse_configuration


@dataclass(frozen=True, slots=True)
class CellPlace:
    """A damper cell of the rig file: its side and place on that side (0: the first)."""

    channel: str
    side: str  # "R" or "L"
    place: int

    @property
    def label(self) -> str:
        return f"{self.side}{self.place + 1}"


@dataclass(frozen=True, slots=True)
class RunRig:
    """A run's rig file, resolved, and what changed in it from the campaign's."""

    run: PlannedRun
    config: RigConfig
    cells: tuple[CellPlace, ...]  # the damper cells the run keeps, on the dampers it fits
    cells_left_out: tuple[CellPlace, ...]  # on dampers the run does not fit

    @property
    def configuration(self) -> str:
        return self.config.model.configuration

    @property
    def theta_d_deg(self) -> float:
        return self.config.model.theta_d_deg


def cell_places(config: RigConfig) -> tuple[CellPlace, ...]:
    """Where the rig file's damper cells are: side and place, from its model's dampers."""
    out: list[CellPlace] = []
    dampers = config.model.dampers
    for c in config.channels:
        if c.damper is None:
            continue
        side = dampers[c.damper].side
        place = sum(1 for d in dampers[: c.damper] if d.side == side)
        out.append(CellPlace(c.name, side, place))
    return tuple(out)


def _side_text(n: int, side: str) -> str:
    word = "right" if side == "R" else "left"
    return f"{n} damper cell{'s' if n != 1 else ''} on the {word}"


def _kept_cells(
    run: PlannedRun, cells: tuple[CellPlace, ...], fitted: dict[str, int]
) -> tuple[CellPlace, ...]:
    """The cells the run uses: those on dampers it fits, or as many as ``instrumented`` asks."""
    have = {side: [c for c in cells if c.side == side] for side in ("R", "L")}
    if run.instrumented is None:
        wanted = {side: min(len(have[side]), fitted[side]) for side in ("R", "L")}
    else:
        n_right, n_left = parse_configuration(run.instrumented)
        wanted = {"R": n_right, "L": n_left}
        for side in ("R", "L"):
            where = f"{run.key}.instrumented = {run.instrumented!r}"
            if wanted[side] > fitted[side]:
                raise PlanError(
                    f"{where}: the run fits {fitted[side]} damper"
                    f"{'s' if fitted[side] != 1 else ''} on the "
                    f"{'right' if side == 'R' else 'left'} ({run.dampers or 'the rig file'})"
                )
            if wanted[side] > len(have[side]):
                names = ", ".join(c.channel for c in have[side]) or "none"
                raise PlanError(
                    f"{where}: more instrumented dampers than damper channels: the rig file has "
                    f"{_side_text(len(have[side]), side)} ({names}); add a [channels] table "
                    "for each further cell"
                )
    kept = [c for c in cells if c.place < wanted[c.side]]
    return tuple(kept)


def _run_rig_dict(
    base: RigConfig, run: PlannedRun, kept: tuple[CellPlace, ...], dropped: set[str]
) -> dict[str, Any]:
    data = as_dict(base)
    configuration = run.dampers or base.model.configuration
    theta = run.theta_d_deg if run.theta_d_deg is not None else base.model.theta_d_deg
    n_right, _ = parse_configuration(configuration)
    for table in (data["model"], data["simulated"]["parameters"]):
        table["configuration"] = configuration
        table["theta_d_deg"] = theta
    index = {c.channel: (c.place if c.side == "R" else n_right + c.place) for c in kept}
    channels = {}
    for name, table in data["channels"].items():
        if name in dropped:
            continue
        if name in index:
            table["damper"] = index[name]
        channels[name] = table
    data["channels"] = channels
    if "alarms" in data:
        data["alarms"] = [a for a in data["alarms"] if a["quantity"] not in dropped]
        if not data["alarms"]:
            del data["alarms"]
    data["profile"] = {
        "kind": "points",
        "times_s": list(run.profile.times_s),
        "rpm": list(run.profile.rpm),
    }
    return data


def run_rig(base: RigConfig, run: PlannedRun, device: str = "sim") -> RunRig:
    """The rig file of ``run``; raises PlanError naming the run and the rig file's rule."""
    cells = cell_places(base)
    configuration = run.dampers or base.model.configuration
    n_right, n_left = parse_configuration(configuration)
    kept = _kept_cells(run, cells, {"R": n_right, "L": n_left})
    dropped = {c.channel for c in cells} - {c.channel for c in kept}
    text = to_toml(_run_rig_dict(base, run, kept, dropped))
    try:
        config = parse_config(text, f"the rig file of {run.label}")
        samples = round(run.seconds * config.sample_rate_hz)
        config.acquisition(device, samples)
    except ConfigError as error:
        raise PlanError(f"{run.label}: {error}") from None
    if samples < 1:
        raise PlanError(
            f"{run.label}: {run.seconds:g} s at {config.sample_rate_hz:g} S/s is no sample"
        )
    left_out = tuple(c for c in cells if c.channel in dropped)
    return RunRig(run, config, kept, left_out)


def check_plan(plan: CampaignPlan, base: RigConfig, device: str = "sim") -> tuple[RunRig, ...]:
    """Every run's rig file, before the first run: the first refusal as PlanError."""
    return tuple(run_rig(base, run, device) for run in plan.runs)


def _dampers_text(configuration: str, theta_d_deg: float) -> str:
    n_right, n_left = parse_configuration(configuration)
    return f"{n_right} right and {n_left} left dampers at θD = {theta_d_deg:g}°"


def instructions(rig: RunRig, previous: RunRig | None, position: str) -> str:
    """What the operator changes on the rig before this run (everything, before the first)."""
    run = rig.run
    lines = [f"{position}: {run.name!r} — {run.speeds_text()}, {run.seconds:g} s"]
    same = (
        previous is not None
        and previous.configuration == rig.configuration
        and previous.theta_d_deg == rig.theta_d_deg
    )
    if same:
        lines.append(
            f"  the dampers stay as they are ({rig.configuration} at θD = {rig.theta_d_deg:g}°)"
        )
    else:
        lines.append(f"  fit {_dampers_text(rig.configuration, rig.theta_d_deg)}")
    cells = ", ".join(f"{c.channel} on {c.label}" for c in rig.cells) or "none"
    before = {(c.channel, c.label) for c in previous.cells} if previous is not None else None
    now = {(c.channel, c.label) for c in rig.cells}
    if before != now:
        lines.append(f"  damper cells: {cells}")
    if rig.cells_left_out:
        off = ", ".join(c.channel for c in rig.cells_left_out)
        lines.append(f"  not used in this run (no damper there): {off}")
    return "\n".join(lines)
