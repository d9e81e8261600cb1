"""Replaying a recording through the same session pipeline as a live run.

An HDF5 recording made by ``hwm acquire`` holds the resolved rig file it ran with, the calibration
in force on every channel, the raw volts and the commanded speed (``setpoint_rpm``, the speed the
model falls back on while the tub does not orbit). Replayed with those, in blocks of the size the
run used, the session repeats the live run's arithmetic exactly, so its figures are the live
run's figures. ``--config FILE`` replaces the stored rig file, but the stored calibration is
still used (``calibration="config"`` takes the rig file's datasheet values instead). Whenever an
HDF5 recording is not replayed with its own rig file or calibration, ``ReplayPlan.notices`` says
so and why (a rig file given, a stored rig file that does not parse, a stored calibration that
does not fit the rig file's channels). A TDMS file is replayed with the rig file given, or the
bundled default: its channels must carry that file's channel names (map them with a channel
map) and their volts are calibrated with that file's datasheet values.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from daq import Clock
from recordings import (
    Recording,
    RecordingBase,
    RecordingFormatError,
    RecordingWriter,
    ReplaySource,
    open_recording,
)
from rig.calibration.history import Calibration, ChannelCalibration
from rig.config import ConfigError, RigConfig, load_config, parse_config

if TYPE_CHECKING:
    from rig.session import Session
    from rig.session.playback import RecordedTraces

FloatArray = npt.NDArray[np.float64]
CalibrationChoice = Literal["recording", "config"]
CALIBRATION_CHOICES: tuple[str, ...] = ("recording", "config")
PLAYBACK_BLOCK_S = 1.0  # the block a played-back replay reads (rig/session/playback.py)


class ReplayError(ValueError):
    """The file cannot be replayed; the message says which file and why."""


@dataclass(frozen=True, slots=True)
class ReplayPlan:
    session: Session
    recording: RecordingBase
    config_from_recording: bool
    calibration_from_recording: bool
    # Why the recording's own rig file or calibration was not used, one line each.
    notices: tuple[str, ...] = ()
    # playback asked for: "" when the recorded model traces are played back, else why not.
    live_model_because: str = ""


def _recording_calibration(
    recording: RecordingBase, config: RigConfig
) -> tuple[Calibration | None, str]:
    """The calibration stored with the recording, when it matches the rig file's channels; else
    None and why not."""
    by_name = {c.name: c for c in recording.channels}
    entries = []
    for channel in config.channels:
        info = by_name.get(channel.name)
        if info is None:
            return None, f"it has no channel {channel.name!r}"
        if info.calibration.units != channel.units:
            return None, (
                f"channel {channel.name!r} is stored in {info.calibration.units!r}, the rig file "
                f"has {channel.units!r}"
            )
        entries.append(
            ChannelCalibration.from_info(channel.name, info.calibration, "from the recording")
        )
    return Calibration(tuple(entries)), ""


def open_replay(
    path: str | os.PathLike[str],
    *,
    config_path: str | os.PathLike[str] | None = None,
    channel_map: Mapping[str, str] | None = None,
    speed: float | None = None,
    clock: Clock | None = None,
    calibration: CalibrationChoice | None = None,
    salvage: bool = False,
    sample_rate_hz: float | None = None,
    writer_factory: Callable[[Path, int], RecordingWriter] | None = None,
    playback: bool = False,
) -> ReplayPlan:
    """A Session over the recording at ``path``, not started. Raises ReplayError, ConfigError.

    ``salvage`` replays a damaged or cut file at its intact samples (as ``open_recording``);
    what the reader set aside is in the plan's notices. ``sample_rate_hz``: a TDMS file's rate
    when it stores none (``wf_increment``).

    ``calibration``: "recording" (the default for an HDF5 recording, also with ``config_path``)
    uses the calibration stored with the recording, "config" the rig file's datasheet values
    (the only choice for a TDMS file). ``writer_factory``: the session records through it, with
    the model's traces (``hwm plot`` collects the replayed run in memory this way).

    ``playback``: an HDF5 recording that holds the model traces it was recorded with is
    replayed with them played back (rig/session/playback.py) in blocks of ``PLAYBACK_BLOCK_S``,
    not with the model integrated again at the run's block size; otherwise (a TDMS file, no
    ``/sim`` model traces) with the live model, and ``live_model_because`` says why."""
    if calibration is not None and calibration not in CALIBRATION_CHOICES:
        raise ReplayError(
            f"calibration {calibration!r}: must be one of {', '.join(CALIBRATION_CHOICES)}"
        )
    file = Path(path)
    if not file.exists():
        raise ReplayError(f"{file}: no such file")
    try:
        recording = open_recording(
            file, channel_map, salvage=salvage, sample_rate_hz=sample_rate_hz
        )
    except (RecordingFormatError, ValueError) as error:
        raise ReplayError(str(error)) from None
    try:
        return _plan(recording, config_path, speed, clock, calibration, writer_factory, playback)
    except BaseException:
        recording.close()
        raise


@dataclass(frozen=True, slots=True)
class RigChoice:
    """The rig file and calibration a recording is replayed (or drawn) with, and why."""

    config: RigConfig
    calibration: Calibration | None  # None: the rig file's datasheet values
    config_from_recording: bool
    notices: tuple[str, ...]

    def in_force(self) -> Calibration:
        return self.calibration or Calibration.datasheet(self.config)


def choose_rig(
    recording: RecordingBase,
    config_path: str | os.PathLike[str] | None = None,
    calibration_choice: CalibrationChoice | None = None,
) -> RigChoice:
    """The rig file and calibration for ``recording`` (see the module doc): the recording's own
    ones unless told otherwise or unusable, each departure a notice. Raises ReplayError (a
    channel of the rig file missing, a calibration asked of a file that stores none) and
    ConfigError."""
    stores_rig = isinstance(recording, Recording)  # HDF5: its rig file and calibration
    # What the reader had to say about the file first (a salvaged file, a file not closed).
    notices: list[str] = list(getattr(recording, "notices", ()))
    config: RigConfig | None = None
    from_recording = False
    stored_problem = ""
    if stores_rig:
        if not recording.metadata.config_text:
            stored_problem = "the recording stores no rig file"
        else:
            try:
                stored = parse_config(recording.metadata.config_text, f"{recording.description}")
            except ConfigError as error:
                stored_problem = f"the stored rig file does not parse ({error})"
            else:
                if config_path is None:
                    config, from_recording = stored, True
    if config is None:
        config = load_config(Path(config_path) if config_path is not None else None)
        if stores_rig:
            if config_path is not None:
                why = f"--config {config_path} given"
                if stored_problem:
                    why += f" ({stored_problem})"
                notices.append(f"{why}: not the recording's stored rig file")
            else:
                notices.append(f"{stored_problem}: using the bundled default rig file")
    rate = recording.sample_rate_hz
    if not math.isclose(rate, config.sample_rate_hz):
        config = config.with_rate(rate)
    missing = [c.name for c in config.channels if c.name not in recording.channel_names]
    if missing:
        # A channel map names TDMS channels only: an HDF5 recording needs a rig file of its own
        # channels (the map it was told to give was refused as "not a TDMS file").
        remedy = (
            "give a rig file that names its channels (--config FILE)"
            if stores_rig
            else "give a channel map NAME=TDMS_CHANNEL"
        )
        raise ReplayError(
            f"{recording.description} has no channel {missing[0]!r} of the rig file (it has "
            f"{', '.join(recording.channel_names)}); {remedy}"
        )
    calibration: Calibration | None = None
    if calibration_choice == "recording" and not stores_rig:
        raise ReplayError(
            f"{recording.description} stores no calibration (not an HDF5 recording): replay it "
            "with calibration 'config' (the rig file's datasheet values)"
        )
    if stores_rig:
        if calibration_choice == "config":
            notices.append(
                "--calibration config: the rig file's datasheet calibration, not the one stored "
                "with the recording"
            )
        else:
            calibration, why_not = _recording_calibration(recording, config)
            if calibration is None:
                notices.append(
                    f"the stored calibration does not fit the rig file ({why_not}): using the "
                    "rig file's datasheet calibration"
                )
    return RigChoice(config, calibration, from_recording, tuple(notices))


def _plan(
    recording: RecordingBase,
    config_path: str | os.PathLike[str] | None,
    speed: float | None,
    clock: Clock | None,
    calibration_choice: CalibrationChoice | None = None,
    writer_factory: Callable[[Path, int], RecordingWriter] | None = None,
    playback: bool = False,
) -> ReplayPlan:
    # The session is imported here: `hwm plot` of a recording that stores what its figures
    # need opens it with ``choose_rig`` alone and never runs one.
    from rig.session import SETPOINT_TRACE, RecordingPlan, Session
    from rig.session.playback import RecordedTraces, playback_unavailable

    rig = choose_rig(recording, config_path, calibration_choice)
    config, calibration = rig.config, rig.calibration
    notices = list(rig.notices)
    rate = recording.sample_rate_hz
    recorded: RecordedTraces | None = None
    live_because = ""
    block_size = config.samples_per_block
    if playback:
        live_because = playback_unavailable(recording, config)
        if not live_because and isinstance(recording, Recording):
            has_setpoint = SETPOINT_TRACE in recording.sim_trace_names
            recorded = RecordedTraces(recording, config, (SETPOINT_TRACE,) if has_setpoint else ())
            # The played-back stages do not depend on the block size: large blocks, so that
            # the stages' cost per block does not add up over a long recording.
            block_size = max(block_size, round(PLAYBACK_BLOCK_S * rate))
    source = ReplaySource(recording, speed=speed, clock=clock, block_size=block_size)
    setpoint = None
    if isinstance(recording, Recording) and SETPOINT_TRACE in recording.sim_trace_names:
        setpoint = _SetpointTrace(recording, recorded)
    plan = None
    if writer_factory is not None:
        plan = RecordingPlan(Path(recording.description), mode="all")
        if not config.session.record_model:
            config = dataclasses.replace(
                config, session=dataclasses.replace(config.session, record_model=True)
            )
    session = Session(
        config,
        source,
        None,
        calibration=calibration,
        samples_expected=recording.n_samples,
        setpoint_trace=setpoint,
        recording=plan,
        writer_factory=writer_factory,
        recorded=recorded,
    )
    return ReplayPlan(
        session,
        recording,
        rig.config_from_recording,
        calibration is not None,
        tuple(notices),
        live_model_because=live_because,
    )


class _SetpointTrace:
    """The commanded speed recorded with the run, read block by block (rpm)."""

    def __init__(self, recording: Recording, recorded: RecordedTraces | None = None) -> None:
        from rig.session import SETPOINT_TRACE

        self._name = SETPOINT_TRACE
        self._recording = recording
        self._rate = recording.sample_rate_hz
        self._recorded = recorded  # played back: read with the block's other traces, once

    def __call__(self, first_index: int, n: int) -> FloatArray:
        if self._recorded is not None:
            return np.nan_to_num(self._recorded.block(first_index, n)[self._name], nan=0.0)
        start, end = first_index / self._rate, (first_index + n) / self._rate
        values = self._recording.read_sim(start, end)[self._name]
        out = np.zeros(n)
        have = min(n, values.size)
        out[:have] = values[:have]
        # float32 storage: the value the live run used was rounded the same way (rig/session.py).
        return np.nan_to_num(out, nan=0.0)
