"""A campaign's runs, one session each: what the CLI and the window both drive.

``Campaign`` holds the plan, every run's rig file (checked before the first run), the folder and
the catalog. For each run it says what to change on the rig (``instructions``), builds the run's
session (``session_for``: the card opened for the run's configuration, its recording named after
the run with the campaign, the run and its configuration in its metadata) and, once the run has
ended, indexes its recording (``finished``). Which runs are left is read from the folder every
time (``states``), never kept: a campaign killed at any moment resumes from its files.

On the simulated card the virtual rig's truth and its wiring follow the run: its dampers are the
run's (the rig file's true parameters with the run's configuration and θD), and each damper
cell's input reads the damper the cell is on in that configuration.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from daq import DEFAULT_WIRING, BlockSource, DaqError, ManualClock, RigOutputs, open_card
from recordings import RecordingMetadata
from rig import __version__
from rig.calibration.history import Calibration, CalibrationError, CalibrationHistory
from rig.campaign.catalog import Catalog
from rig.campaign.configure import RunRig, check_plan, instructions
from rig.campaign.folder import CAMPAIGN_VERSION, CampaignFolder, RunState
from rig.campaign.plan import CampaignPlan, PlanError, PlannedRun
from rig.config import ConfigError, RigConfig, as_dict, simulated_rig, to_toml
from rig.session import RecordingPlan, RunResult, Session


class CampaignError(ValueError):
    """A campaign that cannot go on as asked; the message says which run and why."""


@dataclass(frozen=True, slots=True)
class RunStatus:
    rig: RunRig
    state: RunState
    samples: int = 0

    @property
    def run(self) -> PlannedRun:
        return self.rig.run


def _wiring(config: RigConfig) -> dict[str, str]:
    """The virtual rig's inputs for this run: each damper cell reads the damper it is on."""
    wiring = {k: v for k, v in DEFAULT_WIRING.items() if not v.startswith("damper_")}
    for c in config.channels:
        if c.damper is not None:
            wiring[c.physical_channel] = f"damper_{c.damper}"
    return wiring


def open_run_card(
    config: RigConfig, device: str, samples: int, *, fast: bool, seed: int | None
) -> tuple[BlockSource, RigOutputs]:
    """The card for one run; the simulated one with the run's truth and wiring."""
    simulated = device == "sim"
    realtime = not (simulated and fast)
    try:
        rig = dataclasses.replace(simulated_rig(config), wiring=_wiring(config))
        return open_card(
            config.acquisition(device, samples),
            device,
            clock=None if realtime else ManualClock(),
            realtime=realtime,
            seed=config.simulated.seed if seed is None else seed,
            true_parameters=config.simulated.true_parameters,
            rig=rig,
        )
    except (ConfigError, DaqError) as error:
        raise CampaignError(str(error)) from None


def test_properties(plan: CampaignPlan, rig: RunRig, device: str) -> dict[str, Any]:
    """The recording's ``test.*`` attributes: the campaign, the run and its configuration."""
    run, model = rig.run, rig.config.model
    return {
        "campaign": plan.name,
        "campaign_version": CAMPAIGN_VERSION,
        "run_name": run.name,
        "run_index": run.index,
        "device": device,
        "damper_configuration": model.configuration,
        "theta_d_deg": model.theta_d_deg,
        "instrumented": "".join(c.label for c in rig.cells),
        "unbalance_mass_kg": model.unbalance_mass_kg,
        "unbalance_radius_m": model.unbalance_radius_m,
        "profile": run.profile.name,
        "max_rpm": run.profile.max_rpm,
        "seconds": run.seconds,
    }


class Campaign:
    """One plan run into one folder (see the module doc). ``open`` takes the folder's lock."""

    def __init__(
        self,
        plan: CampaignPlan,
        base: RigConfig,
        folder: Path,
        *,
        device: str = "sim",
        fast: bool = False,
        seed: int | None = None,
        calibration: CalibrationHistory | None = None,
        notify: Callable[[str], None] = lambda _: None,
    ) -> None:
        try:
            self.rigs = check_plan(plan, base, device)  # every refusal before the first run
        except PlanError as error:
            source = f"{plan.source}: " if plan.source else ""
            raise CampaignError(f"{source}{error}") from None
        self.plan = plan
        self.base = base
        self.device = device
        self.fast = fast and device == "sim"
        self.seed = seed
        self.folder = CampaignFolder(folder, plan)
        self.catalog = Catalog(folder, notify=notify)
        self._history = calibration or CalibrationHistory(base.calibration_dir())
        self.notify = notify

    def open(self) -> None:
        self.folder.open()

    def close(self) -> None:
        self.folder.close()

    def __enter__(self) -> Campaign:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state, read from the folder ----------------------------------------------------------

    def states(self) -> list[RunStatus]:
        out = []
        for rig in self.rigs:
            state, info = self.folder.state(rig.run)
            if state == "done" and info is not None:
                self.folder.check_matches(rig, info)
            out.append(RunStatus(rig, state, info.samples if info is not None else 0))
        return out

    def started(self) -> bool:
        """Some run of the plan has a recording (done or cut) in the folder."""
        return any(s.state != "pending" for s in self.states())

    def instructions(self, rig: RunRig, previous: RunRig | None = None) -> str:
        n = len(self.rigs)
        return instructions(rig, previous, f"run {rig.run.index + 1} of {n}")

    # -- one run ------------------------------------------------------------------------------

    def prepare(self, run: PlannedRun, *, repeat: bool = False) -> None:
        """Before a run: a cut recording of it (or, to ``repeat`` it, a done one) is set aside
        and indexed as not counted."""
        state, _ = self.folder.state(run)
        if state == "pending":
            return
        if state == "done" and not repeat:
            raise CampaignError(f"{run.label} is done already ({run.file_name})")
        moved = self.folder.set_aside(run, "cut" if state == "cut" else "earlier")
        self.notify(f"{run.file_name} set aside as {moved.name} ({state}: kept, not counted)")
        self.catalog.moved(self.folder.recording_path(run), moved)

    def calibration(self, config: RigConfig) -> Calibration:
        try:
            return self._history.in_force(config, self.device)
        except CalibrationError as error:
            raise CampaignError(str(error)) from None

    def session_for(self, rig: RunRig) -> Session:
        """The run's session, not started (its recording ``<run>.h5`` in the folder)."""
        run, config = rig.run, rig.config
        path = self.folder.recording_path(run)
        if path.exists():
            raise CampaignError(f"{path} already exists; a recording is never overwritten")
        samples = round(run.seconds * config.sample_rate_hz)
        calibration = self.calibration(config)
        source, outputs = open_run_card(
            config, self.device, samples, fast=self.fast, seed=self.seed
        )
        notes = "; ".join(n for n in (self.plan.notes, run.notes) if n)
        metadata = RecordingMetadata(
            operator=self.plan.operator,
            notes=notes,
            source=source.description,
            simulated=source.simulated,
            config_text=to_toml(as_dict(config)),
            software_version=__version__,
            test_properties=test_properties(self.plan, rig, self.device),
        )
        return Session(
            config,
            source,
            outputs,
            calibration=calibration,
            profile=run.profile,
            recording=RecordingPlan(path, metadata, "all"),
            samples_expected=samples,
        )

    def finished(self, rig: RunRig, result: RunResult) -> None:
        """Index the run's recording with the holds its session found (a replay of it finds
        the same: rig.replay)."""
        path = self.folder.recording_path(rig.run)
        if path.exists():
            self.catalog.add([path], holds={path: result.holds})
