"""The rig file's schema: one pydantic model per section, ``RigFile`` for the whole file."""

from rig.config.schema.channels import (
    ChannelSection,
    DamperCellChannel,
    LvdtChannel,
    SpringCellChannel,
    VoltageChannel,
)
from rig.config.schema.device import DeviceSection
from rig.config.schema.model import (
    DamperLawSection,
    FittedSection,
    ModelSection,
    RigModelSection,
    SimulatedSection,
    WearEntry,
)
from rig.config.schema.outputs import (
    DriveEnableSection,
    DriveSection,
    MonitorInput,
    SpeedInputSection,
    SpeedSetpointSection,
    TachInput,
)
from rig.config.schema.rig_file import RigFile
from rig.config.schema.session import AlarmSection, CalibrationSection, SessionSection

__all__ = [
    "AlarmSection",
    "CalibrationSection",
    "ChannelSection",
    "DamperCellChannel",
    "DamperLawSection",
    "DeviceSection",
    "DriveEnableSection",
    "DriveSection",
    "FittedSection",
    "LvdtChannel",
    "ModelSection",
    "MonitorInput",
    "RigFile",
    "RigModelSection",
    "SessionSection",
    "SimulatedSection",
    "SpeedInputSection",
    "SpeedSetpointSection",
    "SpringCellChannel",
    "TachInput",
    "VoltageChannel",
    "WearEntry",
]
