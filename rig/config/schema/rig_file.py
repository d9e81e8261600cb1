"""The whole rig file: one table per section (see each section's module)."""

from __future__ import annotations

from pydantic import Field

from rig.config.file_schema import FileModel
from rig.config.profiles import ProfileTable, WashingTable
from rig.config.schema.channels import ChannelSection
from rig.config.schema.device import DeviceSection
from rig.config.schema.model import ModelSection, SimulatedSection
from rig.config.schema.outputs import (
    DriveEnableSection,
    DriveSection,
    HeartbeatSection,
    SpeedInputSection,
    SpeedSetpointSection,
)
from rig.config.schema.session import AlarmSection, CalibrationSection, SessionSection


class RigFile(FileModel):
    device: DeviceSection
    channels: dict[str, ChannelSection]
    model: ModelSection = ModelSection()
    simulated: SimulatedSection = SimulatedSection()
    speed_setpoint: SpeedSetpointSection | None = None
    drive_enable: DriveEnableSection | None = None
    heartbeat: HeartbeatSection | None = None
    drive: DriveSection = DriveSection()
    speed_input: SpeedInputSection | None = None
    profile: ProfileTable = Field(default_factory=WashingTable)
    session: SessionSection = SessionSection()
    calibration: CalibrationSection = CalibrationSection()
    alarms: list[AlarmSection] = Field(default_factory=list)
