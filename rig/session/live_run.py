"""A run as the window starts it: the operator's choices turned into a ``Session``, Qt-free.

``hwm acquire`` and the window build the same session (the card, the calibration in force for
that card, the spin profile, the recording with its metadata); the window's runs differ only in
lasting until the operator stops them unless a length is given, and in holding a constant speed
given by ``rpm`` rather than ramping it back down. A tare is the same as `hwm calibrate tare`:
the load cells read at rest (drive disabled), new zeros appended to the card's history.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from daq import FaultPlan, ManualClock
from recordings import RecordingMetadata
from rig import __version__
from rig.calibration.history import (
    Calibration,
    CalibrationError,
    CalibrationHistory,
    ChannelCalibration,
    read_at_rest,
    tare,
)
from rig.config import ConfigError, RigConfig, as_dict, load_config, to_toml
from rig.config.profiles import ProfileError, SpinProfile, load_profile_file
from rig.output_files import missing_folder
from rig.session import RecordingPlan, Session
from rig.session.device import open_device
from rig.user_input import CommandError

MAX_TARE_SECONDS = 60.0


class LiveRunError(ValueError):
    """The run cannot be started as asked; the message says which choice and why."""


@dataclass(frozen=True, slots=True)
class LiveRequest:
    """What the operator chose. ``rpm`` ramps at the drive's rate and holds; ``profile_path``
    runs a spin profile; neither: the rig file's profile. ``seconds`` None runs until stopped.
    ``record`` None runs without a recording."""

    device: str = "sim"
    config_path: str | None = None
    rpm: float | None = None
    profile_path: str | None = None
    seconds: float | None = None
    record: Path | None = None
    operator: str = ""
    notes: str = ""
    test_properties: Mapping[str, Any] = field(default_factory=dict)
    seed: int | None = None
    calibration_dir: str | None = None
    fast: bool = False  # the simulated card as fast as possible (tests)
    rate: float | None = None  # samples per second per channel instead of the rig file's
    faults: FaultPlan | None = None  # the simulated card told to fail (tests of the run's end)


def load_rig(config_path: str | os.PathLike[str] | None) -> RigConfig:
    try:
        return load_config(Path(config_path) if config_path is not None else None)
    except ConfigError as error:
        raise LiveRunError(str(error)) from None


def history(config: RigConfig, calibration_dir: str | None) -> CalibrationHistory:
    return CalibrationHistory(
        Path(calibration_dir) if calibration_dir else config.calibration_dir()
    )


def _profile(request: LiveRequest, config: RigConfig) -> SpinProfile:
    if request.profile_path is not None and request.rpm is not None:
        raise LiveRunError("give a speed or a profile, not both")
    try:
        if request.profile_path is not None:
            return load_profile_file(Path(request.profile_path))
        if request.rpm is not None:
            rpm = request.rpm
            if not (math.isfinite(rpm) and rpm >= 0):
                raise LiveRunError(f"speed {rpm!r} rpm: must be a number >= 0")
            if rpm == 0:
                return SpinProfile("at rest (0 rpm)", (0.0, 1.0), (0.0, 0.0))
            # At the drive's own acceleration, then held until the run is stopped.
            ramp = max(rpm / config.drive.accel_rpm_per_s, 0.1)
            return SpinProfile(f"ramp to {rpm:g} rpm and hold", (0.0, ramp), (0.0, float(rpm)))
    except ProfileError as error:
        raise LiveRunError(str(error)) from None
    return config.profile


def test_properties(
    config: RigConfig, profile: SpinProfile, seconds: float | None, given: Mapping[str, Any]
) -> dict[str, Any]:
    """The recording's ``test.<property>`` attributes: the rig's, then the operator's own."""
    model = config.model
    out: dict[str, Any] = {
        "damper_configuration": model.configuration,
        "theta_d_deg": model.theta_d_deg,
        "unbalance_mass_kg": model.unbalance_mass_kg,
        "unbalance_radius_m": model.unbalance_radius_m,
        "profile": profile.name,
        "max_rpm": profile.max_rpm,
    }
    if seconds is not None:
        out["seconds"] = seconds
    out.update(given)
    return out


@dataclass(frozen=True, slots=True)
class CheckedRequest:
    """A request that passed every check short of opening the card."""

    config: RigConfig
    profile: SpinProfile
    samples: int | None
    calibration: Calibration


def check_request(request: LiveRequest) -> CheckedRequest:
    """Every refusal of ``request`` that needs no card (the rig file, the speed or profile, the
    length, the recording's file, the calibration), as LiveRunError: the window says them before
    it starts a run's process."""
    config = load_rig(request.config_path)
    if request.rate is not None:
        if not (math.isfinite(request.rate) and request.rate > 0):
            raise LiveRunError(f"rate {request.rate!r} S/s: must be > 0")
        config = config.with_rate(request.rate)
    profile = _profile(request, config)
    setpoint = config.speed_setpoint
    if setpoint is not None and profile.max_rpm * setpoint.volts_per_rpm > setpoint.max_volts:
        raise LiveRunError(
            f"{profile.max_rpm:g} rpm needs {profile.max_rpm * setpoint.volts_per_rpm:g} V, over "
            f"the setpoint output's {setpoint.max_volts:g} V"
        )
    samples = None
    if request.seconds is not None:
        if not (math.isfinite(request.seconds) and request.seconds > 0):
            raise LiveRunError(f"run length {request.seconds!r} s: must be > 0")
        samples = max(1, round(request.seconds * config.sample_rate_hz))
    record = request.record
    if record is not None:
        if record.exists():
            raise LiveRunError(f"{record} already exists; a recording is never overwritten")
        problem = missing_folder(record.parent)
        if problem is not None:
            raise LiveRunError(f"{record}: {problem}")
    try:
        calibration: Calibration = history(config, request.calibration_dir).in_force(
            config, request.device
        )
    except CalibrationError as error:
        raise LiveRunError(str(error)) from None
    return CheckedRequest(config, profile, samples, calibration)


def build_session(request: LiveRequest) -> Session:
    """The session of the run asked for, not started. Raises LiveRunError."""
    checked = check_request(request)
    config, profile, samples = checked.config, checked.profile, checked.samples
    calibration = checked.calibration
    record = request.record
    fast = request.fast and request.device == "sim"
    try:
        source, outputs = open_device(
            config,
            request.device,
            samples,
            realtime=not fast,
            clock=ManualClock() if fast else None,
            seed=request.seed,
            faults=request.faults if request.device == "sim" else None,
        )
    except CommandError as error:
        raise LiveRunError(error.message) from None
    plan = None
    if record is not None:
        metadata = RecordingMetadata(
            operator=request.operator,
            notes=request.notes,
            source=source.description,
            simulated=source.simulated,
            config_text=to_toml(as_dict(config)),
            software_version=__version__,
            test_properties=test_properties(
                config, profile, request.seconds, request.test_properties
            ),
        )
        plan = RecordingPlan(record, metadata, config.session.recording_mode)
    return Session(
        config,
        source,
        outputs,
        calibration=calibration,
        profile=profile,
        recording=plan,
        samples_expected=samples,
    )


def tare_cells(
    device: str,
    config_path: str | None = None,
    *,
    seconds: float | None = None,
    calibration_dir: str | None = None,
    fast: bool = False,
) -> list[ChannelCalibration]:
    """Zero every load cell at rest on ``device`` (drive disabled) and record it in the card's
    calibration history, as `hwm calibrate tare` does; the next run uses the new zeros."""
    config = load_rig(config_path)
    channels = [c.name for c in config.channels if c.sensor in ("spring_cell", "damper_cell")]
    if not channels:
        raise LiveRunError("the rig file has no load cell to tare")
    length = config.tare_seconds if seconds is None else seconds
    if not (math.isfinite(length) and 0 < length <= MAX_TARE_SECONDS):
        raise LiveRunError(f"tare over {length!r} s: must be > 0 and at most 60 s")
    samples = max(1, round(length * config.sample_rate_hz))
    fast = fast and device == "sim"
    try:
        source, outputs = open_device(
            config, device, samples, realtime=not fast, clock=ManualClock() if fast else None
        )
    except CommandError as error:
        raise LiveRunError(error.message) from None
    outputs.safe_state()  # the drum at rest: enable off, setpoint 0
    store = history(config, calibration_dir)
    try:
        volts = read_at_rest(source, channels, samples)
        entries = tare(store.in_force(config, device), volts, device=device)
        store.append(entries)
    except CalibrationError as error:
        raise LiveRunError(str(error)) from None
    finally:
        outputs.safe_state()
    return entries
