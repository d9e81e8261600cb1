"""``[session]`` (how a run is processed and recorded), ``[calibration]`` and ``[[alarms]]``."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from rig.config.file_schema import FileModel, why
from rig.config.objects import MAX_TARE_SECONDS, SessionSettings
from rig.config.schema.common import PlainText

_D = SessionSettings()
_MEMORY = why("the run keeps that much in memory", "upper")


class SessionSection(FileModel):
    recording_mode: Literal["all", "events"] = _D.recording_mode
    pre_trigger_s: float = Field(default=_D.pre_trigger_s, ge=0, le=600, json_schema_extra=_MEMORY)
    post_trigger_s: float = Field(
        default=_D.post_trigger_s, ge=0, le=600, json_schema_extra=_MEMORY
    )
    steady_window_s: float = Field(default=_D.steady_window_s, gt=0)
    display_seconds: float = Field(
        default=_D.display_seconds, gt=0, le=600, json_schema_extra=_MEMORY
    )
    record_model: bool = _D.record_model
    min_orbit_mm: float = Field(default=_D.min_orbit_mm, gt=0)
    speed_tolerance: float = Field(default=_D.speed_tolerance, gt=0, le=1)
    speed_ramp_tolerance: float = Field(default=_D.speed_ramp_tolerance, gt=0, le=1)
    speed_floor_rpm: float = Field(default=_D.speed_floor_rpm, ge=0)
    residual_settle_s: float = Field(default=_D.residual_settle_s, ge=0)
    phase_gain: float = Field(default=_D.phase_gain, ge=0, le=1)
    recorder_queue_blocks: int = Field(default=_D.recorder_queue_blocks, ge=2)
    display_queue_frames: int = Field(default=_D.display_queue_frames, ge=1)

    def settings(self) -> SessionSettings:
        return SessionSettings(**self.model_dump())


class CalibrationSection(FileModel):
    directory: PlainText = ""
    tare_seconds: float = Field(
        default=2.0,
        gt=0,
        le=MAX_TARE_SECONDS,
        json_schema_extra=why(
            "a tare or measurement averages the rig at rest; a few seconds are enough", "upper"
        ),
    )


class AlarmSection(FileModel):
    name: PlainText | None = None
    quantity: str = Field(description="a channel or a derived value")
    warning: float | None = None
    critical: float | None = None
    hysteresis: float = Field(default=0.0, ge=0)
    direction: Literal["above", "below"] = "above"
    absolute: bool = True
