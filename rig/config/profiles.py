"""Spin profiles: the drum speed the session asks the drive for, as a function of time.

A profile is piecewise linear through (time s, rpm) points and holds its last point. It comes from
the rig file's ``[profile]`` table, from a CSV of ``time_s,rpm`` rows, or from ``--rpm N`` (ramp,
hold, ramp down). The default is a washing machine's spin-up: a slow distribution phase (the
laundry spreads against the drum at ~90 rpm), then a ramp to 600 rpm, a hold, and a ramp down.
"""

from __future__ import annotations

import csv
import itertools
import math
from argparse import ArgumentTypeError
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Discriminator, Field, Tag, ValidationError

from rig.config.file_schema import FileModel, PlainText, describe, why
from rig.config.textfiles import TextFileError, read_text, read_toml, short_repr
from rig.user_input import number as cli_number
from sim import ParameterError, RampProfile


class ProfileError(ValueError):
    """A profile that cannot be used; the message names the field or the file line."""


@dataclass(frozen=True, slots=True)
class SpinProfile:
    """Speed setpoint through ``points`` (time s, rpm); ``name`` says where it came from."""

    name: str
    times_s: tuple[float, ...]
    rpm: tuple[float, ...]

    def __post_init__(self) -> None:
        try:
            RampProfile(self.times_s, self.rpm)
        except ParameterError as error:
            raise ProfileError(f"profile {self.name!r}: {error}") from None
        if self.times_s[0] != 0.0:
            raise ProfileError(
                f"profile {self.name!r}: the first point is at {self.times_s[0]:g} s; it must be "
                "at 0 s (the start of the run)"
            )

    @property
    def duration_s(self) -> float:
        return self.times_s[-1]

    @property
    def max_rpm(self) -> float:
        return max(self.rpm)

    def rpm_at(self, time_s: float) -> float:
        return float(np.interp(time_s, self.times_s, self.rpm))

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "times_s": list(self.times_s), "rpm": list(self.rpm)}


def washing_spin_up() -> SpinProfile:
    """The default 20 s demo: distribute at 90 rpm, ramp to 600 rpm (about 100 rpm/s, which a
    washing-machine drive follows), hold 7 s for a steady orbit, ramp down."""
    return SpinProfile(
        "washing spin-up to 600 rpm",
        (0.0, 2.0, 5.0, 10.0, 17.0, 20.0),
        (0.0, 90.0, 90.0, 600.0, 600.0, 0.0),
    )


def ramp_hold(
    rpm: float,
    *,
    ramp_s: float | None = None,
    hold_s: float = 10.0,
    ramp_down_s: float | None = None,
) -> SpinProfile:
    """Ramp to ``rpm`` over ``ramp_s`` (default: at 100 rpm/s, at least 2 s), hold, ramp down."""
    if not (math.isfinite(rpm) and rpm > 0):
        raise ProfileError(f"rpm = {rpm!r}: must be a number > 0")
    up = ramp_s if ramp_s is not None else max(2.0, rpm / 100.0)
    down = ramp_down_s if ramp_down_s is not None else max(2.0, rpm / 200.0)
    for label, value in (("ramp_s", up), ("hold_s", hold_s), ("ramp_down_s", down)):
        if not (math.isfinite(value) and value > 0):
            raise ProfileError(f"{label} = {value!r}: must be > 0 s")
    return SpinProfile(
        f"ramp to {rpm:g} rpm, hold {hold_s:g} s",
        (0.0, up, up + hold_s, up + hold_s + down),
        (0.0, float(rpm), float(rpm), 0.0),
    )


# A washing-machine drive follows about this much; faster requests only make it lag.
GENTLE_RAMP_RPM_PER_S = 100.0
# The share of a short run spent reaching speed, so that most of it is at speed.
SHORT_RUN_RAMP_SHARE = 0.4
# The session's steady window (``session.steady_window_s``): a hold shorter than this gives no
# steady figures.
STEADY_WINDOW_S = 2.0


def for_run_length(
    rpm: float, seconds: float, *, steady_window_s: float = STEADY_WINDOW_S
) -> SpinProfile:
    """``--rpm N`` with a run of ``seconds``: ramp up, hold, and be back at 0 at the end.

    The gentle shape (ramp at 100 rpm/s, at least 2 s; hold; ramp down at half that) is used
    when its hold is at least the steady window plus the ramp-down (``min_hold``), so that the
    steady figures have room. A shorter run still runs as asked: it ramps up (over at most 40 %
    of the run) and holds to the end, where the session's stop brings the drive to 0 (setpoint
    0, enable off), so the recording is mostly at the requested speed. That hold is kept at
    most ``min_hold``, the gentle shape's hold where it takes over (the ramp is then slower than
    the gentle one), so the hold never shrinks as the run grows. ``--rpm 0`` records the rig at
    rest (for a tare or a noise check)."""
    if not (math.isfinite(rpm) and rpm >= 0):
        raise ProfileError(f"--rpm {rpm!r}: must be a number >= 0")
    if not (math.isfinite(seconds) and seconds > 0):
        raise ProfileError(f"--seconds {seconds!r}: must be a number > 0")
    if rpm == 0:
        return SpinProfile("at rest (0 rpm)", (0.0, seconds), (0.0, 0.0))
    up = max(2.0, rpm / GENTLE_RAMP_RPM_PER_S)
    down = max(2.0, rpm / (2 * GENTLE_RAMP_RPM_PER_S))
    min_hold = steady_window_s + down
    hold = seconds - up - down
    if hold >= min_hold:
        return ramp_hold(rpm, ramp_s=up, hold_s=hold, ramp_down_s=down)
    ramp = max(min(up, SHORT_RUN_RAMP_SHARE * seconds), seconds - min_hold)
    return SpinProfile(
        f"ramp to {rpm:g} rpm over {ramp:.3g} s, hold to the end of the {seconds:g} s run",
        (0.0, ramp, seconds),
        (0.0, float(rpm), float(rpm)),
    )


def hold_s(profile: SpinProfile) -> float:
    """How long the profile holds its top speed (its longest stretch at ``max_rpm``)."""
    top = profile.max_rpm
    longest = 0.0
    points = list(zip(profile.times_s, profile.rpm, strict=True))
    for (t0, r0), (t1, r1) in itertools.pairwise(points):
        if r0 == r1 == top:
            longest = max(longest, t1 - t0)
    return longest


def load_csv(path: Path) -> SpinProfile:
    """Rows ``time_s,rpm``; a header row and lines starting with ``#`` are skipped."""
    try:
        text = read_text(path, "profile file")
    except TextFileError as error:
        raise ProfileError(str(error)) from None
    times: list[float] = []
    speeds: list[float] = []
    for number, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
            continue
        if len(row) != 2:
            raise ProfileError(
                f"{path}:{number}: expected 'time_s,rpm', got {short_repr(','.join(row))}"
            )
        try:
            float(row[0]), float(row[1])
        except ValueError:
            if not times:  # a header line
                continue
            raise ProfileError(
                f"{path}:{number}: {short_repr(','.join(row))} is not two numbers"
            ) from None
        # Through the one parser of a user's numbers, with a profile's own limits.
        column = "time_s"
        try:
            t = cli_number(row[0], minimum=0.0, maximum=MAX_PROFILE_S, unit="s", why=_DAY)
            column = "rpm"
            n = cli_number(row[1], minimum=0.0, maximum=MAX_PROFILE_RPM, unit="rpm", why=_TOP)
        except ArgumentTypeError as error:
            raise ProfileError(f"{path}:{number}: {column} {error}") from None
        times.append(t)
        speeds.append(n)
    if not times:
        raise ProfileError(f"profile file {path}: no 'time_s,rpm' rows")
    return SpinProfile(path.name, tuple(times), tuple(speeds))


# -- the TOML profile table (a rig file's [profile], or a profile file of its own) --------------

# The fastest a profile may ask for: the model's speed cap (sim/: at most 5000 rpm).
MAX_PROFILE_RPM = 5000.0
# The longest profile: a day. Longer is a typo (a run's samples are counted in 64-bit numbers,
# and a recording of it would not fit any disk).
MAX_PROFILE_S = 86_400.0

_DAY = "a profile lasts at most a day"
_TOP = f"the model runs up to {MAX_PROFILE_RPM:g} rpm"
_RPM_WHY = why(f"the model runs up to {MAX_PROFILE_RPM:g} rpm", "upper")
_S_WHY = why("a profile lasts at most a day", "upper")


class WashingTable(FileModel):
    kind: Literal["washing"] = "washing"


class RampTable(FileModel):
    kind: Literal["ramp"]
    rpm: float = Field(
        gt=0, le=MAX_PROFILE_RPM, description="the target rpm", json_schema_extra=_RPM_WHY
    )
    ramp_s: float | None = Field(default=None, gt=0, le=MAX_PROFILE_S, json_schema_extra=_S_WHY)
    hold_s: float = Field(default=10.0, gt=0, le=MAX_PROFILE_S, json_schema_extra=_S_WHY)
    ramp_down_s: float | None = Field(
        default=None, gt=0, le=MAX_PROFILE_S, json_schema_extra=_S_WHY
    )


class PointsTable(FileModel):
    kind: Literal["points"]
    times_s: list[float] = Field(min_length=2, description="a list of times, s, from 0")
    rpm: list[float] = Field(min_length=2, description="a list of speeds, rpm, one per time")


class CsvTable(FileModel):
    kind: Literal["csv"]
    file: PlainText = Field(min_length=1, description="a CSV file of time_s,rpm rows")


def _kind(table: Any) -> str | None:
    """The profile's kind; none given means the washing spin-up, but only for a table that sets
    nothing else (``rpm = 700`` alone is a ramp or points profile without its kind)."""
    if not isinstance(table, dict):
        return None
    kind = table.get("kind")
    if kind is None:
        return "washing" if not table else None
    return kind if isinstance(kind, str) else None


ProfileTable = Annotated[
    Annotated[WashingTable, Tag("washing")]
    | Annotated[RampTable, Tag("ramp")]
    | Annotated[PointsTable, Tag("points")]
    | Annotated[CsvTable, Tag("csv")],
    Discriminator(_kind),
]


class _ProfileFile(FileModel):
    """A profile file: its [profile] table (or the same keys at the top level)."""

    profile: ProfileTable


RIG_FILE_PROFILE = "rig file profile"  # a points profile's name, given in the rig file


def from_table(
    table: Mapping[str, Any], where: str, base_dir: Path | None, source: str = RIG_FILE_PROFILE
) -> SpinProfile:
    """A profile table: ``kind = "washing"`` (the default), ``"ramp"`` (``rpm``, ``ramp_s``,
    ``hold_s``, ``ramp_down_s``), ``"points"`` (``times_s``, ``rpm`` lists) or ``"csv"``
    (``file``, relative to ``base_dir``, the folder of the file holding the table).
    ``where`` is the table's key path in messages; ``source`` names a points profile (the file
    it came from)."""
    try:
        parsed = _ProfileFile.model_validate({"profile": dict(table)}).profile
    except ValidationError as error:
        message = describe(error, _ProfileFile)[len("profile") :]
        raise ProfileError(where + message if where else message.lstrip(".")) from None
    return from_section(parsed, where, base_dir, source)


def from_section(
    table: WashingTable | RampTable | PointsTable | CsvTable,
    where: str,
    base_dir: Path | None,
    source: str = RIG_FILE_PROFILE,
) -> SpinProfile:
    """The profile a validated table describes; ``source`` names a table of points (the others
    name themselves: the washing spin-up, the ramp, the CSV file)."""
    if isinstance(table, WashingTable):
        return washing_spin_up()
    if isinstance(table, RampTable):
        try:
            return ramp_hold(
                table.rpm, ramp_s=table.ramp_s, hold_s=table.hold_s, ramp_down_s=table.ramp_down_s
            )
        except ProfileError as error:
            raise ProfileError(f"{where}: {error}") from None
    if isinstance(table, PointsTable):
        if len(table.times_s) != len(table.rpm):
            raise ProfileError(
                f"{where}: times_s has {len(table.times_s)} points and rpm {len(table.rpm)}; "
                "give one speed per time"
            )
        _check_points(table.times_s, table.rpm, where)
        return SpinProfile(source, tuple(table.times_s), tuple(table.rpm))
    path = Path(table.file)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return load_csv(path)


def _check_points(times: list[float], rpm: list[float], where: str) -> None:
    for i, value in enumerate(rpm):
        if not 0 <= value <= MAX_PROFILE_RPM:
            raise ProfileError(
                f"{where}.rpm[{i}] = {value:g}: must be between 0 and {MAX_PROFILE_RPM:g} "
                f"({_RPM_WHY['why']})"
            )
    if times and times[-1] > MAX_PROFILE_S:
        raise ProfileError(
            f"{where}.times_s[{len(times) - 1}] = {times[-1]:g}: must be <= {MAX_PROFILE_S:g} "
            f"({_S_WHY['why']})"
        )


def load_profile_file(path: Path) -> SpinProfile:
    """``--profile FILE``: a CSV, or a TOML file holding a ``[profile]`` table (or the same keys
    at its top level). See docs/profiles.md."""
    if path.suffix.lower() != ".toml":
        return load_csv(path)
    try:
        data = read_toml(path, "profile file")
    except TextFileError as error:
        raise ProfileError(str(error)) from None
    where = "profile" if "profile" in data else ""
    table = data["profile"] if where else data
    if where and len(data) > 1:
        others = ", ".join(k for k in data if k != "profile")
        raise ProfileError(
            f"{path}: a profile file holds a [profile] table and nothing else (found {others})"
        )
    if not isinstance(table, dict):
        raise ProfileError(f"{path}: profile must be a table [profile], got {short_repr(table)}")
    try:
        # Named for its file, as a CSV profile is: "rig file profile" in the recording sent a
        # reader to the rig file for a profile it does not hold.
        return from_table(table, where, path.parent, source=path.name)
    except ProfileError as error:
        raise ProfileError(f"{path}: {error}") from None


def _drum_peak(
    profile: SpinProfile, accel_rpm_per_s: float, brake_rpm_per_s: float, seconds: float
) -> float:
    """The highest speed the drive reaches within ``seconds``, following the profile at its
    ramp limits from rest."""
    steps = 20_000
    dt = seconds / steps
    times = (np.arange(steps) + 1) * dt
    target = np.interp(times, profile.times_s, profile.rpm)
    speed = peak = 0.0
    for wanted in target.tolist():
        speed += min(max(wanted - speed, -brake_rpm_per_s * dt), accel_rpm_per_s * dt)
        peak = max(peak, speed)
    return peak


def drive_follows(
    profile: SpinProfile,
    accel_rpm_per_s: float,
    brake_rpm_per_s: float,
    seconds: float | None = None,
) -> str:
    """A note when the profile ramps faster than the drive can follow (empty if it can): when
    the drum really reaches the profile's top speed, which is what a short run's user needs to
    know to read its steady-state figures, or, when that is after the run's end (``seconds``,
    default the profile's length), the speed it gets to."""
    up = [
        (r1 - r0) / (t1 - t0)
        for t0, t1, r0, r1 in zip(
            profile.times_s, profile.times_s[1:], profile.rpm, profile.rpm[1:], strict=False
        )
    ]
    down = [-rate for rate in up if rate < 0]
    if max(up, default=0.0) <= accel_rpm_per_s and max(down, default=0.0) <= brake_rpm_per_s:
        return ""
    top = profile.max_rpm
    asked = profile.times_s[profile.rpm.index(top)]
    reached = asked + max(0.0, top / accel_rpm_per_s - asked)
    limits = f"the drive ramps at {accel_rpm_per_s:g} rpm/s (brakes at {brake_rpm_per_s:g})"
    length = profile.duration_s if seconds is None else seconds
    if reached > length + 1e-9:
        peak = _drum_peak(profile, accel_rpm_per_s, brake_rpm_per_s, length)
        return (
            f"{limits}: the drive does not reach {top:g} rpm within the {length:g} s run "
            f"(it gets to {peak:.0f} rpm)"
        )
    if reached - asked < 0.05:
        # The top speed comes on time: what the drive cannot follow is a steeper stretch
        # elsewhere (a fast ramp down, or an intermediate step).
        return (
            f"{limits}: {top:g} rpm is reached on time at {asked:g} s, but the drum lags where "
            f"the profile changes faster (up to {max(up, default=0.0):g} rpm/s up, "
            f"{max(down, default=0.0):g} rpm/s down)"
        )
    return f"{limits}: {top:g} rpm is reached at {reached:.1f} s, not {asked:g} s"
