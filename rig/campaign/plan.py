"""A campaign plan: TOML → one frozen ``CampaignPlan``, validated key by key like the rig file.

::

    [campaign]
    name = "damper study"
    operator = "A. Tester"      # optional, recorded with every run
    [[run]]                     # any number, in order
    name = "baseline"
    dampers = "1R2L"
    theta_d_deg = 33.0
    rpm = 600                   # one hold; or a list of holds ([600, 800]); or profile = "file.csv"
    seconds = 20
    [grid]                      # optional: the outer product of its lists, run after the [[run]]s
    dampers = ["2R4L", "3R3L"]
    theta_d_deg = [33.0, 40.0]
    rpm = [600, 800]
    seconds = 20

Every error is a ``PlanError`` that starts with the key path (``run[2].dampers``), gives the value
found and says what is allowed, through the same schema machinery as the rig file
(``rig.config.file_schema``). What needs the rig file (a configuration the damper cells cannot
follow, a speed over the drive's setpoint span) is checked by ``rig.campaign.configure`` before
the first run.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError, field_validator

from rig.config.file_schema import FileModel, PlainText, describe, key_value, why
from rig.config.profiles import (
    GENTLE_RAMP_RPM_PER_S,
    MAX_PROFILE_RPM,
    MAX_PROFILE_S,
    SHORT_RUN_RAMP_SHARE,
    STEADY_WINDOW_S,
    ProfileError,
    SpinProfile,
    for_run_length,
    load_profile_file,
)
from rig.config.textfiles import TextFileError, parse_toml, read_text
from sim import ParameterError, canonical_configuration

# A run's name is its recording's file name (``<name>.h5``): letters, digits, spaces, '.', '_'
# and '-', as every filesystem (Windows' too) takes them, and not ending in a dot or a space.
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 ._-]{0,79}$")
NAME_RULE = (
    "1 to 80 letters, digits, spaces, '.', '_' or '-', starting with a letter or digit and not "
    "ending in '.' or a space (it names the run's recording, <name>.h5)"
)
# Names the folder keeps for itself: a run must not be called like them.
RESERVED_STEMS = ("catalog", "report")
# Each held speed of a list of holds is reached at the gentle ramp (rig.config.profiles), at least
# in this long, and held at least the steady window after it.
MIN_RAMP_S = 1.0
_RPM_WHY = why(f"the model runs up to {MAX_PROFILE_RPM:g} rpm", "upper")
_S_WHY = why("a run lasts at most a day", "upper")


class PlanError(ValueError):
    """A plan that cannot be run; the message names the key path, the value and the rule."""


class CampaignSection(FileModel):
    name: PlainText = Field(min_length=1, description="the campaign's name")
    operator: PlainText = Field(default="", description="who runs it (recorded as notes)")
    notes: PlainText = Field(default="", description="free text, recorded with every run")


def _rpm_list(value: list[float]) -> list[float]:
    for i, rpm in enumerate(value):
        if not 0 <= rpm <= MAX_PROFILE_RPM:
            raise ValueError(
                f"rpm[{i}] = {rpm:g}: must be between 0 and {MAX_PROFILE_RPM:g} rpm "
                "(the model runs up to that)"
            )
    return value


class RunSection(FileModel):
    name: PlainText = Field(min_length=1, description="the run's name, its recording's file name")
    dampers: PlainText | None = Field(default=None, description="the configuration, e.g. 1R2L")
    theta_d_deg: float | None = Field(
        default=None, gt=0, lt=90, description="the dampers' inclination from vertical, degrees"
    )
    instrumented: PlainText | None = Field(
        default=None,
        description="which dampers carry the rig file's damper cells, e.g. 1R2L (the first on "
        "each side)",
    )
    rpm: float | list[float] | None = Field(
        default=None, description="one speed held, or a list of speeds held in turn, rpm"
    )
    profile: PlainText | None = Field(
        default=None, min_length=1, description="a spin profile file (CSV or TOML)"
    )
    seconds: float | None = Field(
        default=None,
        gt=0,
        le=MAX_PROFILE_S,
        description="the run's length (a list of speeds: each speed's)",
        json_schema_extra=_S_WHY,
    )
    notes: PlainText = Field(default="", description="free text, recorded with the run")

    @field_validator("rpm")
    @classmethod
    def _speeds(cls, value: float | list[float] | None) -> float | list[float] | None:
        if isinstance(value, list):
            if not value:
                raise ValueError("rpm = []: give at least one speed")
            return _rpm_list(value)
        if value is not None and not 0 <= value <= MAX_PROFILE_RPM:
            raise ValueError(
                f"must be between 0 and {MAX_PROFILE_RPM:g} rpm (the model runs up to that)"
            )
        return value


class GridSection(FileModel):
    dampers: list[PlainText] = Field(min_length=1, description='configurations, e.g. ["1R1L"]')
    theta_d_deg: list[float] | None = Field(
        default=None, min_length=1, description="inclinations, degrees"
    )
    rpm: list[float] = Field(min_length=1, description="speeds, one run each, rpm")
    seconds: float = Field(
        gt=0, le=MAX_PROFILE_S, description="each run's length", json_schema_extra=_S_WHY
    )
    instrumented: PlainText | None = Field(default=None, description="as a run's")
    notes: PlainText = Field(default="", description="free text, recorded with each run")

    @field_validator("rpm")
    @classmethod
    def _speeds(cls, value: list[float]) -> list[float]:
        return _rpm_list(value)

    @field_validator("theta_d_deg")
    @classmethod
    def _angles(cls, value: list[float] | None) -> list[float] | None:
        for i, angle in enumerate(value or ()):
            if not 0 < angle < 90:
                raise ValueError(
                    f"theta_d_deg[{i}] = {angle:g}: must lie strictly between 0 and 90"
                )
        return value


class PlanFile(FileModel):
    campaign: CampaignSection
    run: list[RunSection] = Field(default_factory=list, description="the runs, in order")
    grid: GridSection | None = None


@dataclass(frozen=True, slots=True)
class PlannedRun:
    """One run of the plan, resolved. ``key`` is where it is written (``run[2]`` or ``grid``);
    ``dampers`` and ``theta_d_deg`` None: the rig file's; ``instrumented`` None: every damper
    cell of the rig file that the configuration still fits."""

    index: int
    key: str
    name: str
    dampers: str | None
    theta_d_deg: float | None
    instrumented: str | None
    profile: SpinProfile
    seconds: float
    holds_rpm: tuple[float, ...]  # the speeds the run holds (empty: a profile file's)
    notes: str = ""

    @property
    def file_name(self) -> str:
        return f"{self.name}.h5"

    @property
    def label(self) -> str:
        return f"{self.key} {self.name!r}"

    def speeds_text(self) -> str:
        if not self.holds_rpm:
            return f"profile {self.profile.name}"
        return ", ".join(f"{rpm:g}" for rpm in self.holds_rpm) + " rpm"


@dataclass(frozen=True, slots=True)
class CampaignPlan:
    name: str
    operator: str
    notes: str
    runs: tuple[PlannedRun, ...]
    source: str = ""  # the plan file, for messages

    def run_named(self, name: str) -> PlannedRun | None:
        return next((r for r in self.runs if r.name.casefold() == name.casefold()), None)


def _configuration(key: str, text: str | None) -> str | None:
    if text is None:
        return None
    try:
        return canonical_configuration(text)
    except ParameterError as error:
        raise PlanError(f"{key_value(key, text)}: {error}") from None


def _held_speeds(key: str, speeds: list[float], seconds: float) -> SpinProfile:
    """Each speed reached at the gentle ramp and held to the end of its ``seconds``, in turn,
    then back to rest: the holds the run's comparison finds."""
    times, rpm = [0.0], [0.0]
    start, previous = 0.0, 0.0
    for i, speed in enumerate(speeds):
        gentle = abs(speed - previous) / GENTLE_RAMP_RPM_PER_S
        ramp = max(MIN_RAMP_S, min(gentle, SHORT_RUN_RAMP_SHARE * seconds))
        if seconds < ramp + STEADY_WINDOW_S:
            raise PlanError(
                f"{key_value(key + '.seconds', seconds)}: too short to reach rpm[{i}] = "
                f"{speed:g} ({ramp:.3g} s of ramp) and hold it for the {STEADY_WINDOW_S:g} s "
                f"steady window; give at least {math.ceil(ramp + STEADY_WINDOW_S)} s"
            )
        times += [start + ramp, start + seconds]
        rpm += [speed, speed]
        start, previous = start + seconds, speed
    times.append(start + max(MIN_RAMP_S, previous / (2 * GENTLE_RAMP_RPM_PER_S)))
    rpm.append(0.0)
    label = ", ".join(f"{s:g}" for s in speeds)
    return SpinProfile(f"holds at {label} rpm, {seconds:g} s each", tuple(times), tuple(rpm))


def _spin(
    key: str, section: RunSection, base_dir: Path | None
) -> tuple[SpinProfile, float, tuple[float, ...]]:
    if (section.rpm is None) == (section.profile is None):
        raise PlanError(f"{key}: give rpm (one speed or a list) or profile (a file), not both")
    try:
        if section.profile is not None:
            path = Path(section.profile)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
            profile = load_profile_file(path)
            seconds = section.seconds if section.seconds is not None else profile.duration_s
            return profile, seconds, ()
        if section.seconds is None:
            raise PlanError(f"{key}.seconds: missing; a run at rpm = ... needs its length")
        if isinstance(section.rpm, list):
            speeds = [float(v) for v in section.rpm]
            profile = _held_speeds(key, speeds, section.seconds)
            return profile, profile.duration_s, tuple(speeds)
        assert section.rpm is not None
        rpm = float(section.rpm)
        return for_run_length(rpm, section.seconds), section.seconds, (rpm,)
    except ProfileError as error:
        raise PlanError(f"{key}.profile: {error}") from None


def _check_name(key: str, name: str, seen: dict[str, str]) -> None:
    if not _NAME.match(name) or name.endswith((".", " ")):
        raise PlanError(f"{key_value(key + '.name', name)}: must be {NAME_RULE}")
    folded = name.casefold()
    if folded in RESERVED_STEMS or re.search(r"\.(cut|earlier)-\d+$", folded):
        raise PlanError(
            f"{key_value(key + '.name', name)}: the campaign folder keeps this name for itself "
            "(catalog, report, <run>.cut-N, <run>.earlier-N)"
        )
    # Windows' filesystems do not tell case apart: two names that differ only in case are one
    # file there.
    if folded in seen:
        raise PlanError(f"{key_value(key + '.name', name)}: {seen[folded]} has this name already")
    seen[folded] = key


def _grid_runs(grid: GridSection, first: int, seen: dict[str, str]) -> list[PlannedRun]:
    runs: list[PlannedRun] = []
    configurations = [_configuration(f"grid.dampers[{i}]", d) for i, d in enumerate(grid.dampers)]
    angles: list[float | None] = list(grid.theta_d_deg) if grid.theta_d_deg else [None]
    instrumented = _configuration("grid.instrumented", grid.instrumented)
    for dampers, angle, rpm in itertools.product(configurations, angles, grid.rpm):
        assert dampers is not None
        parts = [dampers] + ([f"{angle:g}deg"] if angle is not None else []) + [f"{rpm:g}rpm"]
        name = "-".join(parts)
        key = "grid"
        _check_name(key, name, seen)
        runs.append(
            PlannedRun(
                index=first + len(runs),
                key=key,
                name=name,
                dampers=dampers,
                theta_d_deg=angle,
                instrumented=instrumented,
                profile=for_run_length(float(rpm), grid.seconds),
                seconds=grid.seconds,
                holds_rpm=(float(rpm),),
                notes=grid.notes,
            )
        )
    return runs


def parse_plan(text: str, source: str = "<plan>", base_dir: Path | None = None) -> CampaignPlan:
    """A plan's text, validated; raises PlanError naming the key (and ``source``)."""
    try:
        data = parse_toml(text, source)
    except TextFileError as error:
        raise PlanError(str(error)) from None
    try:
        file = PlanFile.model_validate(data)
    except ValidationError as error:
        raise PlanError(f"{source}: {describe(error, PlanFile)}") from None
    except RecursionError:
        raise PlanError(f"{source}: nested too deeply") from None
    try:
        runs: list[PlannedRun] = []
        seen: dict[str, str] = {}
        for i, section in enumerate(file.run):
            key = f"run[{i}]"
            _check_name(key, section.name, seen)
            profile, seconds, holds = _spin(key, section, base_dir)
            runs.append(
                PlannedRun(
                    index=len(runs),
                    key=key,
                    name=section.name,
                    dampers=_configuration(key + ".dampers", section.dampers),
                    theta_d_deg=section.theta_d_deg,
                    instrumented=_configuration(key + ".instrumented", section.instrumented),
                    profile=profile,
                    seconds=seconds,
                    holds_rpm=holds,
                    notes=section.notes,
                )
            )
        if file.grid is not None:
            runs.extend(_grid_runs(file.grid, len(runs), seen))
        if not runs:
            raise PlanError("the plan has no run: give [[run]] tables or a [grid]")
    except PlanError as error:
        raise PlanError(f"{source}: {error}") from None
    c = file.campaign
    return CampaignPlan(c.name, c.operator, c.notes, tuple(runs), source)


def load_plan(path: Path | str) -> CampaignPlan:
    """The plan at ``path``; raises PlanError (also for a missing or unreadable file)."""
    file = Path(path)
    try:
        text = read_text(file, "plan")
    except TextFileError as error:
        raise PlanError(str(error)) from None
    return parse_plan(text, str(file), file.parent)


def plan_summary(plan: CampaignPlan) -> list[dict[str, Any]]:
    """The runs as plain values (``--json``, the window's table)."""
    return [
        {
            "index": r.index,
            "name": r.name,
            "dampers": r.dampers,
            "theta_d_deg": r.theta_d_deg,
            "speeds": r.speeds_text(),
            "seconds": r.seconds,
            "file": r.file_name,
        }
        for r in plan.runs
    ]
